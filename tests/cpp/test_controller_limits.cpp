// Every command the controller publishes stays within the joints' position and velocity limits,
// under adversarial but valid inputs: chunks with deltas at the configured bounds, grippers that
// toggle every step, locomotion bins and height deltas at their bounds, chunks arriving at random
// times with random observation ages (including ones rejected as too old or from the future),
// robot-state dropouts beyond the stale timeout, imperfect tracking, and random operator commands.
// Seeded; EGO_TEST_ITERATIONS scales the number of simulated seconds.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <sstream>

#include "egohumanoid/robot_model.hpp"
#include "loop/controller.hpp"
#include "loop/controller_config.hpp"

using namespace egohumanoid;

namespace {

constexpr int64_t kPeriod = 2000;  // 500 Hz [us]

const RobotModel& model() {
  static const RobotModel m = RobotModel::from_urdf_file(resolve_repo_path("models/g1/g1_29dof_dex3.urdf"));
  return m;
}

// A random unit 3-vector scaled to `norm` (the bound itself, or a fraction of it).
void put3(std::mt19937& rng, float* p, double norm) {
  std::normal_distribution<double> n(0.0, 1.0);
  double v[3] = {n(rng), n(rng), n(rng)};
  const double l = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) + 1e-12;
  // float rounding could push the norm just above the bound: shrink by one part in 1e6
  for (int i = 0; i < 3; ++i) p[i] = static_cast<float>(v[i] / l * norm * (1.0 - 1e-6));
}

struct Checker {
  const ControllerConfig& cfg;
  bool have_prev = false;
  JointCommand prev{};
  int64_t checked = 0;

  double vmax_body(int sdk) const {
    const JointLimits& L = model().body_limits(sdk);
    return L.velocity_rad_s > 0 ? std::min(cfg.arm_max_vel_rad_s, L.velocity_rad_s) : cfg.arm_max_vel_rad_s;
  }
  double vmax_hand(int h) const {
    const JointLimits& L = model().hand_limits(h);
    return L.velocity_rad_s > 0 ? std::min(cfg.hand_max_vel_rad_s, L.velocity_rad_s) : cfg.hand_max_vel_rad_s;
  }

  // Returns an empty string when every value of the command is within its limits.
  // reanchored: the first command after a RESET out of ESTOP/FAULT restarts from the measured
  // posture `meas` (a deliberate discontinuity of the command, none of the robot): then the
  // one-cycle step rule is replaced by "within one cycle's motion of the measured posture".
  std::string check(const JointCommand& jc, const LocoCommand& lc, bool reanchored = false,
                    const RobotState* meas = nullptr) {
    std::ostringstream err;
    const double dt = cfg.period_s();
    for (int sdk = 0; sdk < spec::kNumBodyJoints; ++sdk) {
      const auto u = static_cast<size_t>(sdk);
      const JointLimits& L = model().body_limits(sdk);
      const double q = jc.q[u], dq = jc.dq[u];
      if (!std::isfinite(q) || !std::isfinite(dq) || !std::isfinite(jc.kp[u]) || !std::isfinite(jc.kd[u]))
        err << "body " << sdk << " non-finite; ";
      if (q < L.lower_rad || q > L.upper_rad)
        err << "body " << sdk << " q " << q << " outside [" << L.lower_rad << ", " << L.upper_rad << "]; ";
      if (sdk >= spec::kWaistFirst) {
        const double vm = vmax_body(sdk);
        if (std::abs(dq) > vm * (1 + 1e-9)) err << "body " << sdk << " dq " << dq << " > " << vm << "; ";
        const double ref = reanchored ? meas->q[u] : prev.q[u];
        if ((have_prev || reanchored) && std::abs(q - ref) > vm * dt * (1 + 1e-6) + 1e-12)
          err << "body " << sdk << " moved " << std::abs(q - prev.q[u]) << " in one cycle (> " << vm * dt << "); ";
      }
    }
    for (int h = 0; h < spec::kNumHandJoints; ++h) {
      const auto u = static_cast<size_t>(h);
      const JointLimits& L = model().hand_limits(h);
      const double q = jc.hand_q[u];
      if (!std::isfinite(q)) err << "hand " << h << " non-finite; ";
      if (q < L.lower_rad || q > L.upper_rad)
        err << "hand " << h << " q " << q << " outside [" << L.lower_rad << ", " << L.upper_rad << "]; ";
      const double vm = vmax_hand(h);
      const double ref = reanchored ? meas->hand_q[u] : prev.hand_q[u];
      if ((have_prev || reanchored) && std::abs(q - ref) > vm * dt * (1 + 1e-6) + 1e-12)
        err << "hand " << h << " moved " << std::abs(q - prev.hand_q[u]) << " in one cycle (> " << vm * dt << "); ";
    }
    const double vxm = std::max(cfg.vx_forward_m_s, cfg.vx_backward_m_s);
    if (!(std::abs(lc.vx) <= vxm * (1 + 1e-9)) || !(std::abs(lc.vy) <= cfg.vy_m_s * (1 + 1e-9)) ||
        !(std::abs(lc.yaw_rate) <= cfg.yaw_rad_s * (1 + 1e-9)))
      err << "locomotion (" << lc.vx << ", " << lc.vy << ", " << lc.yaw_rate << ") beyond its speed caps; ";
    if (!(lc.base_height >= cfg.min_base_height_m - 1e-9 && lc.base_height <= cfg.max_base_height_m + 1e-9))
      err << "base height " << lc.base_height << " outside its range; ";
    prev = jc;
    have_prev = true;
    ++checked;
    return err.str();
  }
};

