// The controller's mode machine and cycle under an injected clock (no LCM, no threads).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

#include "alloc_counter.hpp"
#include "egohumanoid/robot_model.hpp"
#include "loop/controller.hpp"
#include "loop/controller_config.hpp"
#include "test_chunks.hpp"

using namespace egohumanoid;

namespace {

constexpr int64_t kPeriod = 2000;  // 500 Hz [us]
constexpr int64_t kStep = 50000;   // 20 Hz [us]

const RobotModel& model() {
  static const RobotModel m = RobotModel::from_urdf_file(resolve_repo_path("models/g1/g1_29dof_dex3.urdf"));
  return m;
}

RobotState standing(int64_t t) {
  RobotState s;
  s.timestamp_us = t;
  s.q[18] = 0.3;  // elbows bent as in the default pose
  s.q[25] = 0.3;
  s.q[16] = 0.1;
  s.q[23] = -0.1;
  s.base_pos = {0, 0, 0.75};
  return s;
}

// Action `step` of a chunk (spec::kActionDim floats).
float* row(ChunkMessage& c, int step) {
  return c.actions.data() + static_cast<std::ptrdiff_t>(step) * spec::kActionDim;
}

// Every step: the left wrist moves `left_dx` along its x, the vx bin is `vx_bin`.
ChunkMessage chunk(int64_t seq, int64_t t_obs, float left_dx = 0.0f, float vx_bin = 0.0f) {
  ChunkMessage c = test_support::zero_chunk(seq, t_obs);
  for (int i = 0; i < spec::kChunkLength; ++i) {
    row(c, i)[spec::kLeftWrist] = left_dx;
    row(c, i)[spec::kLocomotion] = vx_bin;
  }
  return c;
}

// The left wrist's pose (base frame) at the commanded posture.
Eigen::Isometry3d commanded_left_wrist(const JointCommand& jc) {
  BodyQ q;
  for (int i = 0; i < spec::kNumBodyJoints; ++i) q[i] = jc.q[static_cast<size_t>(i)];
  return model().ee_pose(Side::kLeft, q);
}

struct Rig {
  ControllerConfig cfg;
  Controller ctl;
  JointCommand jc;
  LocoCommand lc;
  int64_t t = 1'000'000;
  bool have_cmd = false;
  Rig() : cfg(), ctl(cfg, model()) {}
  explicit Rig(const ControllerConfig& c) : cfg(c), ctl(cfg, model()) {}
  // Advance n cycles; the "robot" reports the commanded posture back (perfect tracking).
  void run(int n, bool feed_state = true) {
    if (feed_state) run_with(n, [](RobotState&, int) {});
    else run_with(n, {});
  }
  // The same with cycle i's state changed by edit(state, i) before it is fed (no state when empty).
  void run_with(int n, const std::function<void(RobotState&, int)>& edit) {
    for (int i = 0; i < n; ++i) {
      t += kPeriod;
      if (edit) {
        RobotState s = standing(t);
        if (have_cmd) {
          s.q = jc.q;
          s.hand_q = jc.hand_q;
        }
        edit(s, i);
        ctl.on_robot_state(s);
      }
      have_cmd = ctl.step(t, jc, lc) || have_cmd;
    }
  }
  // Two cycles of state, chunk `seq` (all zero), then `cycles` more: RUNNING.
  void start(int64_t seq = 1, int cycles = 2) {
    run(2);
    ctl.on_chunk(chunk(seq, t), t);
    run(cycles);
  }
};

}  // namespace

TEST(Controller, NoCommandsBeforeFirstState) {
  Rig r;
  EXPECT_FALSE(r.ctl.step(r.t, r.jc, r.lc));
  EXPECT_EQ(r.ctl.mode(), Mode::kIdle);
}

TEST(Controller, IdleHoldsMeasuredPostureThenRunsOnChunk) {
  Rig r;
  r.run(5);
  EXPECT_EQ(r.ctl.mode(), Mode::kIdle);
  EXPECT_NEAR(r.jc.q[18], 0.3, 1e-9);  // left elbow held where measured
  EXPECT_EQ(r.jc.kp[0], 0.0);          // legs belong to the locomotion controller
  r.ctl.on_chunk(chunk(1, r.t), r.t);
  r.run(1);
  EXPECT_EQ(r.ctl.mode(), Mode::kRunning);
}

