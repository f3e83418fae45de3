// Benchmark of the joint smoother (ruckig, 31 joints: waist 3, arms 14, hands 14) at 500 Hz with a
// 20 Hz IK-like target stream. Prints one JSON object on stdout:
//   {"ruckig_mean_us": ..., "ruckig_p99_us": ..., ...}
// Usage: ego_bench_smoother [--cycles N] [--seed S] [--config PATH]
// The limits are the controller's: positions from the robot model's URDF, the rest from the
// controller config (smoother_limits.hpp).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "loop/smoother_limits.hpp"
#include "smooth/smoother.hpp"

using namespace egohumanoid;

namespace {
double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}
}  // namespace

int main(int argc, char** argv) {
  long cycles = 50'000;
  unsigned long seed = 1;
  std::string config = "config/controller.yaml";
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--cycles") && i + 1 < argc) {
      cycles = std::atol(argv[++i]);
    } else if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) {
      seed = std::strtoul(argv[++i], nullptr, 10);
    } else if (!std::strcmp(argv[i], "--config") && i + 1 < argc) {
      config = argv[++i];
    } else {
      std::fprintf(stderr, "usage: %s [--cycles N] [--seed S] [--config PATH]\n", argv[0]);
      return 2;
    }
  }
  if (cycles < 100) {
    std::fprintf(stderr, "--cycles must be >= 100\n");
    return 2;
  }
  JointSmootherConfig cfg;
  try {
    const ControllerConfig cc = load_controller_config(resolve_repo_path(config));
    cfg = smoother_config(cc, RobotModel::from_urdf_file(resolve_repo_path(cc.urdf)));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ego_bench_smoother: %s\n", e.what());
    return 2;
  }
  JointSmoother sm(cfg);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  JointVector q{};
  for (int i = 0; i < kSmoothedJoints; ++i) q[i] = 0.5 * (cfg.joints[i].lower_rad + cfg.joints[i].upper_rad);
  sm.reset(q);
  JointSmootherInput in;
  in.target_position_rad = q;
  JointSmootherOutput out;
  std::vector<double> us;
  us.reserve(static_cast<size_t>(cycles));
  long recalc = 0;
  for (long c = 0; c < cycles; ++c) {
    in.new_target = c % 25 == 0;
    if (in.new_target) {  // an IK-like stream: a few mrad per step, arms drifting, hands switching
      for (int i = 0; i < kSmoothedBodyJoints; ++i) {
        const auto& L = cfg.joints[i];
        in.target_position_rad[i] = std::clamp(in.target_position_rad[i] + 0.01 * n(rng), L.lower_rad, L.upper_rad);
      }
      if (u01(rng) < 0.05) {
        const bool close = u01(rng) < 0.5;
        for (int j = kSmoothedBodyJoints; j < kSmoothedJoints; ++j) {
          const auto& L = cfg.joints[j];
          in.target_position_rad[j] =
              close ? 0.6 * (std::abs(L.lower_rad) > std::abs(L.upper_rad) ? L.lower_rad : L.upper_rad) : 0.0;
        }
      }
    }
    const auto t0 = std::chrono::steady_clock::now();
    sm.update(in, out);
    const auto t1 = std::chrono::steady_clock::now();
    us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    recalc += out.new_calculation;
  }
  double sum = 0.0;
  for (double x : us) sum += x;
  const JointSmootherCounters& k = sm.counters();
  std::printf(
      "{\"ruckig_mean_us\": %.3f, \"ruckig_p50_us\": %.3f, \"ruckig_p99_us\": %.3f, \"ruckig_max_us\": %.3f, "
      "\"cycles\": %ld, \"joints\": %d, \"recalculation_fraction\": %.4f, \"brake_interventions\": %ld, "
      "\"position_interventions\": %ld, \"velocity_interventions\": %ld, \"errors\": %ld}\n",
      sum / static_cast<double>(us.size()), percentile(us, 0.5), percentile(us, 0.99),
      *std::max_element(us.begin(), us.end()), cycles, kSmoothedJoints,
      static_cast<double>(recalc) / static_cast<double>(cycles), static_cast<long>(k.brake_interventions),
      static_cast<long>(k.position_interventions), static_cast<long>(k.velocity_interventions),
      static_cast<long>(k.errors));
  return 0;
}
