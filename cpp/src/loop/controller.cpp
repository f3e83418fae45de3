#include "loop/controller.hpp"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <stdexcept>

#include "egohumanoid/base_frame.hpp"
#include "egohumanoid/se3.hpp"
#include "loop/smoother_limits.hpp"

namespace egohumanoid {
namespace {

BlenderConfig blender_config(const ControllerConfig& c) {
  BlenderConfig b;  // rules.chunk_length: spec::kChunkLength (config/action_space.yaml)
  b.rules.max_wrist_translation_m = c.max_wrist_translation_m;
  b.rules.max_wrist_rotation_rad = c.max_wrist_rotation_rad;
  b.rules.max_delta_height_m = c.max_delta_height_m;
  b.rules.max_obs_age_us = static_cast<int64_t>(c.max_age_ms * 1000.0);
  b.rules.future_tolerance_us = static_cast<int64_t>(c.max_future_ms * 1000.0);
  b.max_overlap = c.max_overlap;
  return b;
}

IntegratorConfig integrator_config(const ControllerConfig& c) {
  IntegratorConfig i;
  for (int k = 0; k < 3; ++k) {
    i.left_workspace.min_m[k] = c.left_min_m[static_cast<size_t>(k)];
    i.left_workspace.max_m[k] = c.left_max_m[static_cast<size_t>(k)];
    i.right_workspace.min_m[k] = c.right_min_m[static_cast<size_t>(k)];
    i.right_workspace.max_m[k] = c.right_max_m[static_cast<size_t>(k)];
  }
  i.height_min_m = c.min_base_height_m;
  i.height_max_m = c.max_base_height_m;
  i.vx_forward_m_s = c.vx_forward_m_s;
  i.vx_backward_m_s = c.vx_backward_m_s;
  i.vy_m_s = c.vy_m_s;
  i.yaw_rate_rad_s = c.yaw_rad_s;
  return i;
}

LocomotionSmootherConfig loco_config(const ControllerConfig& c) {
  LocomotionSmootherConfig l;
  l.control_period_s = c.period_s();
  l.max_speed = {std::max(c.vx_forward_m_s, c.vx_backward_m_s), c.vy_m_s, c.yaw_rad_s};
  l.max_acceleration = {c.loco_max_accel, c.loco_max_accel, c.loco_max_accel};
  l.max_jerk = {c.loco_max_jerk, c.loco_max_jerk, c.loco_max_jerk};
  l.height_min_m = c.min_base_height_m;
  l.height_max_m = c.max_base_height_m;
  return l;
}

IkConfig ik_config(const ControllerConfig& c) {
  IkConfig k;
  k.pos_weight = c.ik_position_weight;
  k.rot_weight = c.ik_orientation_weight;
  k.max_iterations = c.ik_max_iterations;
  k.max_attempts = c.ik_max_attempts;
  k.attempt_iterations = std::min(k.attempt_iterations, c.ik_max_iterations);
  if (c.ik_max_attempts == 1) {  // a single warm-started attempt: use the whole budget, never give up early
    k.attempt_iterations = c.ik_max_iterations;
    k.stall_ratio = 0.0;
  }
  return k;
}

BodyQ to_body(const BodyVec& v) {
  BodyQ q;
  for (int i = 0; i < kNumBodyJoints; ++i) q[i] = v[static_cast<size_t>(i)];
  return q;
}

// The pelvis link's rotation in the base frame from the measured pelvis orientation (base_frame.hpp).
Eigen::Matrix3d measured_base_R_pelvis(const RobotState& s) noexcept {
  const auto& q = s.base_quat;  // world, w x y z (validated unit by the LCM bridge)
  return base_frame::base_R_pelvis(Eigen::Quaterniond(q[0], q[1], q[2], q[3]));
}

}  // namespace

Controller::Controller(const ControllerConfig& cfg, const RobotModel& model)
    : cfg_(cfg), model_(model), blender_(blender_config(cfg)), integrator_(integrator_config(cfg)),
      smoother_(smoother_config(cfg, model)), loco_smoother_(loco_config(cfg)),
      ik_left_(model_, Side::kLeft, ik_config(cfg)), ik_right_(model_, Side::kRight, ik_config(cfg)) {
  loco_smoother_.reset(cfg_.base_height_m);
  for (int i = 0; i < kNumBodyJoints; ++i) {
    leg_lower_rad_[static_cast<size_t>(i)] = model_.body_limits(i).lower_rad;
    leg_upper_rad_[static_cast<size_t>(i)] = model_.body_limits(i).upper_rad;
  }
}

CommandGains command_gains(Mode m, const ControllerConfig& c) noexcept {
  if (m == Mode::kEstop) return {0.0, c.estop_kd, 0.0, c.estop_kd, 0.0, c.hand_kd};
  return {c.waist_kp, c.waist_kd, c.arm_kp, c.arm_kd, c.hand_kp, c.hand_kd};
}

void Controller::set_error(const char* fmt, ...) noexcept {
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(last_error_, sizeof(last_error_), fmt, ap);
  va_end(ap);
  ++error_count_;
  last_error_us_ = cycle_t_us_;
}

void Controller::on_robot_state(const RobotState& s) noexcept {
  // Out of order: keep the newest, unless the kept one is stamped in the future (then it is not
  // trusted as "newest": a bad timestamp must not lock out every later state).
  if (have_state_ && s.timestamp_us < state_.timestamp_us && !state_from_future_) {
    ++states_out_of_order_;
    return;
  }
  state_ = s;
  state_from_future_ = false;
  if (!have_state_) {
    have_state_ = true;
    // First state: hold the measured posture.
    hold_measured(s);
    const double h = std::clamp(s.base_pos[2], cfg_.min_base_height_m, cfg_.max_base_height_m);
    loco_smoother_.reset(h);
    loco_target_ = {0, 0, 0, h};
    smoother_ready_ = true;
  }
}

void Controller::hold_measured(const RobotState& s) noexcept {
  JointVector q{}, dq{};
  for (int sdk = spec::kWaistFirst; sdk < spec::kWaistFirst + kSmoothedBodyJoints; ++sdk) {
    q[static_cast<size_t>(smoothed_body_index(sdk))] = s.q[static_cast<size_t>(sdk)];
    dq[static_cast<size_t>(smoothed_body_index(sdk))] = s.dq[static_cast<size_t>(sdk)];
  }
  for (int h = 0; h < spec::kNumHandJoints; ++h)
    q[static_cast<size_t>(smoothed_hand_index(h))] = s.hand_q[static_cast<size_t>(h)];
  smoother_.reset(q, &dq);
  smooth_in_.target_position_rad = q;
  smooth_in_.new_target = false;
  smooth_out_.position_rad = q;
  for (int i = 0; i < 3; ++i) waist_hold_[i] = s.q[static_cast<size_t>(spec::kWaistFirst + i)];
  for (int i = 0; i < spec::kArmDof; ++i) {
    ik_q_[0][i] = s.q[static_cast<size_t>(spec::kLeftArmFirst + i)];
    ik_q_[1][i] = s.q[static_cast<size_t>(spec::kRightArmFirst + i)];
  }
}

void Controller::on_chunk(const ChunkMessage& c, int64_t t_now_us) noexcept {
  cycle_t_us_ = t_now_us;
  ChunkView v;
  v.seq = c.seq;
  v.t_obs_us = c.obs_timestamp_us;
  v.step_period_s = c.step_period_s;
  v.num_steps = c.num_steps;
  v.action_dim = c.action_dim;
  v.actions = c.actions.data();
  // In ESTOP or FAULT a chunk is still validated and counted, never executed until RESET.
  const SubmitResult r = blender_.submit(v, t_now_us);
  if (!r.accepted()) {
    set_error("chunk seq %lld rejected: %s", static_cast<long long>(c.seq), reject_reason_name(r.reason));
    return;
  }
  last_accept_us_ = t_now_us;
  chunk_since_hold_ = true;
}

void Controller::on_operator(const OperatorCommand& c, int64_t t_now_us) noexcept {
  cycle_t_us_ = t_now_us;
  switch (c.action) {
    case OperatorAction::kStart:
      start_requested_ = true;
      operator_hold_ = false;
      break;
    case OperatorAction::kHold:
      if (mode_ == Mode::kRunning || mode_ == Mode::kIdle) enter(Mode::kHold, t_now_us, "operator HOLD");
      // Latched: fresh chunks do not resume an operator HOLD, only START (or RESET) does.
      if (mode_ == Mode::kHold) operator_hold_ = true;
      start_requested_ = false;
      break;
    case OperatorAction::kEstop: enter(Mode::kEstop, t_now_us, "operator ESTOP"); break;
    case OperatorAction::kReset:
      if (mode_ == Mode::kEstop || mode_ == Mode::kFault || mode_ == Mode::kHold) {
        blender_.reset();
        operator_hold_ = false;
        // Out of ESTOP (kp = 0: the arms sagged) or FAULT, the commanded posture restarts from the
        // measured one: restoring the gains on the old targets would snap the arms back at once.
        if ((mode_ == Mode::kEstop || mode_ == Mode::kFault) && have_state_) hold_measured(state_);
        enter(Mode::kIdle, t_now_us, "operator RESET");
      }
      break;
  }
}

void Controller::enter(Mode m, int64_t t_now_us, const char* why) noexcept {
  if (m == mode_) return;
  if (m == Mode::kRunning) anchor();
  if (m != Mode::kRunning) {
    smoother_.hold();
    integrator_.hold();
    // Zero the velocity command at once (not ramped): HOLD/ESTOP/FAULT stop the base.
    loco_smoother_.reset(loco_out_.height_m > 0 ? loco_out_.height_m : loco_target_.height_m);
    loco_target_.vx_m_s = loco_target_.vy_m_s = loco_target_.yaw_rate_rad_s = 0.0;
    chunk_since_hold_ = false;
    start_requested_ = false;
  }
  std::snprintf(mode_reason_, sizeof(mode_reason_), "%s -> %s: %s", mode_name(mode_), mode_name(m), why);
  if (m != Mode::kRunning && m != Mode::kIdle) set_error("%s", mode_reason_);
  mode_ = m;
  mode_since_us_ = t_now_us;
}

void Controller::anchor() noexcept {
  // FK of the commanded arm positions (waist held) -> integrator targets.
  BodyQ q = to_body(state_.q);
  for (int i = 0; i < 3; ++i) q[spec::kWaistFirst + i] = smooth_out_.position_rad[static_cast<size_t>(i)];
  for (int i = 0; i < spec::kArmDof; ++i) {
    q[spec::kLeftArmFirst + i] =
        smooth_out_.position_rad[static_cast<size_t>(smoothed_body_index(spec::kLeftArmFirst + i))];
    q[spec::kRightArmFirst + i] =
        smooth_out_.position_rad[static_cast<size_t>(smoothed_body_index(spec::kRightArmFirst + i))];
    ik_q_[0][i] = q[spec::kLeftArmFirst + i];
    ik_q_[1][i] = q[spec::kRightArmFirst + i];
  }
  for (int i = 0; i < 3; ++i) waist_hold_[i] = q[spec::kWaistFirst + i];
  const FkResult fk = model_.fk(q);
  const double h = loco_target_.height_m;
  // FK is in the pelvis link frame; the integrator's targets are in the base frame (base_frame.hpp).
  const Eigen::Matrix3d B_R_P = measured_base_R_pelvis(state_);
  integrator_.reset(base_frame::pelvis_to_base(fk.left_ee, B_R_P), base_frame::pelvis_to_base(fk.right_ee, B_R_P), h,
                    /*keep_grippers=*/true);
  integ_out_ = integrator_.targets();
}

void Controller::apply_action(const float* action) noexcept {
  if (!integrator_.step(action, integ_out_)) {
    set_error("integrator refused a non-finite action");
    return;
  }
  ArmIk* iks[2] = {&ik_left_, &ik_right_};
  // Targets are in the base frame; IK works in the pelvis link frame (base_frame.hpp).
  const Eigen::Matrix3d B_R_P = measured_base_R_pelvis(state_);
  const Eigen::Isometry3d targets[2] = {base_frame::base_to_pelvis(integ_out_.left_wrist, B_R_P),
                                        base_frame::base_to_pelvis(integ_out_.right_wrist, B_R_P)};
  bool windup = false;
  for (int s = 0; s < 2; ++s) {
    ArmQ q_out;
    ik_result_[s] = iks[s]->solve(targets[s], ik_q_[s], waist_hold_, q_out);
    if (ik_result_[s].status == IkStatus::kBadInput) {
      enter(Mode::kFault, cycle_t_us_, "IK got a non-finite target");
      return;
    }
    if (ik_result_[s].status == IkStatus::kUnreachable) {
      ++ik_unreachable_;
      set_error("%s wrist target unreachable: closest solution %.1f mm / %.2f deg off", s == 0 ? "left" : "right",
                ik_result_[s].pos_error_m * 1e3, ik_result_[s].rot_error_rad * 57.2958);
      windup = windup || (cfg_.ik_anti_windup && (ik_result_[s].pos_error_m > cfg_.ik_windup_pos_m ||
                                                  ik_result_[s].rot_error_rad > cfg_.ik_windup_rot_rad));
    }
    ik_q_[s] = q_out;
  }
  if (windup) {
    // Anti-windup: the unreachable wrist's target restarts from the pose actually reached, so the
    // target never runs away from the arm (the other wrist keeps its exact target).
    auto far = [&](int s) {
      return ik_result_[s].status == IkStatus::kUnreachable &&
             (ik_result_[s].pos_error_m > cfg_.ik_windup_pos_m || ik_result_[s].rot_error_rad > cfg_.ik_windup_rot_rad);
    };
    const Eigen::Isometry3d left =
        far(0) ? base_frame::pelvis_to_base(ik_left_.fk(ik_q_[0], waist_hold_), B_R_P) : integ_out_.left_wrist;
    const Eigen::Isometry3d right =
        far(1) ? base_frame::pelvis_to_base(ik_right_.fk(ik_q_[1], waist_hold_), B_R_P) : integ_out_.right_wrist;
    IntegratorOutput keep = integ_out_;
    integrator_.reset(left, right, keep.height_m, /*keep_grippers=*/true);
    integ_out_ = keep;
    integ_out_.left_wrist = left;
    integ_out_.right_wrist = right;
  }
  JointVector& t = smooth_in_.target_position_rad;
  for (int i = 0; i < 3; ++i) t[static_cast<size_t>(i)] = waist_hold_[i];
  for (int i = 0; i < spec::kArmDof; ++i) {
    t[static_cast<size_t>(smoothed_body_index(spec::kLeftArmFirst + i))] = ik_q_[0][i];
    t[static_cast<size_t>(smoothed_body_index(spec::kRightArmFirst + i))] = ik_q_[1][i];
  }
  for (int h = 0; h < spec::kNumHandJoints; ++h)
    t[static_cast<size_t>(smoothed_hand_index(h))] = integ_out_.hand_q_rad[static_cast<size_t>(h)];
  smooth_in_.new_target = true;
  loco_target_.vx_m_s = integ_out_.vx_m_s;
  loco_target_.vy_m_s = integ_out_.vy_m_s;
  loco_target_.yaw_rate_rad_s = integ_out_.yaw_rate_rad_s;
  loco_target_.height_m = integ_out_.height_m;
}

bool Controller::step(int64_t t, JointCommand& jc, LocoCommand& lc) noexcept {
  ++cycles_;
  cycle_t_us_ = t;
  // A state stamped further ahead than the clock-skew tolerance is not fresh (it would otherwise
  // stay "fresh" for as long as it is in the future, whatever happens to the robot).
  const int64_t state_age = have_state_ ? saturating_sub(t, state_.timestamp_us) : INT64_MAX;
  state_from_future_ = have_state_ && state_age < -static_cast<int64_t>(cfg_.max_future_ms * 1000.0);
  const bool fresh_state =
      have_state_ && !state_from_future_ && state_age <= static_cast<int64_t>(cfg_.state_timeout_ms * 1000.0);
  const bool fresh_chunk =
      last_accept_us_ != INT64_MIN && (t - last_accept_us_) <= static_cast<int64_t>(cfg_.chunk_timeout_ms * 1000.0);

  switch (mode_) {
    case Mode::kIdle:
      if (fresh_state && (start_requested_ || (cfg_.auto_start && fresh_chunk)) && blender_.remaining_steps(t) > 0)
        enter(Mode::kRunning, t, "start");
      break;
    case Mode::kRunning:
      if (!fresh_state) enter(Mode::kHold, t, "robot state stale");
      else if (!fresh_chunk) enter(Mode::kHold, t, "no fresh chunk");
      break;
    case Mode::kHold:
      if (fresh_state && !operator_hold_ && (chunk_since_hold_ || start_requested_) && fresh_chunk &&
          blender_.remaining_steps(t) > 0)
        enter(Mode::kRunning, t, "resume");
      break;
    case Mode::kFault:
    case Mode::kEstop: break;
  }

  smooth_in_.new_target = false;
  if (mode_ == Mode::kRunning) {
    StepAction sa;
    blender_.next_action(t, sa);
    if (!sa.available) {
      enter(Mode::kHold, t, "chunk plan ran out");
    } else if (sa.new_step) {
      apply_action(sa.action.data());
    }
  }
  if (!have_state_) return false;

  smoother_.update(smooth_in_, smooth_out_);
  // A ruckig error makes the smoother brake safely for that cycle; only a persistent one
  // (kSmootherErrorCycles in a row) is a FAULT.
  smoother_error_run_ = smooth_out_.result < 0 ? smoother_error_run_ + 1 : 0;
  if (smoother_error_run_ >= kSmootherErrorCycles && mode_ != Mode::kFault && mode_ != Mode::kEstop)
    enter(Mode::kFault, t, "joint smoother error (persistent)");
  loco_smoother_.update(loco_target_, loco_out_);
  fill_commands(t, jc, lc);
  return true;
}

void Controller::fill_commands(int64_t t, JointCommand& jc, LocoCommand& lc) noexcept {
  jc.timestamp_us = t;
  jc.seq = commands_;
  const bool estop = mode_ == Mode::kEstop;
  const CommandGains g = command_gains(mode_, cfg_);
  for (int i = 0; i < kNumBodyJoints; ++i) {
    const auto u = static_cast<size_t>(i);
    const int si = smoothed_body_index(i);
    if (si < 0) {  // legs: owned by the locomotion controller (kp = 0); never a command beyond a limit
      jc.q[u] = std::clamp(state_.q[u], leg_lower_rad_[u], leg_upper_rad_[u]);
      jc.dq[u] = 0.0;
      jc.kp[u] = 0.0;
      jc.kd[u] = 0.0;
      continue;
    }
    const bool waist = i < spec::kLeftArmFirst;
    jc.q[u] = smooth_out_.position_rad[static_cast<size_t>(si)];
    jc.dq[u] = estop ? 0.0 : smooth_out_.velocity_rad_s[static_cast<size_t>(si)];
    jc.kp[u] = waist ? g.waist_kp : g.arm_kp;
    jc.kd[u] = waist ? g.waist_kd : g.arm_kd;
  }
  for (int h = 0; h < spec::kNumHandJoints; ++h) {
    const auto u = static_cast<size_t>(h);
    jc.hand_q[u] = smooth_out_.position_rad[static_cast<size_t>(smoothed_hand_index(h))];
    jc.hand_kp[u] = g.hand_kp;
    jc.hand_kd[u] = g.hand_kd;
  }
  lc.timestamp_us = t;
  lc.seq = commands_++;
  const bool moving = mode_ == Mode::kRunning;
  lc.vx = moving ? loco_out_.vx_m_s : 0.0;
  lc.vy = moving ? loco_out_.vy_m_s : 0.0;
  lc.yaw_rate = moving ? loco_out_.yaw_rate_rad_s : 0.0;
  lc.base_height = loco_out_.height_m;
}

void Controller::record_cycle(double us, bool overrun) noexcept {
  if (overrun) ++overruns_;
  const auto bin = static_cast<size_t>(std::clamp(us, 0.0, 2000.0));
  ++cycle_hist_[bin];
  cycle_sum_us_ += us;
  cycle_max_us_ = std::max(cycle_max_us_, us);
  ++cycle_n_;
}

StatusSnapshot Controller::status(int64_t t) const noexcept {
  StatusSnapshot s;
  s.timestamp_us = t;
  s.mode = mode_;
  s.mode_since_us = mode_since_us_;
  std::snprintf(s.mode_reason, sizeof(s.mode_reason), "%s", mode_reason_);
  s.cycles = cycles_;
  s.overruns = overruns_;
  const BlenderCounters& b = blender_.counters();
  auto r = [&](RejectReason x) { return b.by_reason[static_cast<size_t>(x)]; };
  s.chunks_accepted = b.accepted;
  s.reject_stale = r(RejectReason::kStale) + r(RejectReason::kTooOld) + r(RejectReason::kFuture);
  s.reject_nonfinite = r(RejectReason::kNonFinite);
  s.reject_shape = r(RejectReason::kShape) + r(RejectReason::kStepPeriod);
  s.reject_bounds = r(RejectReason::kDiscrete) + r(RejectReason::kWristTranslation) + r(RejectReason::kWristRotation) +
                    r(RejectReason::kHeight);
  s.ik_unreachable = ik_unreachable_;
  s.active_chunk_seq = b.last_seq == INT64_MIN ? -1 : b.last_seq;
  s.last_chunk_age_us = last_accept_us_ == INT64_MIN ? -1 : saturating_sub(t, last_accept_us_);
  s.state_age_us = have_state_ ? saturating_sub(t, state_.timestamp_us) : -1;
  s.states_out_of_order = states_out_of_order_;
  if (cycle_n_ > 0) {
    s.cycle_mean_us = cycle_sum_us_ / static_cast<double>(cycle_n_);
    s.cycle_max_us = cycle_max_us_;
    const int64_t target = static_cast<int64_t>(std::ceil(0.99 * static_cast<double>(cycle_n_)));
    int64_t acc = 0;
    for (size_t i = 0; i < cycle_hist_.size(); ++i) {
      acc += cycle_hist_[i];
      if (acc >= target) {
        s.cycle_p99_us = static_cast<double>(i) + 1.0;  // upper edge of the 1 us bin
        break;
      }
    }
  }
  s.realtime_priority = realtime_;
  s.memory_locked = memory_locked_;
  s.error_count = error_count_;
  s.last_error_us = last_error_us_;
  std::snprintf(s.last_error, sizeof(s.last_error), "%s", last_error_);
  return s;
}

}  // namespace egohumanoid