TEST(Controller, HoldWithoutFreshChunkZeroesVelocityAndResumes) {
  Rig r;
  r.run(2);
  r.ctl.on_chunk(chunk(1, r.t, 0.0f, 1.0f), r.t);                             // walk forward
  const int timeout_cycles = static_cast<int>(r.cfg.chunk_timeout_ms / 2.0);  // 2 ms cycles
  r.run(timeout_cycles);                                                      // up to the chunk timeout
  ASSERT_EQ(r.ctl.mode(), Mode::kRunning);
  EXPECT_GT(r.lc.vx, 0.0);
  r.run(2);  // past the timeout
  EXPECT_EQ(r.ctl.mode(), Mode::kHold);
  EXPECT_EQ(r.lc.vx, 0.0);
  EXPECT_EQ(r.lc.vy, 0.0);
  EXPECT_EQ(r.lc.yaw_rate, 0.0);
  r.ctl.on_chunk(chunk(2, r.t), r.t);
  r.run(1);
  EXPECT_EQ(r.ctl.mode(), Mode::kRunning);
}

TEST(Controller, StaleStateForcesHold) {
  Rig r;
  r.start();
  ASSERT_EQ(r.ctl.mode(), Mode::kRunning);
  r.run(30, /*feed_state=*/false);  // 60 ms without state > 50 ms timeout
  EXPECT_EQ(r.ctl.mode(), Mode::kHold);
}

TEST(Controller, EstopNeedsReset) {
  Rig r;
  r.start();
  r.ctl.on_operator({r.t, OperatorAction::kEstop}, r.t);
  r.run(1);
  EXPECT_EQ(r.ctl.mode(), Mode::kEstop);
  for (int i = spec::kWaistFirst; i < spec::kNumBodyJoints; ++i) EXPECT_EQ(r.jc.kp[static_cast<size_t>(i)], 0.0);
  EXPECT_GT(r.jc.kd[20], 0.0);
  r.ctl.on_chunk(chunk(2, r.t), r.t);  // chunks do not leave ESTOP
  r.run(3);
  EXPECT_EQ(r.ctl.mode(), Mode::kEstop);
  r.ctl.on_operator({r.t, OperatorAction::kReset}, r.t);
  r.run(1);
  EXPECT_EQ(r.ctl.mode(), Mode::kIdle);
  r.ctl.on_chunk(chunk(1, r.t), r.t);  // numbering may restart after RESET
  r.run(1);
  EXPECT_EQ(r.ctl.mode(), Mode::kRunning);
}

TEST(Controller, RejectionsAreCountedAndReported) {
  Rig r;
  r.run(2);
  r.ctl.on_chunk(chunk(5, r.t), r.t);
  r.ctl.on_chunk(chunk(5, r.t), r.t);  // same seq: stale
  ChunkMessage nan = chunk(6, r.t);
  nan.actions[3] = std::nanf("");
  r.ctl.on_chunk(nan, r.t);
  ChunkMessage shape = chunk(7, r.t);
  shape.num_steps = 20;
  r.ctl.on_chunk(shape, r.t);
  r.ctl.on_chunk(chunk(8, r.t, 0.5f), r.t);  // 0.5 m per step: out of bounds
  const StatusSnapshot s = r.ctl.status(r.t);
  EXPECT_EQ(s.chunks_accepted, 1);
  EXPECT_EQ(s.reject_stale, 1);
  EXPECT_EQ(s.reject_nonfinite, 1);
  EXPECT_EQ(s.reject_shape, 1);
  EXPECT_EQ(s.reject_bounds, 1);
  EXPECT_NE(std::string(s.last_error).find("seq 8"), std::string::npos) << s.last_error;
}

TEST(Controller, ModeReasonSaysWhyTheModeChangedAndLaterErrorsDoNotReplaceIt) {
  // last_error is the newest error of any kind; the reason of the current mode is kept apart, so an
  // operator (or a test) still sees why the controller holds after other errors came in.
  Rig r;
  EXPECT_STREQ(r.ctl.status(r.t).mode_reason, "");
  r.start(1, 1);
  StatusSnapshot s = r.ctl.status(r.t);
  ASSERT_EQ(s.mode, Mode::kRunning);
  EXPECT_STREQ(s.mode_reason, "IDLE -> RUNNING: start");
  EXPECT_EQ(s.mode_since_us, r.t);
  r.run(100);  // 200 ms without a chunk: beyond chunk_timeout_ms (90)
  s = r.ctl.status(r.t);
  ASSERT_EQ(s.mode, Mode::kHold);
  EXPECT_STREQ(s.mode_reason, "RUNNING -> HOLD: no fresh chunk");
  const int64_t held_since = s.mode_since_us;
  EXPECT_GT(held_since, 1'000'000);
  EXPECT_LT(held_since, r.t);
  r.ctl.on_chunk(chunk(1, r.t), r.t);  // stale: an error of its own
  r.run(1);
  s = r.ctl.status(r.t);
  EXPECT_NE(std::string(s.last_error).find("chunk seq 1 rejected"), std::string::npos) << s.last_error;
  EXPECT_STREQ(s.mode_reason, "RUNNING -> HOLD: no fresh chunk");
  EXPECT_EQ(s.mode_since_us, held_since);
  r.ctl.on_chunk(chunk(2, r.t), r.t);
  r.run(1);
  s = r.ctl.status(r.t);
  ASSERT_EQ(s.mode, Mode::kRunning);
  EXPECT_STREQ(s.mode_reason, "HOLD -> RUNNING: resume");
}

