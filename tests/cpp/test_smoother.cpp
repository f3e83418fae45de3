// JointSmoother / LocomotionSmoother: seeded random target streams (count: EGO_TEST_ITERATIONS)
// never leave position or velocity limits, respect acceleration and jerk limits within a
// tolerance, converge to reachable targets, follow a 20 Hz stream on schedule, and never allocate.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <new>
#include <random>
#include <vector>

#include "loop/smoother_limits.hpp"
#include "smooth/smoother.hpp"

#include "alloc_counter.hpp"

using namespace egohumanoid;

namespace {
constexpr double kDt = 0.002;
constexpr int kCyclesPerTarget = 25;  // 20 Hz targets at 500 Hz

int iterations(int dflt) {
  const char* env = std::getenv("EGO_TEST_ITERATIONS");
  return env ? std::max(1, std::atoi(env)) : dflt;
}

// The controller's limits: positions (and velocity caps) from the G1 model's URDF, the rest from
// config/controller.yaml's defaults (smoother_limits.hpp), as the controller runs them.
JointSmootherConfig g1_limits() {
  static const RobotModel m = RobotModel::from_urdf_file(resolve_repo_path("models/g1/g1_29dof_dex3.urdf"));
  return smoother_config(ControllerConfig{}, m);
}

// g1_limits() with acceleration and jerk high enough that one 20 Hz period suffices to settle.
JointSmootherConfig fast_limits() {
  JointSmootherConfig c = g1_limits();
  for (auto& L : c.joints) {
    L.max_acceleration_rad_s2 = 50.0;
    L.max_jerk_rad_s3 = 5000.0;
  }
  return c;
}

// The middle of every joint's range.
JointVector mid_range(const JointSmootherConfig& c) {
  JointVector q;
  for (int i = 0; i < kSmoothedJoints; ++i) q[i] = 0.5 * (c.joints[i].lower_rad + c.joints[i].upper_rad);
  return q;
}

// A smoother with its input and output, at rest in the middle of the ranges, the target there.
struct Rig {
  JointSmootherConfig c;
  JointSmoother sm;
  JointSmootherInput in;
  JointSmootherOutput out;
  JointVector q0;
  explicit Rig(const JointSmootherConfig& config = g1_limits()) : c(config), sm(c), q0(mid_range(c)) {
    sm.reset(q0);
    in.target_position_rad = q0;
  }
  // One 20 Hz period of the current target (new on its first cycle).
  void target_period() {
    for (int cyc = 0; cyc < kCyclesPerTarget; ++cyc) {
      in.new_target = cyc == 0;
      sm.update(in, out);
    }
  }
};

struct Checker {
  const JointSmootherConfig& c;
  JointVector prev_a{};
  bool have_prev = false;
  double worst_acc_ratio = 0, worst_jerk_ratio = 0;
  void check(const JointSmootherOutput& o) {
    for (int i = 0; i < kSmoothedJoints; ++i) {
      const JointLimit& L = c.joints[i];
      ASSERT_GE(o.position_rad[i], L.lower_rad) << "joint " << i;
      ASSERT_LE(o.position_rad[i], L.upper_rad) << "joint " << i;
      ASSERT_LE(std::abs(o.velocity_rad_s[i]), L.max_velocity_rad_s) << "joint " << i;
      worst_acc_ratio = std::max(worst_acc_ratio, std::abs(o.acceleration_rad_s2[i]) / L.max_acceleration_rad_s2);
      if (have_prev) {
        const double jerk = std::abs(o.acceleration_rad_s2[i] - prev_a[i]) / kDt;
        worst_jerk_ratio = std::max(worst_jerk_ratio, jerk / L.max_jerk_rad_s3);
      }
    }
    prev_a = o.acceleration_rad_s2;
    have_prev = true;
  }
};
}  // namespace

