// C ABI shim for the training kernels (ego_learn.h).

#include "ego_learn.h"

#include <cmath>
#include <string>

#include "capi_util.hpp"
#include "egohumanoid/group_norm.hpp"

using namespace egohumanoid;

namespace {

int check_shape(const char* fn, int64_t batch, int64_t hw, int64_t channels, int64_t groups) {
  if (batch <= 0 || hw <= 0 || channels <= 0 || groups <= 0 || channels % groups != 0) {
    return capi::fail(EGO_ERR_ARG,
                      std::string(fn) + ": batch, hw, channels and groups must be > 0, channels a multiple of groups");
  }
  return EGO_OK;
}

}  // namespace

extern "C" {

int ego_learn_group_norm_forward(const float* x, const float* residual, const float* gamma, const float* beta,
                                 const float* scale, const float* shift, int64_t batch, int64_t hw, int64_t channels,
                                 int64_t groups, float eps, int relu, float* y, float* z, float* mean, float* rstd) {
  return capi::guarded("ego_learn_group_norm_forward", [&]() -> int {
    if (x == nullptr || gamma == nullptr || beta == nullptr || y == nullptr || mean == nullptr || rstd == nullptr ||
        (scale != nullptr && (shift == nullptr || z == nullptr))) {
      return capi::fail(EGO_ERR_ARG, "ego_learn_group_norm_forward: NULL argument");
    }
    if (const int st = check_shape("ego_learn_group_norm_forward", batch, hw, channels, groups); st != EGO_OK)
      return st;
    if (!std::isfinite(eps) || eps <= 0.0f) {
      return capi::fail(EGO_ERR_ARG, "ego_learn_group_norm_forward: eps must be finite and > 0");
    }
    learn::GroupNormForward f;
    f.x = x;
    f.residual = residual;
    f.gamma = gamma;
    f.beta = beta;
    f.scale = scale;
    f.shift = shift;
    f.eps = eps;
    f.relu = relu != 0;
    f.y = y;
    f.z = z;
    f.mean = mean;
    f.rstd = rstd;
    learn::group_norm_forward({batch, hw, channels, groups}, f);
    return EGO_OK;
  });
}

int ego_learn_group_norm_backward(const float* gy, const float* x, const float* z, const float* scale,
                                  const float* mean, const float* rstd, const float* gamma, int64_t batch, int64_t hw,
                                  int64_t channels, int64_t groups, int relu, float* gx, float* gresidual,
                                  float* dgamma, float* dbeta, float* dscale, float* dshift) {
  return capi::guarded("ego_learn_group_norm_backward", [&]() -> int {
    if (gy == nullptr || x == nullptr || z == nullptr || mean == nullptr || rstd == nullptr || gamma == nullptr ||
        gx == nullptr || dgamma == nullptr || dbeta == nullptr ||
        (scale != nullptr && (dscale == nullptr || dshift == nullptr))) {
      return capi::fail(EGO_ERR_ARG, "ego_learn_group_norm_backward: NULL argument");
    }
    if (const int st = check_shape("ego_learn_group_norm_backward", batch, hw, channels, groups); st != EGO_OK)
      return st;
    learn::GroupNormBackward b;
    b.gy = gy;
    b.x = x;
    b.z = z;
    b.scale = scale;
    b.mean = mean;
    b.rstd = rstd;
    b.gamma = gamma;
    b.relu = relu != 0;
    b.gx = gx;
    b.gresidual = gresidual;
    b.dgamma = dgamma;
    b.dbeta = dbeta;
    b.dscale = dscale;
    b.dshift = dshift;
    learn::group_norm_backward({batch, hw, channels, groups}, b);
    return EGO_OK;
  });
}

}  // extern "C"
