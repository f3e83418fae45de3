#pragma once
// The hot loop of the view alignment's forward warp (python/egohumanoid/align/view/warp.py
// reproject): project every source point into the destination camera and keep, per destination
// pixel, the smallest 64-bit key (depth bits with the sample's distance to the pixel centre in the
// lowest 8 mantissa bits) << 32 | (RGB with the source position tag as alpha). One pass over the
// points, the same float32 operations in the same order as the numpy reference, so both give
// bit-identical buffers (tests/python/align/view/test_view_reproject.py).

#include <cstddef>
#include <cstdint>

namespace egohumanoid::view {

// Key of a pixel that received no point: depth bits 0xFFFFFFFF, colour 0.
inline constexpr std::uint64_t kEmptyKey = 0xFFFFFFFF00000000ULL;
// Pixel coordinates arrive offset by this (plus 0.5) so that truncation is floor() for every
// point that can land in the image.
inline constexpr std::uint32_t kPixelOffset = 16;

struct SplatInput {
  const float* z = nullptr;             // n source z-depths [m] (<= 0 or NaN: invalid)
  const float* g[3] = {};               // n each: K_dst R K_src^-1 [u v 1]^T, rows 0-1 with the offset folded in
  float k[3] = {};                      // K_dst t, rows 0-1 with the offset folded in
  const std::uint32_t* rgba = nullptr;  // n colours, R in the lowest byte
  const std::uint8_t* tag = nullptr;    // n source position tags (replace the alpha byte)
  std::size_t n = 0;
  float near_m = 0.05f;  // points closer than this to the destination camera are dropped
  int out_h = 0;
  int out_w = 0;
};

// zbuf: out_h * out_w keys, overwritten (kEmptyKey where no point landed). Returns the number of
// points that landed in the image.
std::size_t splat_zbuffer(const SplatInput& in, std::uint64_t* zbuf);

}  // namespace egohumanoid::view