TEST(Controller, LeftWristDeltasMoveTheCommandedWristInTheBaseFrame) {
  ControllerConfig cfg;
  cfg.chunk_timeout_ms = 5000;  // one chunk covers the whole motion
  Rig r(cfg);
  r.run(2);
  const Eigen::Isometry3d T0 = commanded_left_wrist(r.jc);
  // 5 steps of 1 cm along the wrist's own x, then zeros: the wrist x axis is fixed (no rotation),
  // so the displacement in the base frame is 5 cm along R0 * x (10 cm is beyond the G1 arm's reach here).
  ChunkMessage c = chunk(1, r.t);
  for (int i = 0; i < 5; ++i) row(c, i)[spec::kLeftWrist] = 0.01f;
  r.ctl.on_chunk(c, r.t);
  r.run(750);  // 1.5 s: 0.5 s of motion, then settling
  const Eigen::Isometry3d T1 = commanded_left_wrist(r.jc);
  const Eigen::Vector3d expect = T0.translation() + T0.linear() * Eigen::Vector3d(0.05, 0, 0);
  EXPECT_LT((T1.translation() - expect).norm(), 2e-3)
      << "moved " << (T1.translation() - T0.translation()).transpose() << " expected "
      << (expect - T0.translation()).transpose() << " target "
      << (r.ctl.integrator().targets().left_wrist.translation() - T0.translation()).transpose() << " ik status "
      << static_cast<int>(r.ctl.last_ik(Side::kLeft).status) << " from " << T0.translation().transpose();
  EXPECT_EQ(r.ctl.mode(), Mode::kRunning);
}

TEST(Controller, CommandsStayWithinJointLimitsUnderRandomChunks) {
  Rig r;
  r.run(2);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  const int n_chunks = std::getenv("EGO_TEST_ITERATIONS") ? std::atoi(std::getenv("EGO_TEST_ITERATIONS")) : 40;
  BodyVec prev = r.jc.q;
  for (int k = 0; k < n_chunks; ++k) {
    ChunkMessage c = chunk(k + 1, r.t);
    for (int i = 0; i < spec::kChunkLength; ++i) {
      for (int d = 0; d < 2 * spec::kWristSize; ++d)
        row(c, i)[d] = (d % 6 < 3 ? 0.025f : 0.18f) * u(rng);  // both wrists
      row(c, i)[spec::kGripper] = u(rng) > 0 ? 1.f : 0.f;
    }
    r.ctl.on_chunk(c, r.t);
    for (int j = 0; j < 40; ++j) {
      r.run(1);
      for (int sdk = spec::kWaistFirst; sdk < spec::kNumBodyJoints; ++sdk) {
        const JointLimits& L = model().body_limits(sdk);
        const double q = r.jc.q[static_cast<size_t>(sdk)];
        ASSERT_GE(q, L.lower_rad - 1e-9) << "joint " << sdk;
        ASSERT_LE(q, L.upper_rad + 1e-9) << "joint " << sdk;
        ASSERT_LE(std::abs(r.jc.dq[static_cast<size_t>(sdk)]), std::min(3.0, L.velocity_rad_s) + 1e-6)
            << "joint " << sdk;
        ASSERT_LE(std::abs(q - prev[static_cast<size_t>(sdk)]), 3.0 * 0.002 + 1e-6) << "joint " << sdk;
      }
      prev = r.jc.q;
    }
  }
  EXPECT_EQ(r.ctl.mode(), Mode::kRunning);
}