TEST(JointSmoother, RandomStreamsStayWithinLimits) {
  const JointSmootherConfig c = g1_limits();
  JointSmoother sm(c);
  const int streams = iterations(20);
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  JointSmootherInput in;
  JointSmootherOutput out;
  int64_t interventions = 0, brakes = 0;
  double worst_acc = 0, worst_jerk = 0;
  for (int s = 0; s < streams; ++s) {
    JointVector q0;
    for (int i = 0; i < kSmoothedJoints; ++i) {
      q0[i] = c.joints[i].lower_rad + u01(rng) * (c.joints[i].upper_rad - c.joints[i].lower_rad);
    }
    sm.reset(q0);
    Checker chk{c};
    JointVector target = q0;
    for (int k = 0; k < 120; ++k) {  // 6 s of 20 Hz targets
      const double mode = u01(rng);
      for (int i = 0; i < kSmoothedJoints; ++i) {
        const JointLimit& L = c.joints[i];
        const double range = L.upper_rad - L.lower_rad;
        if (i >= kSmoothedBodyJoints) {  // hands: open/closed steps
          if (u01(rng) < 0.05) target[i] = u01(rng) < 0.5 ? L.lower_rad : L.upper_rad;
        } else if (mode < 0.1) {  // a jump anywhere, also beyond the limits
          target[i] = L.lower_rad - 0.2 * range + 1.4 * range * u01(rng);
        } else if (mode < 0.3) {  // a fast sweep into a limit
          target[i] += (i % 2 ? 1.0 : -1.0) * 0.1;
        } else {  // a random walk
          target[i] += 0.08 * (u01(rng) - 0.5);
        }
      }
      for (int cyc = 0; cyc < kCyclesPerTarget; ++cyc) {
        in.target_position_rad = target;
        in.new_target = cyc == 0;
        sm.update(in, out);
        ASSERT_GE(out.result, 0) << "ruckig error";
        chk.check(out);
        if (::testing::Test::HasFatalFailure()) return;
        interventions += out.position_interventions + out.velocity_interventions;
        brakes += out.brake_interventions;
      }
      for (int i = 0; i < kSmoothedJoints; ++i) {  // keep the walk inside a band around the range
        target[i] = std::clamp(target[i], c.joints[i].lower_rad - 0.3, c.joints[i].upper_rad + 0.3);
      }
    }
    worst_acc = std::max(worst_acc, chk.worst_acc_ratio);
    worst_jerk = std::max(worst_jerk, chk.worst_jerk_ratio);
  }
  RecordProperty("worst_acc_ratio", std::to_string(worst_acc));
  RecordProperty("worst_jerk_ratio", std::to_string(worst_jerk));
  RecordProperty("interventions", std::to_string(interventions));
  std::printf(
      "streams %d: worst |a|/a_max %.4f, worst |jerk|/j_max %.4f, last-resort clamps %ld, stop-guard brakes %ld, "
      "sync fallbacks %ld\n",
      streams, worst_acc, worst_jerk, static_cast<long>(interventions), static_cast<long>(brakes),
      static_cast<long>(sm.counters().sync_fallbacks));
  EXPECT_EQ(interventions, 0) << "the stop guard should keep every state stoppable";
  EXPECT_LE(worst_acc, 1.0 + 1e-6);
  EXPECT_LE(worst_jerk, 1.0 + 1e-3);
}

TEST(JointSmoother, ConvergesToReachableTargets) {
  const JointSmootherConfig c = g1_limits();
  JointSmoother sm(c);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  JointSmootherInput in;
  JointSmootherOutput out;
  for (int s = 0; s < iterations(20); ++s) {
    JointVector q0, goal;
    for (int i = 0; i < kSmoothedJoints; ++i) {
      const JointLimit& L = c.joints[i];
      q0[i] = L.lower_rad + u01(rng) * (L.upper_rad - L.lower_rad);
      goal[i] = L.lower_rad + 0.01 + u01(rng) * (L.upper_rad - L.lower_rad - 0.02);
    }
    sm.reset(q0);
    in.target_position_rad = goal;
    for (int cyc = 0; cyc < 2500; ++cyc) {  // 5 s; a single target, no feed-forward
      in.new_target = cyc == 0;
      sm.update(in, out);
    }
    EXPECT_EQ(out.result, 1);  // every group finished
    for (int i = 0; i < kSmoothedJoints; ++i) {
      EXPECT_NEAR(out.position_rad[i], goal[i], 1e-9) << "joint " << i;
      EXPECT_NEAR(out.velocity_rad_s[i], 0.0, 1e-9) << "joint " << i;
    }
  }
}

