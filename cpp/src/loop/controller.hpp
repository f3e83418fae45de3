#pragma once
// Controller: one control cycle of the G1 upper-body loop, with the mode machine. The executable
// (cpp/apps/ego_controller.cpp) wraps it with the LCM bridge and a clock; tests drive it directly
// with an injected time.
//
// Each cycle at time t [us]:
//   inputs   robot states, chunks and operator commands handed over since the last cycle
//   modes    IDLE     -> RUNNING  first accepted chunk (auto_start) or operator START, state fresh
//            RUNNING  -> HOLD     no chunk accepted for chunk_timeout_ms, the plan ran out,
//                                 robot state stale (> state_timeout_ms) or operator HOLD
//            HOLD     -> RUNNING  a chunk accepted after entering HOLD (or operator START), state
//                                 fresh; an operator HOLD is latched: only START or RESET leaves it
//   A robot state stamped more than max_future_ms ahead of the clock is not fresh (forces HOLD).
//            any      -> ESTOP    operator ESTOP (kp = 0, damping only, zero velocity)
//            any      -> FAULT    internal failure (smoother error, non-finite IK input)
//            FAULT/ESTOP -> IDLE  operator RESET only (joint targets restart from the measured posture)
//   RUNNING  on each new 20 Hz grid step: blender action -> integrator (wrist targets in the pelvis
//            frame, height, velocity bins, grippers) -> IK per arm (warm start) -> joint targets;
//            every cycle: ruckig smoothing of arms + waist + hands, jerk-limited locomotion.
//   IDLE/HOLD/FAULT hold the joint targets (the smoother brings the joints to rest there), zero
//            velocity commands at once.
// Anchoring: on entering RUNNING the integrator's wrist targets are set to the FK of the joint
// positions currently commanded (equal to the measured ones at start-up), so deltas move the
// wrists from where the controller already holds them, without a jump and without accumulating
// the arms' tracking error.
//
// Gains per mode (command_gains()): RUNNING, IDLE, HOLD and FAULT command the configured PD gains
// (holding the targets); ESTOP commands kp = 0 everywhere, body kd = estop_kd and hand kd =
// hand_kd (damping only: the arms sag slowly, the fingers go soft; see README "Controller").
//
// Thread: everything is called from the control thread. Allocation and exceptions: only in the
// constructor; everything a cycle needs from the model is copied there.

#include <array>
#include <cstdint>
#include <memory>

#include "egohumanoid/blender.hpp"
#include "egohumanoid/ik.hpp"
#include "egohumanoid/integrator.hpp"
#include "egohumanoid/robot_model.hpp"
#include "loop/controller_config.hpp"
#include "loop/messages.hpp"
#include "loop/status_snapshot.hpp"
#include "smooth/smoother.hpp"

namespace egohumanoid {

// PD gains commanded in a mode.
struct CommandGains {
  double waist_kp, waist_kd, arm_kp, arm_kd, hand_kp, hand_kd;
};
CommandGains command_gains(Mode m, const ControllerConfig& c) noexcept;

class Controller {
 public:
  // Builds every component from the config and the model (limits from the URDF). Throws
  // std::invalid_argument / std::runtime_error naming what is wrong.
  Controller(const ControllerConfig& cfg, const RobotModel& model);

  void on_robot_state(const RobotState& s) noexcept;
  void on_chunk(const ChunkMessage& c, int64_t t_now_us) noexcept;
  void on_operator(const OperatorCommand& c, int64_t t_now_us) noexcept;

  // One cycle at t_now_us. Returns true when jc/lc hold commands to publish (false until the
  // first robot state arrived).
  bool step(int64_t t_now_us, JointCommand& jc, LocoCommand& lc) noexcept;

  // Cycle-time bookkeeping (the executable measures; tests may feed values).
  void record_cycle(double cycle_us, bool overrun) noexcept;
  void set_realtime(bool rt) noexcept { realtime_ = rt; }
  void set_memory_locked(bool locked) noexcept { memory_locked_ = locked; }
  // Errors reported so far (each replaced last_error); monotonic.
  int64_t error_count() const noexcept { return error_count_; }

  StatusSnapshot status(int64_t t_now_us) const noexcept;
  Mode mode() const noexcept { return mode_; }
  const ChunkBlender& blender() const noexcept { return blender_; }
  const ActionIntegrator& integrator() const noexcept { return integrator_; }
  // Wrist targets of the integrator (pelvis frame) and the last IK results.
  const IkResult& last_ik(Side s) const noexcept { return ik_result_[static_cast<int>(s)]; }

 private:
  void enter(Mode m, int64_t t_now_us, const char* why) noexcept;
  void anchor() noexcept;
  void hold_measured(const RobotState& s) noexcept;  // smoother, IK seeds and waist from a measured state
  void apply_action(const float* action) noexcept;
  void fill_commands(int64_t t_now_us, JointCommand& jc, LocoCommand& lc) noexcept;
  void set_error(const char* fmt, ...) noexcept __attribute__((format(printf, 2, 3)));

  ControllerConfig cfg_;
  RobotModel model_;  // own copy: FK is not thread-safe across copies' users
  ChunkBlender blender_;
  ActionIntegrator integrator_;
  JointSmoother smoother_;
  LocomotionSmoother loco_smoother_;
  ArmIk ik_left_, ik_right_;

  Mode mode_ = Mode::kIdle;
  bool have_state_ = false;
  bool smoother_ready_ = false;
  bool start_requested_ = false;
  bool chunk_since_hold_ = false;
  bool operator_hold_ = false;       // HOLD asked by the operator: only START or RESET leaves it
  bool state_from_future_ = false;   // the kept state is stamped beyond the clock-skew tolerance
  int64_t states_out_of_order_ = 0;  // states older than the kept one, dropped (counted)
  int64_t cycle_t_us_ = 0;           // time of the current call (step, on_chunk, on_operator)
  RobotState state_{};
  int64_t last_accept_us_ = INT64_MIN;
  int64_t mode_since_us_ = 0;
  char mode_reason_[160] = {0};  // "FROM -> TO: why" of the last mode change

  WaistQ waist_hold_ = WaistQ::Zero();
  ArmQ ik_q_[2] = {ArmQ::Zero(), ArmQ::Zero()};
  IkResult ik_result_[2];
  JointSmootherInput smooth_in_{};
  JointSmootherOutput smooth_out_{};
  LocomotionCommand loco_target_{};
  LocomotionCommand loco_out_{};
  IntegratorOutput integ_out_{};

  // counters
  int64_t cycles_ = 0, overruns_ = 0, ik_unreachable_ = 0;
  int64_t commands_ = 0;                           // command pairs produced (their seq)
  static constexpr int kSmootherErrorCycles = 25;  // 50 ms at 500 Hz
  int smoother_error_run_ = 0;
  std::array<int64_t, 2001> cycle_hist_{};  // 1 us bins, last = overflow
  double cycle_sum_us_ = 0, cycle_max_us_ = 0;
  int64_t cycle_n_ = 0;
  bool realtime_ = false;
  bool memory_locked_ = false;
  std::array<double, spec::kNumBodyJoints> leg_lower_rad_{}, leg_upper_rad_{};  // from the model, for legs' q
  int64_t error_count_ = 0;
  int64_t last_error_us_ = -1;
  char last_error_[160] = {0};
};

}  // namespace egohumanoid