TEST(ControllerConfig, UnknownKeysAreRejectedWithASuggestion) {
  EXPECT_THROW(parse_controller_config("loop: {rate_hx: 500}"), std::runtime_error);
  try {
    parse_controller_config("loop: {rate_hx: 500}");
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("did you mean 'loop.rate_hz'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_controller_config("timeouts: {chunk_timeout_ms: -1}"), std::runtime_error);
  EXPECT_THROW(parse_controller_config("chunk: {max_overlap: abc}"), std::runtime_error);
  try {
    parse_controller_config("chunk: {num_steps: 50}");
    ADD_FAILURE() << "chunk.num_steps accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("chunk_length in config/action_space.yaml"), std::string::npos) << e.what();
  }
  const ControllerConfig c = load_controller_config(resolve_repo_path("config/controller.yaml"));
  EXPECT_DOUBLE_EQ(c.rate_hz, 500.0);
}

TEST(ControllerConfig, RealtimeOptionsParseAndMemoryLockShowsInTheStatus) {
  const ControllerConfig c = parse_controller_config("loop: {lock_memory: true, receive_priority: 60}\n");
  EXPECT_TRUE(c.lock_memory);
  EXPECT_EQ(c.receive_priority, 60);
  EXPECT_FALSE(ControllerConfig{}.lock_memory) << "off by default (laptops, CI)";
  Rig r(c);
  EXPECT_FALSE(r.ctl.status(0).memory_locked);
  r.ctl.set_memory_locked(true);
  EXPECT_TRUE(r.ctl.status(0).memory_locked);
}

TEST(Controller, AntiWindupUnreachableTargetRestartsFromTheReachedPose) {
  ControllerConfig cfg;
  cfg.chunk_timeout_ms = 5000;
  cfg.left_max_m = {2.0, 2.0, 2.0};  // let the target leave the arm's reach (no workspace clamp)
  Rig r(cfg);
  r.run(2);
  ChunkMessage c = chunk(1, r.t);
  for (int i = 0; i < 20; ++i) row(c, i)[spec::kLeftWrist] = 0.015f;   // +30 cm: out of reach
  for (int i = 40; i < 45; ++i) row(c, i)[spec::kLeftWrist] = -0.01f;  // rest, then back 5 cm
  r.ctl.on_chunk(c, r.t);
  r.run(25 * 40);  // out and rest
  const Eigen::Isometry3d T_far = commanded_left_wrist(r.jc);
  const int64_t unreachable_far = r.ctl.status(r.t).ik_unreachable;
  r.run(25 * 9 + 500);  // the 5 return steps, then settling (the plan runs out: HOLD)
  const Eigen::Isometry3d T_back = commanded_left_wrist(r.jc);
  const double back = (T_far.translation() - T_back.translation()).dot(T_far.linear().col(0));
  EXPECT_GT(unreachable_far, 0);
  EXPECT_EQ(r.ctl.status(r.t).ik_unreachable, unreachable_far) << "the way back is reachable";
  EXPECT_LT((r.ctl.integrator().targets().left_wrist.translation() - T_back.translation()).norm(), 2e-3);
  EXPECT_NEAR(back, 0.05, 0.01) << "the wrist should come back 5 cm at once, not wait for the target to return";
}

TEST(Controller, NoAllocationInTheCycleAfterConstruction) {
  Rig r;
  r.run(2);
  ChunkMessage c = chunk(1, r.t, 0.004f, 1.0f);
  for (int i = 0; i < spec::kChunkLength; ++i) row(c, i)[spec::kGripper] = i % 10 < 5 ? 1.f : 0.f;
  r.ctl.on_chunk(c, r.t);  // warm-up: one chunk through every path
  r.run(60);
  const long before = g_allocations.load();
  for (int k = 0; k < 10; ++k) {
    c.seq = 2 + k;
    c.obs_timestamp_us = r.t;
    r.ctl.on_chunk(c, r.t);
    r.run(25);
    (void)r.ctl.status(r.t);
  }
  r.run(100);  // into HOLD (no fresh chunk) and through it
  r.ctl.on_operator({r.t, OperatorAction::kEstop}, r.t);
  r.run(5);
  // Every other mode change and its error text: RESET out of ESTOP, START, operator HOLD, RESET,
  // a rejected chunk, and a state that makes the cycle stale (HOLD: robot state stale).
  r.ctl.on_operator({r.t, OperatorAction::kReset}, r.t);
  r.run(3);
  r.ctl.on_operator({r.t, OperatorAction::kStart}, r.t);
  c.seq = 100;
  c.obs_timestamp_us = r.t;
  r.ctl.on_chunk(c, r.t);
  r.run(10);
  r.ctl.on_operator({r.t, OperatorAction::kHold}, r.t);
  r.run(3);
  r.ctl.on_operator({r.t, OperatorAction::kReset}, r.t);
  c.seq = 101;
  c.actions[5] = std::nanf("");
  r.ctl.on_chunk(c, r.t);
  r.run(30, /*feed_state=*/false);
  (void)r.ctl.status(r.t);
  EXPECT_EQ(g_allocations.load() - before, 0) << "the control cycle allocated";
}

// Review: an operator HOLD was left by the policy's next chunk (within ~50 ms of streaming), so
// the operator could not hold the robot while a policy runs. It is latched until START or RESET.
TEST(Controller, OperatorHoldIsLatchedUntilStart) {
  Rig r;
  int64_t seq = 1;
  r.start(seq);
  ASSERT_EQ(r.ctl.mode(), Mode::kRunning);
  r.ctl.on_operator({r.t, OperatorAction::kHold}, r.t);
  for (int k = 0; k < 10; ++k) {  // the policy keeps streaming at 20 Hz
    r.ctl.on_chunk(chunk(++seq, r.t), r.t);
    r.run(25);
    ASSERT_EQ(r.ctl.mode(), Mode::kHold) << "a chunk left an operator HOLD";
    EXPECT_EQ(r.lc.vx, 0.0);
  }
  r.ctl.on_operator({r.t, OperatorAction::kStart}, r.t);
  r.ctl.on_chunk(chunk(++seq, r.t), r.t);
  r.run(1);
  EXPECT_EQ(r.ctl.mode(), Mode::kRunning);
  // A HOLD for a missing chunk is not latched: the next chunk resumes.
  r.run(60);
  ASSERT_EQ(r.ctl.mode(), Mode::kHold);
  r.ctl.on_chunk(chunk(++seq, r.t), r.t);
  r.run(1);
  EXPECT_EQ(r.ctl.mode(), Mode::kRunning);
}

// Review: one robot state stamped far in the future stayed "fresh" forever (negative age) and
// made every later, correctly stamped state look out of order: stale-state HOLD never came.
TEST(Controller, FutureStampedStateIsNotFreshAndDoesNotLockOutLaterStates) {
  Rig r;
  r.start();
  ASSERT_EQ(r.ctl.mode(), Mode::kRunning);
  RobotState bad = standing(r.t + 3'600'000'000LL);  // an hour ahead
  bad.q = r.jc.q;
  r.ctl.on_robot_state(bad);
  r.run(1, /*feed_state=*/false);
  EXPECT_EQ(r.ctl.mode(), Mode::kHold) << "a state from the future is not fresh";
  r.ctl.on_chunk(chunk(2, r.t), r.t);
  r.run(2);  // correctly stamped states again
  EXPECT_EQ(r.ctl.mode(), Mode::kRunning) << "later states must replace the future-stamped one";
  EXPECT_LT(r.ctl.status(r.t).state_age_us, 10'000);
  // A state from the past after a newer one is dropped and counted.
  RobotState old = standing(r.t - 20'000);
  r.ctl.on_robot_state(old);
  EXPECT_EQ(r.ctl.status(r.t).states_out_of_order, 1);
}

// Review: a first chunk stamped a few ms ahead of the controller clock (skew within max_future_ms)
// put the controller into HOLD ("chunk plan ran out") right after starting.
TEST(Controller, FirstChunkSlightlyAheadStartsRunning) {
  Rig r;
  r.run(2);
  r.ctl.on_chunk(chunk(1, r.t + 5'000), r.t);
  r.run(5);
  EXPECT_EQ(r.ctl.mode(), Mode::kRunning);
}

// Review: ESTOP sends kp = 0 (the arms sag under gravity); RESET then restored the gains on the
// pre-ESTOP targets, so the first IDLE command asked for a jump back of however far the arm fell.
TEST(Controller, ResetAfterEstopRestartsFromTheMeasuredPosture) {
  Rig r;
  r.start(1, 5);
  r.ctl.on_operator({r.t, OperatorAction::kEstop}, r.t);
  r.run(1);
  ASSERT_EQ(r.ctl.mode(), Mode::kEstop);
  const double before = r.jc.q[18];
  // The limp left elbow sags by 0.4 rad while in ESTOP.
  r.run_with(50, [&](RobotState& s, int i) { s.q[18] = before + 0.4 * (i + 1) / 50.0; });
  const double sagged = before + 0.4;
  r.ctl.on_operator({r.t, OperatorAction::kReset}, r.t);
  r.t += kPeriod;
  RobotState s = standing(r.t);
  s.q = r.jc.q;
  s.q[18] = sagged;
  r.ctl.on_robot_state(s);
  ASSERT_TRUE(r.ctl.step(r.t, r.jc, r.lc));
  EXPECT_EQ(r.ctl.mode(), Mode::kIdle);
  EXPECT_GT(r.jc.kp[18], 0.0);
  EXPECT_NEAR(r.jc.q[18], sagged, 0.01) << "the first command after RESET must start where the arm is";
}
