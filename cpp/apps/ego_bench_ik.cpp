// Arm IK benchmark: our ArmIk (cold from mid-range, and warm near the current solution) against
// KDL's plain ChainIkSolverPos_NR_JL on the same poses in the same run, plus KDL FK timing.
// Prints ONE JSON object on stdout; progress on stderr.
//
//   ego_bench_ik [--urdf PATH] [--n 10000] [--seed S] [--max-iterations N] [--max-attempts N]
//
// The last two override IkConfig's defaults (the solver's iteration budget and restarts).
//
// Poses: FK (KDL, RobotModel::ee_pose) of uniformly random in-limit arm and waist configurations,
// sides alternating. Success: |dp| <= 1e-4 m and rotation angle <= 1e-3 rad, checked with KDL FK.
// Warm: seed = a random configuration q0, target = FK(q0 + dq), dq uniform in +-0.05 rad per joint
// (a few cm and degrees, as between 20 Hz targets in the loop).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_nr_jl.hpp>
#include <kdl/chainiksolvervel_pinv.hpp>

#include "egohumanoid/ik.hpp"
#include "egohumanoid/robot_model.hpp"
#include "egohumanoid/se3.hpp"

using namespace egohumanoid;
using Clock = std::chrono::steady_clock;

namespace {

constexpr double kTolPos = 1e-4;
constexpr double kTolRot = 1e-3;

struct Stats {
  double mean = 0, p50 = 0, p99 = 0, max = 0;
};

Stats stats(std::vector<double> v) {
  Stats s;
  if (v.empty()) return s;
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  std::sort(v.begin(), v.end());
  auto pct = [&](double p) {
    const auto i = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size()))) - 1;
    return v[std::min(i, v.size() - 1)];
  };
  s.p50 = pct(0.50);
  s.p99 = pct(0.99);
  s.max = v.back();
  return s;
}

double us_since(Clock::time_point t0) { return std::chrono::duration<double, std::micro>(Clock::now() - t0).count(); }

bool within_tol(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm() <= kTolPos &&
         se3::so3_log(a.linear().transpose() * b.linear()).norm() <= kTolRot;
}

KDL::Frame to_kdl(const Eigen::Isometry3d& T) {
  KDL::Frame f;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) f.M(r, c) = T.linear()(r, c);
    f.p(r) = T.translation()(r);
  }
  return f;
}

Eigen::Isometry3d to_eigen(const KDL::Frame& f) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = f.M(r, c);
    T.translation()(r) = f.p(r);
  }
  return T;
}

// KDL's plain NR_JL on the 7-joint part of an arm chain (the waist segments become a fixed prefix).
struct KdlBaseline {
  KDL::Chain waist;  // segments up to and including the last waist joint
  KDL::Chain arm;    // the rest: 7 joints to the EE
  std::unique_ptr<KDL::ChainFkSolverPos_recursive> fk;
  std::unique_ptr<KDL::ChainIkSolverVel_pinv> vel;
  std::unique_ptr<KDL::ChainIkSolverPos_NR_JL> ik;
  KDL::JntArray lo{7}, hi{7}, q_init{7}, q_out{7};

  KdlBaseline(const RobotModel& m, Side side) {
    const KDL::Chain& full = m.arm_kdl_chain(side);
    int movable = 0;
    for (unsigned int i = 0; i < full.getNrOfSegments(); ++i) {
      const KDL::Segment& s = full.getSegment(i);
      (movable < kNumWaistJoints ? waist : arm).addSegment(s);
      if (s.getJoint().getType() != KDL::Joint::Fixed) ++movable;
    }
    const int first = arm_first_index(side);
    for (int i = 0; i < 7; ++i) {
      lo(i) = m.body_limits(first + i).lower_rad;
      hi(i) = m.body_limits(first + i).upper_rad;
    }
    fk = std::make_unique<KDL::ChainFkSolverPos_recursive>(arm);
    vel = std::make_unique<KDL::ChainIkSolverVel_pinv>(arm);
    // KDL's defaults: 100 iterations; eps 1e-5 per twist component (below our tolerances).
    ik = std::make_unique<KDL::ChainIkSolverPos_NR_JL>(arm, lo, hi, *fk, *vel, 100, 1e-5);
  }
  Eigen::Isometry3d prefix(const WaistQ& w) const {
    KDL::Frame f = KDL::Frame::Identity();
    int k = 0;
    for (unsigned int i = 0; i < waist.getNrOfSegments(); ++i) {
      const KDL::Segment& s = waist.getSegment(i);
      f = f * s.pose(s.getJoint().getType() == KDL::Joint::Fixed ? 0.0 : w(k++));
    }
    return to_eigen(f);
  }
};