TEST(JointSmoother, TargetsBeyondLimitsStopInside) {
  Rig r;
  const JointSmootherConfig& c = r.c;
  for (int i = 0; i < kSmoothedJoints; ++i) r.in.target_position_rad[i] = c.joints[i].upper_rad + 1.0;
  int clamped = 0;
  for (int cyc = 0; cyc < 3000; ++cyc) {
    r.in.new_target = cyc % kCyclesPerTarget == 0;
    r.sm.update(r.in, r.out);
    clamped += r.out.targets_clamped;
    for (int i = 0; i < kSmoothedJoints; ++i) ASSERT_LE(r.out.position_rad[i], c.joints[i].upper_rad);
  }
  EXPECT_GT(clamped, 0);
  for (int i = 0; i < kSmoothedJoints; ++i) {
    EXPECT_NEAR(r.out.position_rad[i], c.joints[i].upper_rad - c.limit_margin_rad, 1e-6) << "joint " << i;
  }
  EXPECT_EQ(r.sm.counters().position_interventions, 0);
}

TEST(JointSmoother, FollowsA20HzRampOnSchedule) {
  // A constant-velocity target stream: with the feed-forward and the minimum duration of one target
  // period, the command reaches each target as the next one arrives, at the stream's velocity.
  // (Limits high enough that one period suffices to settle; with the G1-like jerk limits the same
  // stream settles over more periods.)
  Rig r(fast_limits());
  const double v = 0.2;  // [rad/s]
  double worst_p = 0, worst_v = 0;
  for (int k = 1; k <= 30; ++k) {
    for (int i = 0; i < kSmoothedBodyJoints; ++i) r.in.target_position_rad[i] = r.q0[i] + v * 0.05 * k;
    r.target_period();
    if (k > 3) {  // after the start-up transient: on the target, at the stream's velocity
      for (int i = 0; i < kSmoothedBodyJoints; ++i) {
        worst_p = std::max(worst_p, std::abs(r.out.position_rad[i] - r.in.target_position_rad[i]));
        worst_v = std::max(worst_v, std::abs(r.out.velocity_rad_s[i] - v));
      }
    }
  }
  EXPECT_LT(worst_p, 1e-9);
  EXPECT_LT(worst_v, 1e-9);
  // Targets stop: the joints settle on the last one (no overshoot left after the feed-forward).
  for (int k = 0; k < 20; ++k) r.target_period();
  for (int i = 0; i < kSmoothedBodyJoints; ++i) {
    EXPECT_NEAR(r.out.position_rad[i], r.in.target_position_rad[i], 1e-9);
    EXPECT_NEAR(r.out.velocity_rad_s[i], 0.0, 1e-9);
  }
}

TEST(JointSmoother, G1LikeLimitsTrackA20HzRampWithBoundedLag) {
  Rig r;
  const double v = 0.2;
  double worst_lag = 0;
  for (int k = 1; k <= 30; ++k) {
    for (int i = 3; i < kSmoothedBodyJoints; ++i) r.in.target_position_rad[i] = r.q0[i] + v * 0.05 * k;  // arms
    r.target_period();
    if (k > 15) {
      for (int i = 3; i < kSmoothedBodyJoints; ++i) {
        worst_lag = std::max(worst_lag, std::abs(r.out.position_rad[i] - r.in.target_position_rad[i]));
      }
    }
  }
  EXPECT_LT(worst_lag, 0.25 * v * 0.05) << "more than a quarter step behind";
}

TEST(JointSmoother, HoldStopsOnTheLastTargetWithoutExtrapolating) {
  Rig r(fast_limits());
  for (int k = 1; k <= 10; ++k) {
    for (int i = 3; i < kSmoothedBodyJoints; ++i) r.in.target_position_rad[i] = r.q0[i] + 0.2 * 0.05 * k;
    r.target_period();
  }
  r.sm.hold();  // on the last target, moving at 0.2 rad/s: stop there
  r.in.new_target = false;
  double overshoot = 0;
  for (int cyc = 0; cyc < 500; ++cyc) {
    r.sm.update(r.in, r.out);
    for (int i = 3; i < kSmoothedBodyJoints; ++i)
      overshoot = std::max(overshoot, r.out.position_rad[i] - r.in.target_position_rad[i]);
  }
  // A jerk-limited stop from 0.2 rad/s (a = 50, j = 5000) needs at most v^2/2a + v a/2j = 1.4 mrad;
  // extrapolating the feed-forward until its 1.5-period timeout would run 15 mrad past.
  EXPECT_LT(overshoot, 1.4e-3);
  for (int i = 3; i < kSmoothedBodyJoints; ++i) EXPECT_NEAR(r.out.position_rad[i], r.in.target_position_rad[i], 1e-9);
}

