#pragma once
// A serial chain of revolute joints in a compact form, for fast forward kinematics and Jacobians
// without KDL's per-joint caches (so const calls are thread-safe and allocation-free):
//
//   T_base_tip(q) = F_0 * Rot(a_0, q_0) * F_1 * Rot(a_1, q_1) * ... * F_(n-1) * Rot(a_(n-1), q_(n-1)) * F_tip
//
// F_i is the fixed transform from the previous joint's (rotated) frame, or the chain base, to joint
// i's frame at q_i = 0 (URDF: the joint origin, with any fixed joints before it folded in); a_i is
// the unit joint axis in joint i's own frame (URDF <axis>). Built by RobotModel from the same URDF
// data as its KDL chains; tests check both give the same poses.

#include <array>

#include <Eigen/Geometry>

namespace egohumanoid {

// One fixed transform followed by a rotation about a unit axis in the resulting frame.
struct RevoluteFrame {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // rotation of F_i
  Eigen::Vector3d p = Eigen::Vector3d::Zero();      // translation of F_i [m]
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  // unit axis a_i in joint i's frame
};

class SerialChain {
 public:
  static constexpr int kMaxJoints = 12;

  SerialChain() = default;

  // Appends a joint (fixed transform F then rotation about `axis`). Throws std::length_error when
  // the chain already holds kMaxJoints joints, std::invalid_argument for a zero axis.
  void add_joint(const Eigen::Isometry3d& F, const Eigen::Vector3d& axis);
  // Appends a fixed transform: folded into the next joint's F, or into the tip when none follows.
  void add_fixed(const Eigen::Isometry3d& F);

  int num_joints() const { return n_; }
  const RevoluteFrame& joint(int i) const { return joints_[static_cast<std::size_t>(i)]; }
  // The fixed transform after the last joint (identity when the chain ends at a joint).
  const Eigen::Isometry3d& tip() const { return tip_; }

  // Pose of the tip in the chain's base frame for joint positions q[0 .. num_joints()) [rad].
  // Thread-safe, no allocation.
  Eigen::Isometry3d pose(const double* q) const;

 private:
  std::array<RevoluteFrame, kMaxJoints> joints_{};
  int n_ = 0;
  Eigen::Isometry3d pending_ = Eigen::Isometry3d::Identity();  // fixed transforms since the last joint
  Eigen::Isometry3d tip_ = Eigen::Isometry3d::Identity();
};

// Rotation about a unit axis by angle q [rad] (Rodrigues), no allocation.
Eigen::Matrix3d axis_rotation(const Eigen::Vector3d& unit_axis, double q);

}  // namespace egohumanoid
