#pragma once
// The bridge's safety logic, free of DDS and LCM so tests drive it with an injected clock:
// soft start, ramp-out, guards and command limits. One thread (the bridge's loop) calls it.
//
// Phases: kWaiting (nothing is published until a fresh robot state AND a first controller command
// have arrived) -> kRampIn (weight 0 -> 1 and targets from the measured posture to the controller's
// over soft_start_s) -> kActive -> kRampOut (weight down at 1/ramp_out_s per second from where it
// was, holding the last safe targets; locomotion zero at once) -> kStopped (hands stopped, nothing
// more on the arm topic; latched until the bridge restarts). A trip on lost state with
// on_lost_state = damping goes to kDamping instead (kp 0, kd > 0 on every motor, published on).

#include <array>
#include <cstdint>
#include <string>

#include "dds_bridge/bridge_config.hpp"
#include "loop/messages.hpp"

namespace egohumanoid::dds {

inline constexpr int kBody = spec::kNumBodyJoints;  // 29
inline constexpr int kHand = spec::kNumHandJoints;  // 14
inline constexpr int kUpperFirst = 12;              // arm_sdk covers SDK indices 12-28

enum class Phase : int8_t { kWaiting = 0, kRampIn = 1, kActive = 2, kRampOut = 3, kStopped = 4, kDamping = 5 };
const char* phase_name(Phase p);

// What the robot reported (already CRC-checked and validated by the caller).
struct Measured {
  BodyVec q{}, dq{};                                 // [rad], [rad/s]
  std::array<std::array<int16_t, 2>, kBody> temp{};  // [casing, winding] [deg C]
  std::array<double, 4> quat{1, 0, 0, 0};            // pelvis IMU, w x y z
  std::array<double, 3> gyro{};                      // [rad/s]
};

struct JointLimitsTable {
  BodyVec lower{}, upper{}, velocity{};  // [rad], [rad], [rad/s] (SDK order, from the model)
  HandVec hand_lower{}, hand_upper{};
};

// The commands to publish this cycle.
struct Outputs {
  bool publish_body = false;  // a LowCmd_ (arm_sdk or lowcmd) goes out
  BodyVec q{}, dq{}, kp{}, kd{};
  double weight = 0;  // arm_sdk weight, motor_cmd[29].q
  bool publish_hands = false;
  bool hands_stop = false;  // kp = kd = 0 (with the timeout bit as configured)
  HandVec hand_q{}, hand_kp{}, hand_kd{};
  double vx = 0, vy = 0, yaw_rate = 0, base_height = 0;  // locomotion (zero when not active)
  bool loco_active = false;                              // RAMP_IN / ACTIVE: the velocities above are meant; else zero
};

struct SafetyCounters {
  int64_t commands = 0, commands_rejected = 0, targets_clamped = 0, steps_limited = 0, gains_clamped = 0;
  int64_t states = 0;
};

class SafetyCore {
 public:
  SafetyCore(const BridgeConfig& cfg, const JointLimitsTable& limits);

  // A validated robot state at t_us (bridge clock).
  void on_state(const Measured& m, int64_t t_us);
  // A controller joint command (LCM); non-finite commands are rejected (false, reason in why).
  bool on_joint_command(const JointCommand& c, int64_t t_us, std::string& why);
  void on_loco_command(const LocoCommand& c, int64_t t_us);
  // Ctrl-C, exit: ramp out with this reason (no effect once ramping out or stopped).
  void request_stop(const std::string& reason, int64_t t_us);

  // Runs the guards at t_us and computes what to publish. event: a new controller command arrived
  // (publish at the controller's rate); otherwise only timer-driven output (ramp-out, damping).
  Outputs step(int64_t t_us, bool event);

  Phase phase() const { return phase_; }
  double weight() const { return weight_; }
  bool tripped() const { return !trip_reason_.empty(); }
  const std::string& trip_reason() const { return trip_reason_; }
  const SafetyCounters& counters() const { return counters_; }
  bool finished() const { return phase_ == Phase::kStopped; }

 private:
  void trip(const std::string& reason, int64_t t_us, bool lost_state);
  void check_guards(int64_t t_us);
  void limit_targets(BodyVec& q, const BodyVec& prev);

  BridgeConfig cfg_;
  JointLimitsTable lim_;
  Phase phase_ = Phase::kWaiting;
  bool have_state_ = false, have_cmd_ = false, hands_stopped_ = false;
  int64_t t_state_ = 0, t_cmd_ = 0, t_phase_ = 0;
  double weight_ = 0, weight_at_ramp_out_ = 0;
  Measured last_;
  BodyVec start_q_{}, sent_q_{};
  JointCommand cmd_{};
  LocoCommand loco_{};
  std::string trip_reason_;
  SafetyCounters counters_;
};

}  // namespace egohumanoid::dds
