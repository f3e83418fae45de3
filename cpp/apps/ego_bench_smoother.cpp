// Benchmark of the joint smoother (ruckig, 31 joints: waist 3, arms 14, hands 14) at 500 Hz with a
// 20 Hz IK-like target stream. Prints one JSON object on stdout:
//   {"ruckig_mean_us": ..., "ruckig_p99_us": ..., ...}
// Usage: ego_bench_smoother [--cycles N] [--seed S]
// The limits below are G1-like (position ranges of the G1 reference model and the Dex3 hand); the
// controller takes its limits from the robot model and config, not from here.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <vector>

#include "egohumanoid/smoother.hpp"

using namespace egohumanoid;

namespace {
JointSmootherConfig g1_like_config() {
  JointSmootherConfig c;
  const double lo[17] = {-2.618, -0.52, -0.52, -3.0892, -1.5882, -2.618, -1.0472, -1.97222, -1.61443, -1.61443,
                         -3.0892, -2.2515, -2.618, -1.0472, -1.97222, -1.61443, -1.61443};
  const double hi[17] = {2.618, 0.52, 0.52, 2.6704, 2.2515, 2.618, 2.0944, 1.97222, 1.61443, 1.61443,
                         2.6704, 1.5882, 2.618, 2.0944, 1.97222, 1.61443, 1.61443};
  for (int i = 0; i < 17; ++i) {
    const bool wrist = (i >= 3 && (i - 3) % 7 >= 4);
    c.joints[i] = {lo[i], hi[i], i < 3 ? 1.5 : (wrist ? 4.0 : 3.0), i < 3 ? 10.0 : (wrist ? 25.0 : 20.0),
                   i < 3 ? 100.0 : (wrist ? 250.0 : 200.0), 1.0};
  }
  const double hlo[7] = {-1.0472, -0.724312, 0.0, -1.5708, -1.74533, -1.5708, -1.74533};
  const double hhi[7] = {1.0472, 1.0472, 1.74533, 0.0, 0.0, 0.0, 0.0};
  for (int j = 0; j < 7; ++j) {
    c.joints[17 + j] = {hlo[j], hhi[j], 5.0, 40.0, 400.0, 0.0};
    const double s = j == 0 ? 1.0 : -1.0;  // the right hand mirrors the left
    c.joints[24 + j] = {std::min(s * hlo[j], s * hhi[j]), std::max(s * hlo[j], s * hhi[j]), 5.0, 40.0, 400.0, 0.0};
  }
  return c;
}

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
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--cycles") && i + 1 < argc) {
      cycles = std::atol(argv[++i]);
    } else if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) {
      seed = std::strtoul(argv[++i], nullptr, 10);
    } else {
      std::fprintf(stderr, "usage: %s [--cycles N] [--seed S]\n", argv[0]);
      return 2;
    }
  }
  if (cycles < 100) {
    std::fprintf(stderr, "--cycles must be >= 100\n");
    return 2;
  }
  const JointSmootherConfig cfg = g1_like_config();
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
          in.target_position_rad[j] = close ? 0.6 * (std::abs(L.lower_rad) > std::abs(L.upper_rad) ? L.lower_rad : L.upper_rad) : 0.0;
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
      sum / static_cast<double>(us.size()), percentile(us, 0.5), percentile(us, 0.99), *std::max_element(us.begin(), us.end()),
      cycles, kSmoothedJoints, static_cast<double>(recalc) / static_cast<double>(cycles),
      static_cast<long>(k.brake_interventions), static_cast<long>(k.position_interventions),
      static_cast<long>(k.velocity_interventions), static_cast<long>(k.errors));
  return 0;
}
