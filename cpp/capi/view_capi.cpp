// C ABI shim for the view splat (ego_view.h).

#include "ego_view.h"

#include <cmath>

#include "capi_util.hpp"
#include "egohumanoid/splat.hpp"

using namespace egohumanoid;

extern "C" {

int ego_view_splat(const float* z, const float* g0, const float* g1, const float* g2, const float* k3,
                   const uint32_t* rgba, const uint8_t* tag, int64_t n, float near_m, int out_h, int out_w,
                   uint64_t* zbuf, int64_t* landed) {
  return capi::guarded("ego_view_splat", [&]() -> int {
    if (z == nullptr || g0 == nullptr || g1 == nullptr || g2 == nullptr || k3 == nullptr || rgba == nullptr ||
        tag == nullptr || zbuf == nullptr) {
      return capi::fail(EGO_ERR_ARG, "ego_view_splat: NULL argument");
    }
    if (n < 0 || out_h <= 0 || out_w <= 0) {
      return capi::fail(EGO_ERR_ARG, "ego_view_splat: n must be >= 0 and out_h, out_w > 0");
    }
    if (!std::isfinite(near_m) || near_m < 0.0f) {
      return capi::fail(EGO_ERR_ARG, "ego_view_splat: near_m must be finite and >= 0");
    }
    view::SplatInput in;
    in.z = z;
    in.g[0] = g0;
    in.g[1] = g1;
    in.g[2] = g2;
    in.k[0] = k3[0];
    in.k[1] = k3[1];
    in.k[2] = k3[2];
    in.rgba = rgba;
    in.tag = tag;
    in.n = static_cast<std::size_t>(n);
    in.near_m = near_m;
    in.out_h = out_h;
    in.out_w = out_w;
    const std::size_t got = view::splat_zbuffer(in, zbuf);
    if (landed != nullptr) *landed = static_cast<int64_t>(got);
    return EGO_OK;
  });
}

}  // extern "C"
