#pragma once
// Jerk-limited smoothing of the controller's targets at the control rate, with ruckig.
//
// JointSmoother: 31 joints = SDK body joints 12..28 (waist yaw, roll, pitch; left arm 7; right arm
// 7) followed by the 14 Dex3 hand joints (left 7, right 7, SDK order); see kSmoothedJoints and
// smoothed_index(). Targets (IK solutions, hand postures) arrive at 20 Hz; update() runs every
// control cycle and returns the next commanded position, velocity and acceleration.
//
// Groups. Four ruckig::Ruckig<N> instances: waist (3), left arm (7), right arm (7) with time
// synchronization, and hands (14) with none (each finger on its own). A body target is reached
// (as position plus a feed-forward velocity) at the next target instant (minimum duration = the
// target period), so a 20 Hz stream is followed on schedule without stopping at each waypoint.
//   feed-forward  v_t = velocity_feedforward * (q_t - q_t_previous) / target_period_s, limited to
//                 what allows a stop inside the position limits from q_t; zero for the first target
//                 after reset(), after a gap longer than feedforward_timeout_factor periods, and for
//                 the hands by default.
// Position limits (ruckig's free version has none) are enforced here, three ways:
//   1. targets are clamped into [lower + limit_margin_rad, upper - limit_margin_rad], and a
//      target's feed-forward velocity is limited so that a stop inside the limits stays possible;
//   2. stop guard: ruckig's next state is accepted only if the time-optimal jerk-limited full stop
//      from it (closed form, the joint's a_max and j_max) ends inside the limits; otherwise the
//      joint takes one cycle of that stop from its previous state instead (which, by the same
//      rule, could stop in time), so jerk and acceleration limits hold while it brakes
//      (`brake_interventions`, normal near limits);
//   3. last resort: the produced state is clamped into the position and velocity limits
//      (`position_interventions`, `velocity_interventions`: zero unless reset() starts in a state
//      that cannot stop in time).
// So no command ever leaves a joint's position or velocity limits.
//
// LocomotionSmoother: (vx, vy, yaw rate) through ruckig's velocity interface (jerk- and
// acceleration-limited, speeds capped) and the base height through its position interface.
//
// Thread: not thread-safe; the control thread owns both. Allocation: none after construction
// (checked by tests/cpp/test_smoother.cpp); update() never throws.

#include <array>
#include <cstdint>
#include <memory>

#include "egohumanoid/action_spec.hpp"

namespace egohumanoid {

inline constexpr int kSmoothedBodyJoints = 17;                                      // SDK body joints 12..28
inline constexpr int kSmoothedJoints = kSmoothedBodyJoints + spec::kNumHandJoints;  // 31
using JointVector = std::array<double, kSmoothedJoints>;

// Index in a JointVector of SDK body joint `sdk_body_index` (12..28), or -1.
constexpr int smoothed_body_index(int sdk_body_index) {
  return (sdk_body_index >= spec::kWaistFirst && sdk_body_index < spec::kWaistFirst + kSmoothedBodyJoints)
             ? sdk_body_index - spec::kWaistFirst
             : -1;
}
// Index in a JointVector of hand joint `hand_index` (0..13: left 7 then right 7).
constexpr int smoothed_hand_index(int hand_index) { return kSmoothedBodyJoints + hand_index; }

struct JointLimit {
  double lower_rad = 0.0;  // position limits [rad]
  double upper_rad = 0.0;
  double max_velocity_rad_s = 0.0;       // > 0
  double max_acceleration_rad_s2 = 0.0;  // > 0
  double max_jerk_rad_s3 = 0.0;          // > 0
  double velocity_feedforward = 1.0;     // [0, 1] fraction of the finite-difference target velocity
};

struct JointSmootherConfig {
  double control_period_s = 0.002;              // update() period [s] (500 Hz)
  double target_period_s = spec::kStepPeriodS;  // period of new targets [s] (20 Hz)
  double feedforward_timeout_factor = 1.5;      // no new target for this many periods: feed-forward 0
  double limit_margin_rad = 1e-3;               // targets stay this far inside the position limits [rad]
  // Per joint, JointVector order. No defaults: fill from the robot model/config (the G1's URDF
  // limits); the constructor rejects empty or inconsistent entries.
  std::array<JointLimit, kSmoothedJoints> joints{};
};

// Throws std::invalid_argument naming the joint index and field.
void validate_config(const JointSmootherConfig& c);

struct JointSmootherInput {
  JointVector target_position_rad{};  // latest targets [rad] (clamped into the limits here)
  bool new_target = false;            // true on the cycle a new 20 Hz target arrives
};

struct JointSmootherOutput {
  JointVector position_rad{};         // commanded position [rad], always within [lower, upper]
  JointVector velocity_rad_s{};       // [rad/s], always within +-max_velocity
  JointVector acceleration_rad_s2{};  // [rad/s^2]
  int result = 0;                     // worst group result: 0 working, 1 all targets reached, < 0 a
                                      // ruckig error (that group holds its position, velocity 0)
  bool new_calculation = false;       // some group recomputed its trajectory this cycle
  int brake_interventions = 0;        // joints the stop guard braked this cycle
  int position_interventions = 0;     // joints the last-resort clamp moved this cycle
  int velocity_interventions = 0;
  int targets_clamped = 0;  // targets moved into the limits this cycle (new targets only)
};

struct JointSmootherCounters {
  int64_t cycles = 0;
  int64_t recalculations = 0;  // cycles with at least one new ruckig calculation
  int64_t brake_interventions = 0;
  int64_t position_interventions = 0;
  int64_t velocity_interventions = 0;
  int64_t targets_clamped = 0;
  int64_t errors = 0;          // cycles in which a group returned a ruckig error
  int64_t sync_fallbacks = 0;  // group calculations retried unsynchronized after a ruckig
                               // synchronization error (then unsynchronized until the next target)
};

class JointSmoother {
 public:
  explicit JointSmoother(const JointSmootherConfig& config);  // throws std::invalid_argument
  ~JointSmoother();
  JointSmoother(const JointSmoother&) = delete;
  JointSmoother& operator=(const JointSmoother&) = delete;

