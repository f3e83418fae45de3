/* C ABI: the training kernels of the local VLA (cpp/capi/learn_capi.cpp; C++:
 * cpp/include/egohumanoid/group_norm.hpp, where the maths is written out). Conventions as in
 * egohumanoid_c.h. Pure functions: any thread. Activations are channels-last float32 arrays
 * x[n][p][c], n < batch, p < hw, c < channels.
 */
#ifndef EGO_LEARN_H
#define EGO_LEARN_H

#include <stdint.h>

#include "egohumanoid_c.h"

#ifdef __cplusplus
extern "C" {
#endif

/* z = relu?(group_norm(x) * gamma + beta + residual?), y = z * scale + shift (FiLM, per sample and
 * channel) or y = z: `groups` groups of channels / groups consecutive channels; residual may be
 * NULL; scale NULL: no FiLM (shift and z unused, may be NULL), else z (as x) receives z; relu 0
 * or 1. mean, rstd (batch * groups) receive the group statistics for the backward.
 * EGO_ERR_ARG for a required NULL array, batch, hw, channels or groups <= 0, channels not a
 * multiple of groups, eps <= 0 or not finite. */
EGO_EXPORT int ego_learn_group_norm_forward(const float* x, const float* residual, const float* gamma,
                                            const float* beta, const float* scale, const float* shift, int64_t batch,
                                            int64_t hw, int64_t channels, int64_t groups, float eps, int relu, float* y,
                                            float* z, float* mean, float* rstd);

/* The gradients of ego_learn_group_norm_forward given gy (the gradient of y) and the forward's x,
 * z (y when it had no FiLM), scale (NULL when it had no FiLM), mean and rstd: gx (as x),
 * gresidual (as x; NULL when the forward had no residual), dgamma and dbeta (channels), with FiLM
 * dscale and dshift (batch * channels; else unused, may be NULL). EGO_ERR_ARG as the forward. */
EGO_EXPORT int ego_learn_group_norm_backward(const float* gy, const float* x, const float* z, const float* scale,
                                             const float* mean, const float* rstd, const float* gamma, int64_t batch,
                                             int64_t hw, int64_t channels, int64_t groups, int relu, float* gx,
                                             float* gresidual, float* dgamma, float* dbeta, float* dscale,
                                             float* dshift);

#ifdef __cplusplus
}
#endif
#endif