TEST(JointSmoother, ResetClampsStateAndHoldStops) {
  const JointSmootherConfig c = g1_limits();
  JointSmoother sm(c);
  JointVector q, dq;
  for (int i = 0; i < kSmoothedJoints; ++i) {
    q[i] = c.joints[i].upper_rad + 0.1;
    dq[i] = 10.0;
  }
  EXPECT_EQ(sm.reset(q, &dq), kSmoothedJoints);
  JointSmootherInput in;
  JointSmootherOutput out;
  in.target_position_rad = q;
  in.new_target = true;
  sm.update(in, out);
  for (int i = 0; i < kSmoothedJoints; ++i) {
    EXPECT_LE(out.position_rad[i], c.joints[i].upper_rad);
    EXPECT_LE(std::abs(out.velocity_rad_s[i]), c.joints[i].max_velocity_rad_s);
  }
  in.new_target = false;
  sm.hold();
  for (int cyc = 0; cyc < 2000; ++cyc) sm.update(in, out);
  for (int i = 0; i < kSmoothedJoints; ++i) EXPECT_NEAR(out.velocity_rad_s[i], 0.0, 1e-9);
}

TEST(JointSmoother, ConfigValidation) {
  JointSmootherConfig c;  // limits left empty
  EXPECT_THROW({ JointSmoother s(c); }, std::invalid_argument);
  c = g1_limits();
  c.joints[5].max_jerk_rad_s3 = 0;
  try {
    JointSmoother s(c);
    FAIL() << "accepted a zero jerk limit";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("joints[5].max_jerk"), std::string::npos) << e.what();
  }
  c = g1_limits();
  c.target_period_s = 0.001;
  EXPECT_THROW({ JointSmoother s(c); }, std::invalid_argument);
}

TEST(JointSmoother, NoAllocationAfterConstruction) {
  const JointSmootherConfig c = g1_limits();
  JointSmoother sm(c);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  JointSmootherInput in;
  JointSmootherOutput out;
  JointVector q0{};
  const long before = g_allocations.load();
  sm.reset(q0);
  for (int cyc = 0; cyc < 5000; ++cyc) {
    if (cyc % kCyclesPerTarget == 0) {
      for (int i = 0; i < kSmoothedJoints; ++i) in.target_position_rad[i] = u(rng);
    }
    in.new_target = cyc % kCyclesPerTarget == 0;
    sm.update(in, out);
  }
  sm.hold();
  EXPECT_EQ(g_allocations.load() - before, 0);
}