struct SessionStats {
  int64_t checked = 0;  // commands checked
  int64_t running = 0;  // of them, in RUNNING
  int64_t accepted = 0, rejected = 0;
};

// One adversarial session.
SessionStats run_session(const ControllerConfig& cfg, uint32_t seed, double seconds) {
  SessionStats st;
  Controller ctl(cfg, model());
  Checker chk{cfg};
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  JointCommand jc;
  LocoCommand lc;
  bool have_cmd = false;

  // Measured posture: the default arm pose, legs at zero.
  RobotState meas;
  meas.q[16] = 0.1;
  meas.q[18] = 0.3;
  meas.q[23] = -0.1;
  meas.q[25] = 0.3;
  meas.base_pos = {0, 0, 0.75};

  int64_t t = 1'000'000;
  int64_t seq = 0;
  int64_t next_chunk = t + 10'000;
  int64_t dropout_until = 0;
  const int64_t t_end = t + static_cast<int64_t>(seconds * 1e6);
  // chunk "style" changes every chunk: bound-size deltas, toggling grippers, random bins
  while (t < t_end) {
    t += kPeriod;
    // robot state: tracks the command with a lag and noise; random dropouts (some beyond the timeout)
    if (t >= dropout_until) {
      if (u01(rng) < 0.002) dropout_until = t + static_cast<int64_t>(u01(rng) * 200'000);
      if (have_cmd) {
        for (int i = spec::kWaistFirst; i < spec::kNumBodyJoints; ++i) {
          const auto k = static_cast<size_t>(i);
          meas.q[k] += 0.5 * (jc.q[k] - meas.q[k]) + 1e-3 * (u01(rng) - 0.5);
          meas.dq[k] = jc.dq[k];
        }
        for (int h = 0; h < spec::kNumHandJoints; ++h) {
          const auto k = static_cast<size_t>(h);
          meas.hand_q[k] += 0.5 * (jc.hand_q[k] - meas.hand_q[k]);
        }
      }
      meas.timestamp_us = t - static_cast<int64_t>(u01(rng) * 4000);  // up to 4 ms transport delay
      ctl.on_robot_state(meas);
    }
    // chunks at random times, from observations of random age (some too old, some slightly ahead)
    if (t >= next_chunk) {
      ChunkMessage c;
      c.seq = ++seq;
      const double r = u01(rng);
      const int64_t age = r < 0.05   ? static_cast<int64_t>(cfg.max_age_ms * 1000) + 1000          // rejected: too old
                          : r < 0.10 ? -static_cast<int64_t>(u01(rng) * cfg.max_future_ms * 1000)  // a little ahead
                                     : static_cast<int64_t>(u01(rng) * u01(rng) * cfg.max_age_ms * 1000);
      c.obs_timestamp_us = t - age;
      c.publish_timestamp_us = t;
      c.step_period_s = 0.05f;
      c.num_steps = spec::kChunkLength;
      c.action_dim = spec::kActionDim;
      const int style = static_cast<int>(u01(rng) * 4);
      for (int i = 0; i < c.num_steps; ++i) {
        float* a = c.actions.data() + static_cast<ptrdiff_t>(i) * spec::kActionDim;
        const double ts = style == 0 ? 1.0 : u01(rng);  // style 0: every delta at its bound
        for (int w = 0; w < 2; ++w) {
          put3(rng, a + 6 * w, ts * cfg.max_wrist_translation_m);
          put3(rng, a + 6 * w + 3, (style == 0 ? 1.0 : u01(rng)) * cfg.max_wrist_rotation_rad);
        }
        for (int d = 12; d < 15; ++d) a[d] = static_cast<float>(static_cast<int>(u01(rng) * 3) - 1);
        if (style <= 1) {  // grippers toggle every step
          a[15] = static_cast<float>(i % 2);
          a[16] = static_cast<float>((i + 1) % 2);
        } else {
          a[15] = u01(rng) < 0.5 ? 0.f : 1.f;
          a[16] = u01(rng) < 0.5 ? 0.f : 1.f;
        }
        a[17] = static_cast<float>((u01(rng) < 0.5 ? -1.0 : 1.0) * cfg.max_delta_height_m * (1.0 - 1e-6));
      }
      ctl.on_chunk(c, t);
      if (u01(rng) < 0.1) {  // a burst: a second chunk in the same cycle, other actions
        c.seq = ++seq;
        for (int i = 0; i < c.num_steps; ++i) {
          float* a = c.actions.data() + static_cast<ptrdiff_t>(i) * spec::kActionDim;
          for (int w = 0; w < 2; ++w) put3(rng, a + 6 * w, cfg.max_wrist_translation_m);
          a[15] = 1.0f - a[15];
          a[16] = 1.0f - a[16];
        }
        ctl.on_chunk(c, t);
      }
      if (u01(rng) < 0.05) {  // a duplicate of an older seq: rejected as stale
        c.seq = seq - 1;
        ctl.on_chunk(c, t);
      }
      // next chunk after 20 .. 300 ms (sometimes a longer pause: HOLD, then resume)
      next_chunk = t + (u01(rng) < 0.03 ? 400'000 : 20'000 + static_cast<int64_t>(u01(rng) * 280'000));
    }
    // rare operator commands
    const double op = u01(rng);
    const bool was_stopped = ctl.mode() == Mode::kEstop || ctl.mode() == Mode::kFault;
    if (op < 0.0002) ctl.on_operator({t, OperatorAction::kHold}, t);  // latched until START
    else if (op < 0.0012) ctl.on_operator({t, OperatorAction::kStart}, t);
    else if (op < 0.0013) ctl.on_operator({t, OperatorAction::kEstop}, t);
    else if (op < 0.0020) ctl.on_operator({t, OperatorAction::kReset}, t);
    const bool reanchored = was_stopped && op >= 0.0013 && op < 0.0020;  // that RESET
    if (ctl.step(t, jc, lc)) {
      have_cmd = true;
      const std::string e = chk.check(jc, lc, reanchored, &meas);
      st.running += ctl.mode() == Mode::kRunning;
      if (!e.empty()) {
        ADD_FAILURE() << "seed " << seed << " t " << t << " mode " << mode_name(ctl.mode()) << ": " << e;
        break;
      }
    }
  }
  st.checked = chk.checked;
  st.accepted = ctl.blender().counters().accepted;
  st.rejected = ctl.blender().counters().rejected;
  return st;
}

// The session really ran: nearly every cycle published, a good part of them RUNNING, chunks
// both accepted and rejected.
void expect_exercised(const SessionStats& st, double seconds, uint32_t seed) {
  const auto cycles = static_cast<int64_t>(seconds * 500);
  EXPECT_GE(st.checked, cycles * 9 / 10) << "seed " << seed;
  EXPECT_GE(st.running, st.checked / 5) << "seed " << seed << ": too few cycles in RUNNING";
  EXPECT_GT(st.accepted, 0) << "seed " << seed;
  EXPECT_GT(st.rejected, 0) << "seed " << seed;
  std::printf("seed %u: %lld commands checked, %lld in RUNNING, chunks %lld accepted %lld rejected\n", seed,
              static_cast<long long>(st.checked), static_cast<long long>(st.running),
              static_cast<long long>(st.accepted), static_cast<long long>(st.rejected));
}

double seconds_per_session() {
  const char* n = std::getenv("EGO_TEST_ITERATIONS");
  return n ? std::atof(n) : 60.0;
}

}  // namespace

TEST(ControllerLimits, AdversarialChunkStreamsNeverExceedJointLimits) {
  ControllerConfig cfg;
  for (uint32_t seed : {1u, 2u, 3u, 4u, 5u, 6u})
    expect_exercised(run_session(cfg, seed, seconds_per_session()), seconds_per_session(), seed);
}

TEST(ControllerLimits, WideWorkspaceUnreachableTargetsNeverExceedJointLimits) {
  // The workspace box lets wrist targets leave the arms' reach: IK lands on joint limits.
  ControllerConfig cfg;
  cfg.left_min_m = {-2, -2, -2};
  cfg.left_max_m = {2, 2, 2};
  cfg.right_min_m = {-2, -2, -2};
  cfg.right_max_m = {2, 2, 2};
  cfg.ik_anti_windup = false;
  for (uint32_t seed : {11u, 12u, 13u, 14u})
    expect_exercised(run_session(cfg, seed, seconds_per_session()), seconds_per_session(), seed);
}

TEST(ControllerLimits, LegCommandsStayWithinLimitsWhenTheMeasuredLegIsBeyondThem) {
  // Legs are passed through (kp = 0) from the measured state; a reading past a hard stop must
  // still not become a command beyond the joint's limit.
  ControllerConfig cfg;
  Controller ctl(cfg, model());
  RobotState s;
  s.timestamp_us = 1'000'000;
  s.base_pos = {0, 0, 0.75};
  for (int i = 0; i < 12; ++i) s.q[static_cast<size_t>(i)] = model().body_limits(i).upper_rad + 0.05;
  ctl.on_robot_state(s);
  JointCommand jc;
  LocoCommand lc;
  ASSERT_TRUE(ctl.step(s.timestamp_us, jc, lc));
  for (int i = 0; i < 12; ++i) {
    EXPECT_LE(jc.q[static_cast<size_t>(i)], model().body_limits(i).upper_rad) << "leg joint " << i;
    EXPECT_EQ(jc.kp[static_cast<size_t>(i)], 0.0);
  }
}
