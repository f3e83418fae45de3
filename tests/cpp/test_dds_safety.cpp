// The bridge's safety core with an injected clock: soft start and ramp-out timings, each guard,
// limits and the step limit, and that nothing is published before a fresh state.
#include <gtest/gtest.h>

#include <cmath>

#include "dds_bridge/safety.hpp"

using namespace egohumanoid;
using namespace egohumanoid::dds;

namespace {
constexpr int64_t kMs = 1000, kS = 1'000'000, kDt = 2 * kMs;

JointLimitsTable limits() {
  JointLimitsTable t;
  t.lower.fill(-2.0), t.upper.fill(2.0), t.velocity.fill(20.0);
  t.hand_lower.fill(-1.0), t.hand_upper.fill(1.0);
  return t;
}
Measured standing() {
  Measured m;
  for (std::size_t i = 0; i < 29; ++i) m.q[i] = 0.1;
  m.temp.fill({40, 50});
  return m;
}
JointCommand command(double q) {
  JointCommand c;
  c.q.fill(q), c.kp.fill(60), c.kd.fill(1.5), c.hand_kp.fill(1.0), c.hand_kd.fill(0.2);
  return c;
}

struct Rig {
  BridgeConfig cfg;
  SafetyCore core;
  int64_t t = 10 * kS;
  std::string why;
  explicit Rig(BridgeConfig c = {}) : cfg(c), core(c, limits()) {}
  // One 500 Hz cycle: state + controller command + step.
  Outputs cycle(double q_cmd, const Measured& m = standing(), bool send_cmd = true) {
    t += kDt;
    core.on_state(m, t);
    if (send_cmd) {
      EXPECT_TRUE(core.on_joint_command(command(q_cmd), t, why));
    }
    return core.step(t, send_cmd);
  }
  void run_active() {
    for (int i = 0; i < 2 * 500 * 3; ++i) cycle(0.1);
    ASSERT_EQ(core.phase(), Phase::kActive);
  }
};
}  // namespace

TEST(DdsSafety, NothingBeforeAFreshStateAndACommand) {
  Rig r;
  EXPECT_FALSE(r.core.step(r.t, true).publish_body);
  std::string why;
  ASSERT_TRUE(r.core.on_joint_command(command(0.3), r.t, why));
  EXPECT_FALSE(r.core.step(r.t, true).publish_body);  // a command, no state
  EXPECT_EQ(r.core.phase(), Phase::kWaiting);
  const Outputs o = r.cycle(0.3);
  EXPECT_TRUE(o.publish_body);
  EXPECT_EQ(r.core.phase(), Phase::kRampIn);
}

TEST(DdsSafety, SoftStartBeginsAtTheMeasuredPostureAndRampsTheWeightOverTheConfiguredTime) {
  Rig r;
  Outputs o = r.cycle(0.5);  // the controller wants 0.5, the robot stands at 0.1
  EXPECT_NEAR(o.q[20], 0.1, 1e-9);
  EXPECT_NEAR(o.weight, 0.0, 1e-9);
  const int64_t t0 = r.t;
  double last_w = 0;
  while (r.core.phase() == Phase::kRampIn) {
    o = r.cycle(0.5);
    ASSERT_GE(o.weight, last_w);
    last_w = o.weight;
  }
  const double ramp_s = static_cast<double>(r.t - t0) / kS;
  EXPECT_NEAR(ramp_s, r.cfg.soft_start_s, 0.003);
  EXPECT_DOUBLE_EQ(o.weight, 1.0);
  EXPECT_NEAR(o.q[20], 0.5, 1e-9);
  EXPECT_EQ(o.q[3], 0.1);  // legs: never commanded on arm_sdk (the measured q, kp 0)
  EXPECT_EQ(o.kp[3], 0.0);
}

TEST(DdsSafety, RampOutTakesTheConfiguredTimeHoldsTargetsThenStopsHands) {
  Rig r;
  r.run_active();
  const Outputs held = r.cycle(0.1);
  r.core.request_stop("test", r.t);
  EXPECT_EQ(r.core.trip_reason(), "test");
  const int64_t t0 = r.t;
  Outputs o;
  int n = 0;
  while (r.core.phase() == Phase::kRampOut) {
    std::string why;  // commands after the stop move nothing and publish nothing
    ASSERT_TRUE(r.core.on_joint_command(command(1.5), r.t, why));
    EXPECT_FALSE(r.core.step(r.t, true).publish_body);
    o = r.cycle(1.5, standing(), false);
    EXPECT_FALSE(o.loco_active);  // locomotion zero at once
    EXPECT_NEAR(o.q[20], held.q[20], 1e-12);
    ++n;
  }
  EXPECT_NEAR(static_cast<double>(r.t - t0) / kS, r.cfg.ramp_out_s, 0.003);
  EXPECT_GE(static_cast<double>(r.t - t0) / kS, 2.0);
  EXPECT_EQ(o.weight, 0.0);
  EXPECT_TRUE(o.publish_hands && o.hands_stop);
  EXPECT_EQ(r.core.phase(), Phase::kStopped);
  EXPECT_FALSE(r.cycle(0.1).publish_body);  // latched
}