void usage() {
  std::fprintf(stderr,
               "usage: ego_bench_ik [--urdf PATH] [--n N] [--seed S] [--max-iterations N] [--max-attempts N]\n");
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

}  // namespace

int main(int argc, char** argv) {
  std::string urdf = std::string(EGO_SOURCE_DIR) + "/models/g1/g1_29dof_dex3.urdf";
  long n = 10000;
  unsigned long seed = 1;
  IkConfig config;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "--urdf" || a == "--n" || a == "--seed" || a == "--max-iterations" || a == "--max-attempts") &&
        i + 1 < argc) {
      const char* v = argv[++i];
      if (a == "--urdf") {
        urdf = v;
      } else {
        char* end = nullptr;
        const long x = std::strtol(v, &end, 10);
        const long min = a == "--seed" ? 0 : 1;
        if (end == v || *end != '\0' || x < min || x > 1000000000L) {
          std::fprintf(stderr, "ego_bench_ik: %s needs an integer >= %ld, got '%s'\n", a.c_str(), min, v);
          return 2;
        }
        if (a == "--n") n = x;
        if (a == "--seed") seed = static_cast<unsigned long>(x);
        if (a == "--max-iterations") config.max_iterations = static_cast<int>(x);
        if (a == "--max-attempts") config.max_attempts = static_cast<int>(x);
      }
    } else {
      usage();
      return 2;
    }
  }

  std::unique_ptr<RobotModel> model;
  try {
    model = std::make_unique<RobotModel>(RobotModel::from_urdf_file(urdf));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ego_bench_ik: %s\n", e.what());
    return 1;
  }
  ArmIk ik[2] = {ArmIk(*model, Side::kLeft, config), ArmIk(*model, Side::kRight, config)};
  KdlBaseline base[2] = {KdlBaseline(*model, Side::kLeft), KdlBaseline(*model, Side::kRight)};

  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  auto random_body = [&]() {
    BodyQ q;
    for (int j = 0; j < kNumBodyJoints; ++j) {
      const JointLimits& l = model->body_limits(j);
      q(j) = l.lower_rad + u01(rng) * (l.upper_rad - l.lower_rad);
    }
    return q;
  };
  auto arm_of = [](const BodyQ& q, Side s) { return ArmQ(q.segment<7>(arm_first_index(s))); };
  auto waist_of = [](const BodyQ& q) { return WaistQ(q.segment<3>(spec::kWaistFirst)); };

  // --- FK ------------------------------------------------------------------------------------
  std::fprintf(stderr, "ego_bench_ik: FK x %ld\n", n);
  std::vector<double> t_fk;
  t_fk.reserve(static_cast<std::size_t>(n));
  volatile double sink = 0;  // keeps the FK calls from being optimised away
  for (long i = 0; i < n; ++i) {
    const BodyQ q = random_body();
    const auto t0 = Clock::now();
    const FkResult r = model->fk(q);
    t_fk.push_back(us_since(t0));
    sink = sink + r.left_ee.translation().x() + r.right_ee.translation().y() + r.head_camera.translation().z();
  }

  // --- cold: ours and KDL NR_JL on the same poses ----------------------------------------------
  std::fprintf(stderr, "ego_bench_ik: cold IK x %ld (ours + KDL NR_JL)\n", n);
  std::vector<double> t_cold, t_base;
  t_cold.reserve(static_cast<std::size_t>(n));
  t_base.reserve(static_cast<std::size_t>(n));
  long ok_cold = 0, ok_flag = 0, ok_base = 0, limit_violations = 0;
  double iters_cold = 0, attempts_cold = 0;
  for (long i = 0; i < n; ++i) {
    const Side s = (i % 2 == 0) ? Side::kLeft : Side::kRight;
    const int si = static_cast<int>(s);
    const BodyQ q = random_body();
    const Eigen::Isometry3d target = model->ee_pose(s, q);
    const WaistQ w = waist_of(q);
    const ArmQ seed_q = ik[si].mid_range();
    ArmQ sol;
    const auto t0 = Clock::now();
    const IkResult r = ik[si].solve(target, seed_q, w, sol);
    t_cold.push_back(us_since(t0));
    iters_cold += r.iterations;
    attempts_cold += r.attempts;
    BodyQ qs = q;
    qs.segment<7>(arm_first_index(s)) = sol;
    const bool verified = within_tol(model->ee_pose(s, qs), target);
    if (r.ok()) ++ok_flag;
    if (r.ok() && verified) ++ok_cold;
    if ((sol.array() < ik[si].lower().array()).any() || (sol.array() > ik[si].upper().array()).any())
      ++limit_violations;

    // Baseline: the target in the arm sub-chain's base frame (computed outside the timing).
    KdlBaseline& b = base[si];
    const KDL::Frame tk = to_kdl(b.prefix(w).inverse() * target);
    for (int j = 0; j < 7; ++j) b.q_init(j) = seed_q(j);
    const auto t1 = Clock::now();
    b.ik->CartToJnt(b.q_init, tk, b.q_out);
    t_base.push_back(us_since(t1));
    BodyQ qb = q;
    for (int j = 0; j < 7; ++j) qb(arm_first_index(s) + j) = b.q_out(j);
    if (within_tol(model->ee_pose(s, qb), target)) ++ok_base;
  }

  // --- warm: targets a few cm / degrees from the current solution ------------------------------
  std::fprintf(stderr, "ego_bench_ik: warm IK x %ld\n", n);
  std::vector<double> t_warm;
  t_warm.reserve(static_cast<std::size_t>(n));
  long ok_warm = 0;
  double step_m = 0, step_deg = 0, iters_warm = 0;
  std::uniform_real_distribution<double> dqd(-0.05, 0.05);
  for (long i = 0; i < n; ++i) {
    const Side s = (i % 2 == 0) ? Side::kLeft : Side::kRight;
    const int si = static_cast<int>(s);
    const BodyQ q0 = random_body();
    BodyQ q1 = q0;
    for (int j = 0; j < 7; ++j) {
      const int idx = arm_first_index(s) + j;
      const JointLimits& l = model->body_limits(idx);
      q1(idx) = std::clamp(q0(idx) + dqd(rng), l.lower_rad, l.upper_rad);
    }
    const Eigen::Isometry3d T0 = model->ee_pose(s, q0);
    const Eigen::Isometry3d target = model->ee_pose(s, q1);
    step_m += (target.translation() - T0.translation()).norm();
    step_deg += se3::so3_log(T0.linear().transpose() * target.linear()).norm() * 180.0 / M_PI;
    ArmQ sol;
    const auto t0 = Clock::now();
    const IkResult r = ik[si].solve(target, arm_of(q0, s), waist_of(q0), sol);
    t_warm.push_back(us_since(t0));
    iters_warm += r.iterations;
    BodyQ qs = q0;
    qs.segment<7>(arm_first_index(s)) = sol;
    if (r.ok() && within_tol(model->ee_pose(s, qs), target)) ++ok_warm;
  }

  const Stats fk = stats(t_fk), cold = stats(t_cold), warm = stats(t_warm), bl = stats(t_base);
  const double dn = static_cast<double>(n);
  std::printf(
      "{\"ik_cold_n\": %ld, \"ik_cold_success_rate\": %.6f, \"ik_cold_flagged_success_rate\": %.6f, "
      "\"ik_cold_mean_us\": %.3f, \"ik_cold_p50_us\": %.3f, \"ik_cold_p99_us\": %.3f, \"ik_cold_max_us\": %.3f, "
      "\"ik_cold_mean_iterations\": %.2f, \"ik_cold_mean_attempts\": %.3f, \"ik_cold_limit_violations\": %ld, "
      "\"ik_warm_n\": %ld, \"ik_warm_success_rate\": %.6f, \"ik_warm_mean_us\": %.3f, \"ik_warm_p50_us\": %.3f, "
      "\"ik_warm_p99_us\": %.3f, \"ik_warm_max_us\": %.3f, \"ik_warm_mean_iterations\": %.2f, "
      "\"ik_warm_mean_step_m\": %.4f, \"ik_warm_mean_step_deg\": %.3f, "
      "\"ik_baseline_success_rate\": %.6f, \"ik_baseline_mean_us\": %.3f, \"ik_baseline_p99_us\": %.3f, "
      "\"ik_cold_speedup_vs_baseline\": %.3f, \"fk_mean_us\": %.4f, \"fk_p99_us\": %.4f, "
      "\"ik_tolerance_m\": %g, \"ik_tolerance_rad\": %g, \"ik_max_iterations\": %d, \"ik_max_attempts\": %d, "
      "\"seed\": %lu, \"urdf\": %s}\n",
      n, ok_cold / dn, ok_flag / dn, cold.mean, cold.p50, cold.p99, cold.max, iters_cold / dn, attempts_cold / dn,
      limit_violations, n, ok_warm / dn, warm.mean, warm.p50, warm.p99, warm.max, iters_warm / dn, step_m / dn,
      step_deg / dn, ok_base / dn, bl.mean, bl.p99, bl.mean / std::max(cold.mean, 1e-9), fk.mean, fk.p99, kTolPos,
      kTolRot, config.max_iterations, config.max_attempts, seed, json_string(urdf).c_str());
  return 0;
}
