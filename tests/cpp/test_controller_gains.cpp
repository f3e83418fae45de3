// The PD gains the controller commands in each mode (hands included), and a compile-time check
// that the pure control logic does not pull in LCM, threads or locks: controller.hpp and
// control_loop.hpp are included first, before anything else could bring those headers in.
#include "loop/control_loop.hpp"
#include "loop/controller.hpp"

#if defined(__lcm_cpp_hpp__)
#error "controller.hpp / control_loop.hpp include LCM: the control logic must not depend on the transport"
#endif
#if defined(_GLIBCXX_MUTEX) || defined(_GLIBCXX_SHARED_MUTEX) || defined(_GLIBCXX_CONDITION_VARIABLE)
#error "controller.hpp / control_loop.hpp include a lock header: the control thread never locks"
#endif
#if defined(_GLIBCXX_THREAD)
#error "controller.hpp / control_loop.hpp include <thread>: the control logic owns no threads"
#endif

#include <gtest/gtest.h>

#include "egohumanoid/robot_model.hpp"
#include "loop/controller_config.hpp"

using namespace egohumanoid;

namespace {

const RobotModel& model() {
  static const RobotModel m = RobotModel::from_urdf_file(resolve_repo_path("models/g1/g1_29dof_dex3.urdf"));
  return m;
}

ControllerConfig distinct_gains() {  // every gain a different number, so a mix-up shows
  ControllerConfig c;
  c.waist_kp = 201, c.waist_kd = 5.1, c.arm_kp = 81, c.arm_kd = 3.1, c.hand_kp = 5.5, c.hand_kd = 0.25,
  c.estop_kd = 2.9;
  return c;
}

}  // namespace

TEST(CommandGains, EveryModeButEstopHoldsWithTheConfiguredGains) {
  const ControllerConfig c = distinct_gains();
  for (Mode m : {Mode::kIdle, Mode::kRunning, Mode::kHold, Mode::kFault}) {
    const CommandGains g = command_gains(m, c);
    EXPECT_EQ(g.waist_kp, c.waist_kp) << mode_name(m);
    EXPECT_EQ(g.waist_kd, c.waist_kd) << mode_name(m);
    EXPECT_EQ(g.arm_kp, c.arm_kp) << mode_name(m);
    EXPECT_EQ(g.arm_kd, c.arm_kd) << mode_name(m);
    EXPECT_EQ(g.hand_kp, c.hand_kp) << mode_name(m) << ": the hands keep their grip";
    EXPECT_EQ(g.hand_kd, c.hand_kd) << mode_name(m);
  }
}

TEST(CommandGains, EstopIsDampingOnlyEverywhereHandsIncluded) {
  const ControllerConfig c = distinct_gains();
  const CommandGains g = command_gains(Mode::kEstop, c);
  EXPECT_EQ(g.waist_kp, 0.0);
  EXPECT_EQ(g.arm_kp, 0.0);
  EXPECT_EQ(g.waist_kd, c.estop_kd);
  EXPECT_EQ(g.arm_kd, c.estop_kd);
  EXPECT_EQ(g.hand_kp, 0.0) << "ESTOP: no position stiffness in the fingers either";
  EXPECT_EQ(g.hand_kd, c.hand_kd) << "ESTOP: the fingers keep their own damping";
}

// The commands the cycle sends carry those gains (HOLD by the operator, then ESTOP, then RESET).
TEST(CommandGains, TheCycleCommandsTheGainsOfItsMode) {
  const ControllerConfig c = distinct_gains();
  Controller ctl(c, model());
  RobotState s;
  s.base_pos = {0, 0, 0.75};
  JointCommand jc;
  LocoCommand lc;
  int64_t t = 1'000'000;
  auto cycle = [&] {
    t += 2000;
    s.timestamp_us = t;
    ctl.on_robot_state(s);
    EXPECT_TRUE(ctl.step(t, jc, lc));
  };
  auto expect = [&](Mode m) {
    ASSERT_EQ(ctl.mode(), m);
    const CommandGains g = command_gains(m, c);
    for (int h = 0; h < spec::kNumHandJoints; ++h) {
      EXPECT_EQ(jc.hand_kp[static_cast<size_t>(h)], g.hand_kp) << mode_name(m) << " hand " << h;
      EXPECT_EQ(jc.hand_kd[static_cast<size_t>(h)], g.hand_kd) << mode_name(m) << " hand " << h;
    }
    EXPECT_EQ(jc.kp[static_cast<size_t>(spec::kWaistFirst)], g.waist_kp) << mode_name(m);
    EXPECT_EQ(jc.kd[static_cast<size_t>(spec::kLeftArmFirst)], g.arm_kd) << mode_name(m);
    EXPECT_EQ(jc.kp[0], 0.0) << "legs: never the upper-body controller's";
  };
  cycle();
  expect(Mode::kIdle);
  ctl.on_operator({t, OperatorAction::kHold}, t);
  cycle();
  expect(Mode::kHold);
  ctl.on_operator({t, OperatorAction::kEstop}, t);
  cycle();
  expect(Mode::kEstop);
  ctl.on_operator({t, OperatorAction::kReset}, t);
  cycle();
  expect(Mode::kIdle);
}
