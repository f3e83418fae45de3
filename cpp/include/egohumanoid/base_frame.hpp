#pragma once
// The action space's base frame B (config/action_space.yaml `base_frame`): origin at the pelvis,
// z up (against gravity), x the heading of the pelvis link's x axis, y left. It differs from the
// pelvis link frame P only by the pelvis's roll and pitch:
//
//   B_R_P = Rz(yaw)^T * W_R_P,  yaw = atan2(W_R_P(1,0), W_R_P(0,0))      (W: world, z up)
//
// Wrist targets live in B (the integrator and the aligned data); FK and IK live in P (the KDL chains
// start at the pelvis link): the controller converts with the measured pelvis orientation. Both
// frames share the origin, so the conversions rotate only. The Python twin is
// egohumanoid.align.frames.base_R_pelvis (compared through the C ABI by tests/python/native/test_base_frame.py).
//
// Thread: pure functions. Allocation: none. Never throw.

#include <cmath>

#include <Eigen/Geometry>

namespace egohumanoid::base_frame {

// B_R_P from the pelvis orientation in the world (w x y z as in robot_state_t.base_quat). A zero or
// non-finite quaternion gives the identity (the LCM bridge rejects those before they get here).
inline Eigen::Matrix3d base_R_pelvis(const Eigen::Quaterniond& world_q_pelvis) noexcept {
  const double n = world_q_pelvis.norm();
  if (!std::isfinite(n) || n < 1e-9) return Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d R = world_q_pelvis.normalized().toRotationMatrix();
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  return Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R;
}

// A pose in the pelvis link frame -> the same pose in the base frame (B_T = B_R_P * P_T).
inline Eigen::Isometry3d pelvis_to_base(const Eigen::Isometry3d& P_T, const Eigen::Matrix3d& B_R_P) noexcept {
  Eigen::Isometry3d B_T = Eigen::Isometry3d::Identity();
  B_T.linear() = B_R_P * P_T.linear();
  B_T.translation() = B_R_P * P_T.translation();
  return B_T;
}

// A pose in the base frame -> the pelvis link frame (P_T = B_R_P^T * B_T).
inline Eigen::Isometry3d base_to_pelvis(const Eigen::Isometry3d& B_T, const Eigen::Matrix3d& B_R_P) noexcept {
  return pelvis_to_base(B_T, B_R_P.transpose());
}

}  // namespace egohumanoid::base_frame