TEST(LocomotionSmoother, JerkLimitedVelocityAndHeight) {
  LocomotionSmootherConfig c;
  LocomotionSmoother sm(c);
  sm.reset(0.75);
  std::mt19937_64 rng(11);
  std::uniform_int_distribution<int> bin(-1, 1);
  LocomotionCommand target, out, prev{};
  double prev_a[3] = {0, 0, 0};
  bool have = false;
  const long before = g_allocations.load();
  for (int k = 0; k < iterations(20) * 20; ++k) {
    target.vx_m_s = 0.2 * bin(rng);
    target.vy_m_s = 0.2 * bin(rng);
    target.yaw_rate_rad_s = 0.3 * bin(rng);
    target.height_m = 0.5 + 0.4 * (bin(rng) + 1) / 2.0;  // 0.5 .. 0.9: beyond the range too
    for (int cyc = 0; cyc < 100; ++cyc) {
      sm.update(target, out);
      const double v[3] = {out.vx_m_s, out.vy_m_s, out.yaw_rate_rad_s};
      const double pv[3] = {prev.vx_m_s, prev.vy_m_s, prev.yaw_rate_rad_s};
      for (int i = 0; i < 3; ++i) {
        ASSERT_LE(std::abs(v[i]), c.max_speed[i]);
        const double a = (v[i] - pv[i]) / kDt;
        if (have) {
          ASSERT_LE(std::abs(a), c.max_acceleration[i] * (1 + 1e-6) + 1e-9);
          ASSERT_LE(std::abs(a - prev_a[i]) / kDt, c.max_jerk[i] * (1 + 1e-6) + 1e-6);  // of cycle-mean accelerations
        }
        prev_a[i] = a;
      }
      ASSERT_GE(out.height_m, c.height_min_m);
      ASSERT_LE(out.height_m, c.height_max_m);
      ASSERT_LE(std::abs(out.height_m - prev.height_m) / kDt,
                c.height_max_velocity_m_s * (1 + 1e-6) + (have ? 0 : 1e9));
      prev = out;
      have = true;
    }
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
  // Converges: a held target is reached.
  target = {0.2, -0.2, 0.3, 0.7};
  for (int cyc = 0; cyc < 2000; ++cyc) sm.update(target, out);
  EXPECT_NEAR(out.vx_m_s, 0.2, 1e-9);
  EXPECT_NEAR(out.vy_m_s, -0.2, 1e-9);
  EXPECT_NEAR(out.yaw_rate_rad_s, 0.3, 1e-9);
  EXPECT_NEAR(out.height_m, 0.7, 1e-9);
}

// The same command stream gives the same output bits whatever the heap held before the smoother was
// made: ruckig leaves positions uninitialised and compares its whole input to decide whether to
// recompute, so an unset field made the last bits of a velocity ramp depend on old heap contents
// (seen as an in-process and a multi-process run differing by 1 ulp in a yaw rate).
TEST(LocomotionSmoother, OutputDoesNotDependOnOldHeapContents) {
  auto run = [](int fill) {
    g_fill = fill;
    LocomotionSmoother sm{LocomotionSmootherConfig{}};
    g_fill = -1;
    sm.reset(0.75);
    std::vector<double> bits;
    LocomotionCommand target, out;
    const double yaw[] = {0.0, 0.3, 0.3, 0.0, -0.3, 0.0};
    for (double w : yaw) {
      target = {0.0, 0.0, w, 0.75};
      for (int cyc = 0; cyc < 150; ++cyc) {
        sm.update(target, out);
        bits.insert(bits.end(), {out.vx_m_s, out.vy_m_s, out.yaw_rate_rad_s, out.height_m});
      }
    }
    return bits;
  };
  const std::vector<double> zeros = run(0x00);
  for (int fill : {0xff, 0x3f, 0x7f, 0x01}) {  // NaNs, ~5e-4, ~1e304, a denormal
    const std::vector<double> other = run(fill);
    ASSERT_EQ(other.size(), zeros.size());
    EXPECT_EQ(0, std::memcmp(other.data(), zeros.data(), zeros.size() * sizeof(double)))
        << "fill 0x" << std::hex << fill;
  }
}

// ruckig 0.19.4 returns ErrorExecutionTimeCalculation for a rest-to-rest move of 2 a^3 / j^2 plus
// rounding (0.25 rad at a = 50 rad/s^2, j = 1000 rad/s^3): the controller's Dex3 postures hit it
// (closed thumb_2 at 0.26 rad, target 0.01 inside the limit margin). The smoother must still move.
TEST(JointSmoother, ProfileBoundaryMoveStillReachesItsTarget) {
  JointSmootherConfig c = g1_limits();
  c.limit_margin_rad = 0.01;
  for (int h = 0; h < spec::kNumHandJoints; ++h) {
    JointLimit& j = c.joints[static_cast<size_t>(smoothed_hand_index(h))];
    j.max_velocity_rad_s = 3.14;
    j.max_acceleration_rad_s2 = 50.0;
    j.max_jerk_rad_s3 = 1000.0;
  }
  JointSmoother s(c);
  JointVector q{};
  const int thumb2 = smoothed_hand_index(2);  // range [0, 1.74533]
  q[static_cast<size_t>(thumb2)] = 0.26000000000000029;
  s.reset(q);
  JointSmootherInput in;
  in.target_position_rad = q;
  in.target_position_rad[static_cast<size_t>(thumb2)] = 0.0;  // clamped to 0.01: a 0.25 rad move
  in.new_target = true;
  JointSmootherOutput out;
  int errors = 0;
  for (int k = 0; k < 250; ++k) {
    s.update(in, out);
    in.new_target = false;
    errors += out.result < 0;
  }
  EXPECT_EQ(errors, 0);
  EXPECT_NEAR(out.position_rad[static_cast<size_t>(thumb2)], 0.01, 1e-9);
}
