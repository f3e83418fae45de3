// C ABI shim for the base frame (ego_frames.h).

#include "ego_frames.h"

#include <cmath>

#include "capi_util.hpp"
#include "egohumanoid/base_frame.hpp"

using namespace egohumanoid;

extern "C" {

int ego_base_R_pelvis(const double* world_q_pelvis_wxyz, double* base_R_pelvis9) {
  return capi::guarded("ego_base_R_pelvis", [&]() -> int {
    if (world_q_pelvis_wxyz == nullptr || base_R_pelvis9 == nullptr) {
      return capi::fail(EGO_ERR_ARG, "ego_base_R_pelvis: NULL argument");
    }
    const double* q = world_q_pelvis_wxyz;
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (!std::isfinite(n) || std::abs(n - 1.0) > 1e-6) {
      return capi::fail(EGO_ERR_ARG,
                        "ego_base_R_pelvis: the pelvis quaternion (w x y z) must be a finite unit quaternion");
    }
    const Eigen::Matrix3d R = base_frame::base_R_pelvis(Eigen::Quaterniond(q[0], q[1], q[2], q[3]));
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) base_R_pelvis9[3 * r + c] = R(r, c);
    }
    return EGO_OK;
  });
}

}  // extern "C"