  // Start from a measured state: positions [rad] clamped into the limits, velocities [rad/s]
  // (nullptr: zero) clamped into +-max_velocity, acceleration zero; target = that position.
  // Returns the number of joints that had to be clamped.
  int reset(const JointVector& q_rad, const JointVector* dq_rad_s = nullptr) noexcept;

  // One control cycle.
  void update(const JointSmootherInput& in, JointSmootherOutput& out) noexcept;

  // HOLD: keep the current targets, drop the feed-forward velocity (the joints come to rest there).
  void hold() noexcept;

  const JointSmootherCounters& counters() const noexcept { return counters_; }
  const JointSmootherConfig& config() const noexcept { return config_; }

  struct Impl;

 private:
  JointSmootherConfig config_;
  std::unique_ptr<Impl> impl_;  // allocated once in the constructor (keeps ruckig out of this header)
  JointSmootherCounters counters_;
};

struct LocomotionSmootherConfig {
  double control_period_s = 0.002;
  std::array<double, 3> max_speed{0.4, 0.4, 0.6};         // |vx| [m/s], |vy| [m/s], |yaw rate| [rad/s] caps
  std::array<double, 3> max_acceleration{0.5, 0.5, 1.0};  // [m/s^2, m/s^2, rad/s^2]
  std::array<double, 3> max_jerk{2.0, 2.0, 4.0};          // [m/s^3, m/s^3, rad/s^3]
  double height_min_m = 0.55;                             // base height range [m]
  double height_max_m = 0.80;
  double height_max_velocity_m_s = 0.2;
  double height_max_acceleration_m_s2 = 0.5;
  double height_max_jerk_m_s3 = 2.0;
};

void validate_config(const LocomotionSmootherConfig& c);  // throws std::invalid_argument

struct LocomotionCommand {
  double vx_m_s = 0.0;  // base frame velocity command
  double vy_m_s = 0.0;
  double yaw_rate_rad_s = 0.0;
  double height_m = 0.0;  // base height [m]
};

class LocomotionSmoother {
 public:
  explicit LocomotionSmoother(const LocomotionSmootherConfig& config);
  ~LocomotionSmoother();
  LocomotionSmoother(const LocomotionSmoother&) = delete;
  LocomotionSmoother& operator=(const LocomotionSmoother&) = delete;

  // Start at rest (velocity zero) at `height_m` (clamped into the range).
  void reset(double height_m) noexcept;
  // One control cycle: `target` is the integrator's latest command; returns the smoothed one.
  // Targets are capped to max_speed and the height range first.
  void update(const LocomotionCommand& target, LocomotionCommand& out) noexcept;

  struct Impl;

 private:
  LocomotionSmootherConfig config_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace egohumanoid