TEST(DdsSafety, ControllerSilenceRampsOut) {
  Rig r;
  r.run_active();
  for (int i = 0; i < 99; ++i) r.cycle(0.1, standing(), false);  // 198 ms
  EXPECT_EQ(r.core.phase(), Phase::kActive);
  for (int i = 0; i < 3; ++i) r.cycle(0.1, standing(), false);
  EXPECT_EQ(r.core.phase(), Phase::kRampOut);
  EXPECT_NE(r.core.trip_reason().find("controller silent"), std::string::npos);
}

TEST(DdsSafety, EachGuardTrips) {
  struct Case {
    const char* expect;
    void (*inject)(Measured&);
  };
  const Case cases[] = {
      {"joint velocity", [](Measured& m) { m.dq[17] = 11.0; }},
      {"motor temperature",
       [](Measured& m) {
         m.temp[25] = {86, 60};
       }},
      {"motor temperature",
       [](Measured& m) {
         m.temp[2] = {50, 121};
       }},
      {"IMU tilt",
       [](Measured& m) {
         m.quat = {std::cos(0.55), std::sin(0.55), 0, 0};
       }},  // 1.1 rad roll
      {"IMU gyro",
       [](Measured& m) {
         m.gyro = {0, 6.5, 0};
       }},
  };
  for (const auto& c : cases) {
    Rig r;
    r.run_active();
    Measured bad = standing();
    c.inject(bad);
    r.cycle(0.1, bad);
    EXPECT_EQ(r.core.phase(), Phase::kRampOut) << c.expect;
    EXPECT_NE(r.core.trip_reason().find(c.expect), std::string::npos) << r.core.trip_reason();
  }
  Rig ok;  // just below every threshold: no trip
  ok.run_active();
  Measured m = standing();
  m.dq[17] = 9.9, m.temp[25] = {85, 120}, m.gyro = {0, 5.9, 0}, m.quat = {std::cos(0.45), std::sin(0.45), 0, 0};
  ok.cycle(0.1, m);
  EXPECT_EQ(ok.core.phase(), Phase::kActive) << ok.core.trip_reason();
}

TEST(DdsSafety, LostStateRampsOutOrDampsAsConfigured) {
  for (const char* action : {"ramp_out", "damping"}) {
    BridgeConfig cfg;
    cfg.on_lost_state = action;
    Rig r(cfg);
    r.run_active();
    std::string why;
    for (int i = 0; i < 510; ++i) {  // commands keep coming, states do not
      r.t += kDt;
      ASSERT_TRUE(r.core.on_joint_command(command(0.1), r.t, why));
      r.core.step(r.t, true);
      r.core.step(r.t, false);
    }
    EXPECT_NE(r.core.trip_reason().find("rt/lowstate lost"), std::string::npos);
    if (std::string(action) == "damping") {
      const Outputs o = r.core.step(r.t, false);
      EXPECT_EQ(r.core.phase(), Phase::kDamping);
      EXPECT_EQ(o.kp[20], 0.0);
      EXPECT_GT(o.kd[20], 0.0);
    } else {
      EXPECT_EQ(r.core.phase(), Phase::kRampOut);
    }
  }
}

TEST(DdsSafety, TargetsClampedToLimitsAndStepLimited) {
  BridgeConfig cfg;
  cfg.soft_start_s = 0;
  Rig r(cfg);
  Outputs o = r.cycle(0.1);
  o = r.cycle(5.0);  // beyond the limit (2.0) and far beyond one step
  EXPECT_NEAR(o.q[20], 0.1 + cfg.max_step_rad, 1e-12);
  for (int i = 0; i < 100; ++i) o = r.cycle(5.0);
  EXPECT_DOUBLE_EQ(o.q[20], 2.0);
  EXPECT_GT(r.core.counters().targets_clamped, 0);
  EXPECT_GT(r.core.counters().steps_limited, 0);
  std::string why;
  JointCommand bad = command(0.1);
  bad.q[16] = NAN;
  EXPECT_FALSE(r.core.on_joint_command(bad, r.t, why));
  EXPECT_EQ(r.core.counters().commands_rejected, 1);
}
