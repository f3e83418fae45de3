/* C ABI: the view alignment's forward splat (cpp/capi/view_capi.cpp; C++: cpp/include/egohumanoid/splat.hpp).
 * Conventions as in egohumanoid_c.h. Pure function: any thread.
 */
#ifndef EGO_VIEW_H
#define EGO_VIEW_H

#include <stdint.h>

#include "egohumanoid_c.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The z-buffer of python/egohumanoid/align/view/warp.py reproject, bit for bit: n source points
 * (z-depth z[i] [m], per-point constants g0/g1/g2 and k[3] of the warp's geometry, colour rgba[i]
 * with R in the lowest byte, position tag tag[i]) projected into an out_h x out_w image; zbuf
 * (out_h * out_w) receives, per pixel, the smallest key (depth bits with the lowest 8 mantissa bits
 * replaced by the distance to the pixel centre) << 32 | (RGB | tag << 24), 0xFFFFFFFF00000000 where
 * no point landed. *landed (may be NULL): how many points landed.
 * EGO_ERR_ARG for NULL arrays, n < 0, out_h or out_w <= 0, a non-finite or negative near_m. */
EGO_EXPORT int ego_view_splat(const float* z, const float* g0, const float* g1, const float* g2, const float* k3,
                              const uint32_t* rgba, const uint8_t* tag, int64_t n, float near_m, int out_h, int out_w,
                              uint64_t* zbuf, int64_t* landed);

#ifdef __cplusplus
}
#endif
#endif
