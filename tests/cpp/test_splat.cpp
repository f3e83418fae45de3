// The view splat (egohumanoid/splat.hpp): where points land, which one wins a pixel, what is dropped.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "egohumanoid/splat.hpp"

using egohumanoid::view::kEmptyKey;
using egohumanoid::view::kPixelOffset;
using egohumanoid::view::splat_zbuffer;
using egohumanoid::view::SplatInput;

namespace {

// Points given directly in the destination: g = (u, v, 1) per unit depth plus the offset, k = 0,
// so a point of depth z lands at pixel (floor(u + 0.5), floor(v + 0.5)) with z_dst = z.
struct Points {
  std::vector<float> z, g0, g1, g2;
  std::vector<std::uint32_t> rgba;
  std::vector<std::uint8_t> tag;
  void add(float u, float v, float depth, std::uint32_t colour) {
    const float off = 0.5f + static_cast<float>(kPixelOffset);
    z.push_back(depth);
    g0.push_back(u + off);
    g1.push_back(v + off);
    g2.push_back(1.0f);
    rgba.push_back(colour);
    tag.push_back(0x5A);
  }
  SplatInput input(int h, int w) const {
    SplatInput in;
    in.z = z.data();
    in.g[0] = g0.data();
    in.g[1] = g1.data();
    in.g[2] = g2.data();
    in.rgba = rgba.data();
    in.tag = tag.data();
    in.n = z.size();
    in.out_h = h;
    in.out_w = w;
    return in;
  }
};

float depth_of(std::uint64_t key) {
  const auto hi = static_cast<std::uint32_t>(key >> 32) & 0xFFFFFF00u;
  float f;
  std::memcpy(&f, &hi, sizeof f);
  return f;
}

}  // namespace

TEST(Splat, PointLandsOnItsNearestPixelWithColourAndTag) {
  Points p;
  p.add(2.2f, 1.4f, 1.5f, 0xFF112233u);
  std::vector<std::uint64_t> zbuf(4 * 5);
  EXPECT_EQ(splat_zbuffer(p.input(4, 5), zbuf.data()), 1u);
  for (int i = 0; i < 20; ++i) {
    if (i == 1 * 5 + 2) continue;
    EXPECT_EQ(zbuf[i], kEmptyKey) << i;
  }
  const std::uint64_t key = zbuf[1 * 5 + 2];
  EXPECT_EQ(static_cast<std::uint32_t>(key), 0x5A112233u);  // alpha replaced by the tag
  EXPECT_NEAR(depth_of(key), 1.5f, 1e-4f);
}

TEST(Splat, NearestPointWinsAPixelInEitherOrder) {
  for (bool near_first : {true, false}) {
    Points p;
    if (near_first) p.add(1.0f, 1.0f, 1.0f, 0x000000AAu);
    p.add(1.1f, 0.9f, 2.0f, 0x000000BBu);
    if (!near_first) p.add(1.0f, 1.0f, 1.0f, 0x000000AAu);
    std::vector<std::uint64_t> zbuf(3 * 3);
    splat_zbuffer(p.input(3, 3), zbuf.data());
    EXPECT_EQ(zbuf[4] & 0xFFu, 0xAAu) << near_first;
  }
}

TEST(Splat, InvalidBehindOrOutsidePointsAreDropped) {
  Points p;
  p.add(1.0f, 1.0f, 0.0f, 1u);                                     // invalid depth
  p.add(1.0f, 1.0f, std::numeric_limits<float>::quiet_NaN(), 2u);  // NaN depth
  p.add(1.0f, 1.0f, 0.01f, 3u);                                    // nearer than near_m
  p.add(-0.6f, 1.0f, 1.0f, 4u);                                    // left of the image
  p.add(1.0f, 3.5f, 1.0f, 5u);                                     // below it
  p.add(1e12f, 1.0f, 1.0f, 6u);                                    // beyond int32
  std::vector<std::uint64_t> zbuf(3 * 3);
  EXPECT_EQ(splat_zbuffer(p.input(3, 3), zbuf.data()), 0u);
  for (auto k : zbuf) EXPECT_EQ(k, kEmptyKey);
}
