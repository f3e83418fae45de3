#pragma once
// ActionIntegrator: turns one 18-D action (one 20 Hz step) into controller targets.
//
//   wrist targets   T <- T * D(delta)  (se3::apply_delta: translation in the wrist frame at t [m],
//                   rotation vector [rad]), then the target position is clamped to the arm's
//                   workspace box in the base (pelvis) frame; orientation is never clamped.
//   height target   h <- clamp(h + delta_height, height_min_m, height_max_m)            [m]
//   velocity        bins (vx, vy, yaw) in {-1, 0, 1} -> (vx [m/s], vy [m/s], yaw rate [rad/s])
//   hands           gripper >= gripper_threshold -> the closed Dex3 posture, else the open one
//                   (7 joints per hand, Dex3 SDK order, left then right) [rad]
//
// Frames: O_T_L / O_T_R = wrist (end-effector) poses in the base frame O (origin at the pelvis,
// z up, x forward, y left). reset() re-anchors the targets to measured poses (FK of the measured
// joints) when the loop starts or leaves HOLD; it does not clamp (the first step() does).
//
// Thread: not thread-safe; the control thread owns it. Allocation: none after construction;
// step()/reset() never throw.

#include <array>
#include <cstdint>

#include <Eigen/Geometry>

#include "egohumanoid/action_spec.hpp"
#include "egohumanoid/generated/g1_tables.hpp"

namespace egohumanoid {

// thumb_0, thumb_1, thumb_2, index_0, index_1, middle_0, middle_1
inline constexpr int kDex3Joints = g1::kHandJointsPerSide;
using HandPosture = std::array<double, kDex3Joints>;  // [rad]

// The right hand mirrors the left in y: joints about y (thumb_0) keep their sign, joints about z
// (all others) flip it. mirror_dex3(left posture) = the matching right posture.
HandPosture mirror_dex3(const HandPosture& left);

// Axis-aligned box in the base frame [m].
struct WorkspaceBox {
  Eigen::Vector3d min_m;
  Eigen::Vector3d max_m;
};

struct IntegratorConfig {
  // Wrist target position boxes in the base frame [m]; left arm, right arm (mirror in y).
  WorkspaceBox left_workspace{{-0.10, -0.25, -0.35}, {0.65, 0.65, 0.75}};
  WorkspaceBox right_workspace{{-0.10, -0.65, -0.35}, {0.65, 0.25, 0.75}};
  double height_min_m = 0.55;  // base height target range [m]
  double height_max_m = 0.80;
  // Bin -> velocity (spec defaults, config/action_space.yaml).
  double vx_forward_m_s = spec::kVxForward;
  double vx_backward_m_s = spec::kVxBackward;  // magnitude; bin -1 gives -vx_backward_m_s
  double vy_m_s = spec::kVy;
  double yaw_rate_rad_s = spec::kYawRate;
  // Dex3 postures [rad], SDK order: config/robot/g1.yaml's hand_postures (generated tables).
  HandPosture left_open_rad = g1::kLeftHandOpenRad;
  HandPosture left_closed_rad = g1::kLeftHandClosedRad;
  HandPosture right_open_rad = g1::kRightHandOpenRad;
  HandPosture right_closed_rad = g1::kRightHandClosedRad;
  double gripper_threshold = 0.5;  // gripper value >= this means closed
};

// Throws std::invalid_argument naming the field (empty box, non-finite value, min > max, ...).
void validate_config(const IntegratorConfig& c);

// The targets after the last step (or reset).
struct IntegratorOutput {
  Eigen::Isometry3d left_wrist = Eigen::Isometry3d::Identity();   // O_T_L target
  Eigen::Isometry3d right_wrist = Eigen::Isometry3d::Identity();  // O_T_R target
  double height_m = 0.0;                                          // base height target [m]
  double vx_m_s = 0.0;                                            // locomotion velocity command in the base frame
  double vy_m_s = 0.0;
  double yaw_rate_rad_s = 0.0;
  std::array<double, spec::kNumHandJoints> hand_q_rad{};  // left 7 then right 7 [rad]
  bool left_closed = false;                               // gripper state
  bool right_closed = false;
  bool left_clamped = false;  // the last step clamped the position to the workspace
  bool right_clamped = false;
  bool height_clamped = false;
};

struct IntegratorCounters {
  int64_t steps = 0;
  int64_t resets = 0;
  int64_t left_clamps = 0;
  int64_t right_clamps = 0;
  int64_t height_clamps = 0;
  int64_t nonfinite_actions = 0;  // step() refused (targets unchanged, velocity zeroed)
};

class ActionIntegrator {
 public:
  explicit ActionIntegrator(const IntegratorConfig& config);  // throws std::invalid_argument

  // Re-anchor the targets to measured poses (base frame) and height [m]; velocity zero, hands open
  // unless `keep_grippers`. Returns false (and changes nothing) for non-finite input.
  bool reset(const Eigen::Isometry3d& left, const Eigen::Isometry3d& right, double height_m,
             bool keep_grippers = false) noexcept;

  // One action step; `action` points at 18 values (float from a chunk, or double). Returns false
  // for a non-finite action: targets are kept, velocities zeroed, counted.
  bool step(const float* action, IntegratorOutput& out) noexcept;
  bool step(const double* action, IntegratorOutput& out) noexcept;

  // Zero the velocity command, keep every target (HOLD).
  void hold() noexcept;

  const IntegratorOutput& targets() const noexcept { return state_; }
  const IntegratorCounters& counters() const noexcept { return counters_; }
  const IntegratorConfig& config() const noexcept { return config_; }

  // Pure helpers (used by step, exposed for tests and the C ABI).
  // Returns true when p was outside the box (p is clamped in place).
  static bool clamp_to_box(Eigen::Vector3d& p, const WorkspaceBox& box) noexcept;
  void bins_to_velocity(double bx, double by, double byaw, double& vx, double& vy, double& wz) const noexcept;

 private:
  IntegratorConfig config_;
  IntegratorOutput state_;
  IntegratorCounters counters_;
};

}  // namespace egohumanoid
