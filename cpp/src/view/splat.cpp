// Forward splat with a hard z-buffer (egohumanoid/splat.hpp). Every float operation mirrors one
// numpy pass of the reference in python/egohumanoid/align/view/warp.py, in the same order and in
// float32, and this file is compiled with -ffp-contract=off (CMakeLists.txt): a fused multiply-add
// would round once where numpy rounds twice and break bit-identity.

#include "egohumanoid/splat.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace egohumanoid::view {

namespace {

// numpy's float32 -> int32 "unsafe" cast on x86-64 (cvttss2si): truncation, and INT_MIN for NaN
// and for values outside the int32 range.
inline std::int32_t trunc_i32(float a) {
  if (!(a > -2147483648.0f && a < 2147483648.0f)) return std::numeric_limits<std::int32_t>::min();
  return static_cast<std::int32_t>(a);
}

inline std::uint32_t float_bits(float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  return u;
}

}  // namespace

std::size_t splat_zbuffer(const SplatInput& in, std::uint64_t* zbuf) {
  const std::size_t npix = static_cast<std::size_t>(in.out_h) * static_cast<std::size_t>(in.out_w);
  std::fill(zbuf, zbuf + npix, kEmptyKey);
  const auto ow = static_cast<std::uint32_t>(in.out_w);
  const auto oh = static_cast<std::uint32_t>(in.out_h);
  const float* g0 = in.g[0];
  const float* g1 = in.g[1];
  const float* g2 = in.g[2];
  std::size_t landed = 0;
  for (std::size_t i = 0; i < in.n; ++i) {
    const float z = in.z[i];
    float zd = z * g2[i];
    zd = zd + in.k[2];  // destination z-depth
    if (!(z > 0.0f) || !(zd > in.near_m)) continue;
    const float b = 1.0f / zd;
    float a = z * g0[i];
    a = a + in.k[0];
    a = a * b;  // u + 0.5 + offset
    const std::int32_t ui = trunc_i32(a);
    float c = a - static_cast<float>(ui);  // exact: the fractional part
    c = c - 0.5f;
    c = c * c;
    float v = z * g1[i];
    v = v + in.k[1];
    v = v * b;  // v + 0.5 + offset
    const std::int32_t vi = trunc_i32(v);
    v = v - static_cast<float>(vi);
    v = v - 0.5f;
    v = v * v;
    c = c + v;  // squared distance to the pixel centre, 0..0.5
    const std::uint32_t uu = static_cast<std::uint32_t>(ui) - kPixelOffset;  // negative -> huge
    const std::uint32_t vv = static_cast<std::uint32_t>(vi) - kPixelOffset;
    if (uu >= ow || vv >= oh) continue;
    c = c * 510.0f;
    const auto q = static_cast<std::uint32_t>(c);
    const std::uint32_t hi = (float_bits(zd) & 0xFFFFFF00u) | q;
    const std::uint32_t lo = (in.rgba[i] & 0x00FFFFFFu) | (static_cast<std::uint32_t>(in.tag[i]) << 24);
    const std::uint64_t key = (static_cast<std::uint64_t>(hi) << 32) | lo;
    std::uint64_t& slot = zbuf[static_cast<std::size_t>(vv) * ow + uu];
    if (key < slot) slot = key;
    ++landed;
  }
  return landed;
}

}  // namespace egohumanoid::view
