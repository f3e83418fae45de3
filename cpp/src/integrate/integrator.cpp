#include "egohumanoid/integrator.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "egohumanoid/se3.hpp"

namespace egohumanoid {

HandPosture mirror_dex3(const HandPosture& left) {
  HandPosture r = left;
  for (int j = 1; j < kDex3Joints; ++j) r[j] = -left[j];  // thumb_0 (about y) keeps its sign
  return r;
}

namespace {
void require(bool ok, const std::string& field, const std::string& what) {
  if (!ok) throw std::invalid_argument("IntegratorConfig." + field + ": " + what);
}
bool finite(double x) { return std::isfinite(x); }

void check_box(const WorkspaceBox& b, const char* name) {
  for (int i = 0; i < 3; ++i) {
    require(!std::isnan(b.min_m[i]) && !std::isnan(b.max_m[i]), name, "NaN bound");
    require(b.min_m[i] <= b.max_m[i], name, "min_m[" + std::to_string(i) + "] > max_m[" + std::to_string(i) + "]");
  }
}
void check_posture(const HandPosture& p, const char* name) {
  for (double q : p) require(finite(q), name, "non-finite joint value");
}
}  // namespace

void validate_config(const IntegratorConfig& c) {
  check_box(c.left_workspace, "left_workspace");  // infinite bounds allowed: no clamping
  check_box(c.right_workspace, "right_workspace");
  require(!std::isnan(c.height_min_m) && !std::isnan(c.height_max_m) && c.height_min_m <= c.height_max_m,
          "height_min_m", "need height_min_m <= height_max_m");
  require(finite(c.vx_forward_m_s) && c.vx_forward_m_s >= 0, "vx_forward_m_s", "must be finite and >= 0");
  require(finite(c.vx_backward_m_s) && c.vx_backward_m_s >= 0, "vx_backward_m_s",
          "must be finite and >= 0 (a magnitude)");
  require(finite(c.vy_m_s) && c.vy_m_s >= 0, "vy_m_s", "must be finite and >= 0");
  require(finite(c.yaw_rate_rad_s) && c.yaw_rate_rad_s >= 0, "yaw_rate_rad_s", "must be finite and >= 0");
  check_posture(c.left_open_rad, "left_open_rad");
  check_posture(c.left_closed_rad, "left_closed_rad");
  check_posture(c.right_open_rad, "right_open_rad");
  check_posture(c.right_closed_rad, "right_closed_rad");
  require(finite(c.gripper_threshold) && c.gripper_threshold > 0 && c.gripper_threshold < 1, "gripper_threshold",
          "must be in (0, 1)");
}

ActionIntegrator::ActionIntegrator(const IntegratorConfig& config) : config_(config) {
  validate_config(config_);
  for (int j = 0; j < kDex3Joints; ++j) {
    state_.hand_q_rad[j] = config_.left_open_rad[j];
    state_.hand_q_rad[kDex3Joints + j] = config_.right_open_rad[j];
  }
  state_.height_m = 0.5 * (config_.height_min_m + config_.height_max_m);
}

bool ActionIntegrator::clamp_to_box(Eigen::Vector3d& p, const WorkspaceBox& b) noexcept {
  bool clamped = false;
  for (int i = 0; i < 3; ++i) {
    if (p[i] < b.min_m[i]) {
      p[i] = b.min_m[i];
      clamped = true;
    } else if (p[i] > b.max_m[i]) {
      p[i] = b.max_m[i];
      clamped = true;
    }
  }
  return clamped;
}

void ActionIntegrator::bins_to_velocity(double bx, double by, double byaw, double& vx, double& vy,
                                        double& wz) const noexcept {
  // Bins were validated and snapped by the blender; here any value is read by its sign (|b| < 0.5 -> 0).
  vx = bx >= 0.5 ? config_.vx_forward_m_s : (bx <= -0.5 ? -config_.vx_backward_m_s : 0.0);
  vy = by >= 0.5 ? config_.vy_m_s : (by <= -0.5 ? -config_.vy_m_s : 0.0);
  wz = byaw >= 0.5 ? config_.yaw_rate_rad_s : (byaw <= -0.5 ? -config_.yaw_rate_rad_s : 0.0);
}

bool ActionIntegrator::reset(const Eigen::Isometry3d& left, const Eigen::Isometry3d& right, double height_m,
                             bool keep_grippers) noexcept {
  if (!left.matrix().allFinite() || !right.matrix().allFinite() || !std::isfinite(height_m)) return false;
  state_.left_wrist = left;
  state_.right_wrist = right;
  state_.height_m = height_m;
  state_.vx_m_s = state_.vy_m_s = state_.yaw_rate_rad_s = 0.0;
  state_.left_clamped = state_.right_clamped = state_.height_clamped = false;
  if (!keep_grippers) {
    state_.left_closed = state_.right_closed = false;
    for (int j = 0; j < kDex3Joints; ++j) {
      state_.hand_q_rad[j] = config_.left_open_rad[j];
      state_.hand_q_rad[kDex3Joints + j] = config_.right_open_rad[j];
    }
  }
  ++counters_.resets;
  return true;
}

void ActionIntegrator::hold() noexcept { state_.vx_m_s = state_.vy_m_s = state_.yaw_rate_rad_s = 0.0; }

bool ActionIntegrator::step(const float* action, IntegratorOutput& out) noexcept {
  double a[spec::kActionDim];
  for (int i = 0; i < spec::kActionDim; ++i) a[i] = static_cast<double>(action[i]);
  return step(a, out);
}

bool ActionIntegrator::step(const double* a, IntegratorOutput& out) noexcept {
  for (int i = 0; i < spec::kActionDim; ++i) {
    if (!std::isfinite(a[i])) {
      ++counters_.nonfinite_actions;
      hold();
      out = state_;
      return false;
    }
  }
  se3::Vec6 dl, dr;
  for (int i = 0; i < 6; ++i) {
    dl[i] = a[spec::kLeftWrist + i];
    dr[i] = a[spec::kRightWrist + i];
  }
  state_.left_wrist = se3::apply_delta(state_.left_wrist, dl);
  state_.right_wrist = se3::apply_delta(state_.right_wrist, dr);
  Eigen::Vector3d pl = state_.left_wrist.translation(), pr = state_.right_wrist.translation();
  state_.left_clamped = clamp_to_box(pl, config_.left_workspace);
  state_.right_clamped = clamp_to_box(pr, config_.right_workspace);
  state_.left_wrist.translation() = pl;
  state_.right_wrist.translation() = pr;

  const double h = state_.height_m + a[spec::kDeltaHeight];
  state_.height_m = std::min(std::max(h, config_.height_min_m), config_.height_max_m);
  state_.height_clamped = state_.height_m != h;

  bins_to_velocity(a[spec::kLocomotion], a[spec::kLocomotion + 1], a[spec::kLocomotion + 2], state_.vx_m_s,
                   state_.vy_m_s, state_.yaw_rate_rad_s);

  state_.left_closed = a[spec::kGripper] >= config_.gripper_threshold;
  state_.right_closed = a[spec::kGripper + 1] >= config_.gripper_threshold;
  const HandPosture& lp = state_.left_closed ? config_.left_closed_rad : config_.left_open_rad;
  const HandPosture& rp = state_.right_closed ? config_.right_closed_rad : config_.right_open_rad;
  for (int j = 0; j < kDex3Joints; ++j) {
    state_.hand_q_rad[j] = lp[j];
    state_.hand_q_rad[kDex3Joints + j] = rp[j];
  }

  ++counters_.steps;
  counters_.left_clamps += state_.left_clamped;
  counters_.right_clamps += state_.right_clamped;
  counters_.height_clamps += state_.height_clamped;
  out = state_;
  return true;
}

}  // namespace egohumanoid
