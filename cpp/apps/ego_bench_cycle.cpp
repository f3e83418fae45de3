// ego_bench_cycle: times one full control cycle of the Controller in process (blend, integrate,
// IK for both arms on 20 Hz steps, ruckig for 31 joints, locomotion smoothing, safety), fed with a
// stream of chunks at 20 Hz (a chunk per camera frame, as the policy client sends), and prints one JSON object.
//
//   ego_bench_cycle [--config PATH] [--seconds S] [--seed N]

#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "egohumanoid/action_spec.hpp"
#include "egohumanoid/robot_model.hpp"
#include "egohumanoid/se3.hpp"
#include "loop/clock.hpp"
#include "loop/controller.hpp"
#include "loop/controller_config.hpp"

using namespace egohumanoid;

namespace {
int64_t thread_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}
double pct(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size() - 1) + 0.5))];
}
}  // namespace

int main(int argc, char** argv) {
  std::string config = "config/controller.yaml";
  double seconds = 20.0;
  unsigned seed = 1;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    if (k == "--config") config = argv[i + 1];
    else if (k == "--seconds") seconds = std::atof(argv[i + 1]);
    else if (k == "--seed") seed = static_cast<unsigned>(std::atoi(argv[i + 1]));
    else {
      std::fprintf(stderr, "ego_bench_cycle: unknown argument %s\n", k.c_str());
      return 2;
    }
  }
  ControllerConfig cfg;
  std::unique_ptr<RobotModel> model;
  try {
    cfg = load_controller_config(resolve_repo_path(config));
    model = std::make_unique<RobotModel>(RobotModel::from_urdf_file(resolve_repo_path(cfg.urdf)));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ego_bench_cycle: %s\n", e.what());
    return 2;
  }
  Controller ctl(cfg, *model);
  const int64_t period = static_cast<int64_t>(std::llround(1e6 / cfg.rate_hz));
  const int64_t n_cycles = static_cast<int64_t>(seconds * cfg.rate_hz);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.f, 1.f);

  RobotState s;
  s.base_pos = {0, 0, 0.78};
  s.q[16] = 0.1f;
  s.q[18] = 0.3f;
  s.q[23] = -0.1f;
  s.q[25] = 0.3f;
  JointCommand jc;
  LocoCommand lc;
  ChunkMessage c;
  c.step_period_s = static_cast<float>(spec::kStepPeriodS);
  c.num_steps = spec::kChunkLength;
  c.action_dim = spec::kActionDim;
  std::vector<double> all;
  all.reserve(static_cast<size_t>(n_cycles));
  int64_t t = 1'000'000, seq = 0;
  for (int64_t i = 0; i < n_cycles; ++i) {
    t += period;
    s.timestamp_us = t;
    if (i > 0) {
      std::copy(jc.q.begin() + 12, jc.q.end(), s.q.begin() + 12);
      s.hand_q = jc.hand_q;
    }
    if (i % (static_cast<int64_t>(cfg.rate_hz) / 20) == 0) {
      // A 20 Hz policy: both wrists trace 4 cm circles with a +-0.2 rad wobble (reachable, smooth),
      // locomotion bins cycling, occasional grasps. Deltas from consecutive poses of that path.
      const double t_obs_s = static_cast<double>(t - 20000) * 1e-6;
      auto pose = [](double ts, double side) {
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        const double w = 2.0 * M_PI * 0.5;
        T.translation() =
            Eigen::Vector3d(0.02 * (std::cos(w * ts) - 1.0), side * 0.02 * std::sin(w * ts), 0.02 * std::sin(w * ts));
        T.linear() = Eigen::AngleAxisd(0.2 * std::sin(w * ts), Eigen::Vector3d::UnitZ()).toRotationMatrix();
        return T;
      };
      for (int k = 0; k < spec::kChunkLength; ++k) {
        float* a = c.actions.data() + k * spec::kActionDim;
        const double ta = t_obs_s + spec::kStepPeriodS * k;
        for (int side = 0; side < 2; ++side) {
          const double sg = side == 0 ? 1.0 : -1.0;
          const se3::Vec6 d = se3::delta(pose(ta, sg), pose(ta + spec::kStepPeriodS, sg));
          const int first = side == 0 ? spec::kLeftWrist : spec::kRightWrist;
          for (int j = 0; j < spec::kWristSize; ++j) a[first + j] = static_cast<float>(d[j]);
        }
        a[spec::kLocomotion] = static_cast<float>((k / 20) % 3 - 1);  // vx bin, changing every second
        a[spec::kLocomotion + 1] = a[spec::kLocomotion + 2] = 0.f;
        a[spec::kGripper] = u(rng) > 0.9f ? 1.f : 0.f;
        a[spec::kGripper + 1] = 0.f;
        a[spec::kDeltaHeight] = 0.f;
      }
      c.seq = ++seq;
      c.obs_timestamp_us = t - 20000;
      ctl.on_chunk(c, t);
    }
    const int64_t t0 = thread_ns();
    ctl.on_robot_state(s);
    ctl.step(t, jc, lc);
    const double us = static_cast<double>(thread_ns() - t0) / 1000.0;
    all.push_back(us);
  }
  double mean = 0;
  for (double v : all) mean += v;
  mean /= static_cast<double>(all.size());
  const StatusSnapshot st = ctl.status(t);
  std::printf(
      "{\"cycle_mean_us\": %.3f, \"cycle_p50_us\": %.3f, \"cycle_p99_us\": %.3f, \"cycle_max_us\": %.3f, "
      "\"cycle_n\": %zu, \"cycle_mode\": \"%s\", \"cycle_chunks_accepted\": %lld, \"cycle_ik_unreachable\": %lld, "
      "\"cycle_last_error\": \"%s\"}\n",
      mean, pct(all, 0.5), pct(all, 0.99), pct(all, 1.0), all.size(), mode_name(st.mode),
      static_cast<long long>(st.chunks_accepted), static_cast<long long>(st.ik_unreachable), st.last_error);
  return st.mode == Mode::kRunning ? 0 : 1;
}
