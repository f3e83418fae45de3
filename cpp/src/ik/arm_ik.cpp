#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Cholesky>

#include "egohumanoid/ik.hpp"
#include "egohumanoid/se3.hpp"

namespace egohumanoid {
namespace {

constexpr int kDof = spec::kArmDof;
constexpr int kMaxStallWindow = 32;

// splitmix64: tiny, deterministic, no allocation.
struct Rng {
  std::uint64_t s;
  double uniform() {
    std::uint64_t z = (s += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return static_cast<double>(z >> 11) * (1.0 / 9007199254740992.0);  // [0, 1)
  }
};

}  // namespace

ArmIk::ArmIk(const RobotModel& model, Side side, const IkConfig& config) : side_(side) {
  set_config(config);
  const SerialChain& c = model.arm_chain(side);
  if (c.num_joints() != kArmChainJoints) throw std::invalid_argument("ArmIk: arm chain must have 10 joints");
  for (int i = 0; i < kNumWaistJoints; ++i) waist_[i] = c.joint(i);
  for (int i = 0; i < kDof; ++i) arm_[i] = c.joint(kNumWaistJoints + i);
  tip_R_ = c.tip().linear();
  tip_p_ = c.tip().translation();
  const int first = arm_first_index(side);
  for (int i = 0; i < kDof; ++i) {
    const JointLimits& l = model.body_limits(first + i);
    lo_(i) = l.lower_rad;
    hi_(i) = l.upper_rad;
  }
  base_R_.setIdentity();
  base_p_.setZero();
  target_R_.setIdentity();
  target_p_.setZero();
}

void ArmIk::set_config(const IkConfig& c) {
  auto bad = [](const char* what) { throw std::invalid_argument(std::string("IkConfig: ") + what); };
  if (!(c.pos_tolerance_m > 0) || !(c.rot_tolerance_rad > 0)) bad("tolerances must be > 0");
  if (!(c.pos_weight > 0) || !(c.rot_weight > 0)) bad("pos_weight and rot_weight must be > 0");
  if (c.max_iterations < 1 || c.max_attempts < 1 || c.attempt_iterations < 1) {
    bad("max_iterations, max_attempts and attempt_iterations must be >= 1");
  }
  if (c.stall_window < 1 || c.stall_window > kMaxStallWindow) bad("stall_window must be in [1, 32]");
  if (!(c.stall_ratio >= 0 && c.stall_ratio < 1)) bad("stall_ratio must be in [0, 1)");
  if (!(c.damping_scale > 0) || !(c.damping_floor >= 0)) bad("damping_scale must be > 0, damping_floor >= 0");
  config_ = c;
}

void ArmIk::base_pose(const WaistQ& waist, Eigen::Matrix3d& R, Eigen::Vector3d& p) const {
  R.setIdentity();
  p.setZero();
  for (int i = 0; i < kNumWaistJoints; ++i) {
    p += R * waist_[i].p;
    R = (R * waist_[i].R * axis_rotation(waist_[i].axis, waist(i))).eval();
  }
}

Eigen::Isometry3d ArmIk::fk(const ArmQ& q, const WaistQ& waist) const {
  Eigen::Matrix3d R;
  Eigen::Vector3d p;
  base_pose(waist, R, p);
  for (int i = 0; i < kDof; ++i) {
    p += R * arm_[i].p;
    R = (R * arm_[i].R * axis_rotation(arm_[i].axis, q(i))).eval();
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = p + R * tip_p_;
  T.linear() = R * tip_R_;
  return T;
}

void ArmIk::evaluate(const ArmQ& q, Eval& ev, Mat67* J) const {
  Eigen::Matrix3d R = base_R_;
  Eigen::Vector3d p = base_p_;
  Eigen::Vector3d z[kDof];
  Eigen::Vector3d o[kDof];
  for (int i = 0; i < kDof; ++i) {
    p += R * arm_[i].p;
    R = (R * arm_[i].R).eval();
    z[i] = R * arm_[i].axis;
    o[i] = p;
    R = (R * axis_rotation(arm_[i].axis, q(i))).eval();
  }
  ev.p = p + R * tip_p_;
  ev.R = R * tip_R_;
  const Eigen::Vector3d dp = target_p_ - ev.p;
  const Eigen::Vector3d dr = se3::so3_log(target_R_ * ev.R.transpose());  // world-frame rotation error
  ev.pos_err = dp.norm();
  ev.rot_err = dr.norm();
  ev.e.head<3>() = config_.pos_weight * dp;
  ev.e.tail<3>() = config_.rot_weight * dr;
  ev.cost = 0.5 * ev.e.squaredNorm();
  if (J != nullptr) {
    for (int i = 0; i < kDof; ++i) {
      J->col(i).head<3>() = config_.pos_weight * z[i].cross(ev.p - o[i]);
      J->col(i).tail<3>() = config_.rot_weight * z[i];
    }
  }
}

bool ArmIk::converged(const Eval& ev) const {
  return ev.pos_err <= config_.pos_tolerance_m && ev.rot_err <= config_.rot_tolerance_rad;
}

IkResult ArmIk::solve(const Eigen::Isometry3d& target, const ArmQ& seed, const WaistQ& waist, ArmQ& q_out) {
  IkResult res;
  const ArmQ start = seed.allFinite() ? ArmQ(seed.cwiseMax(lo_).cwiseMin(hi_)) : mid_range();
  if (!target.matrix().allFinite() || !waist.allFinite() || !seed.allFinite()) {
    q_out = start;
    res.status = IkStatus::kBadInput;
    return res;
  }
  base_pose(waist, base_R_, base_p_);
  target_R_ = target.linear();
  target_p_ = target.translation();

  const IkConfig& c = config_;
  Rng rng{c.restart_seed};
  ArmQ q = start;
  ArmQ best_q = q;
  Eval best{};
  best.cost = std::numeric_limits<double>::infinity();
  ArmQ seed_best_q = q;  // the closest reached in the seed's own attempt
  Eval seed_best{};
  Eval ev{}, trial{};
  Mat67 J, J_trial;
  std::array<double, kMaxStallWindow> hist{};
  bool done = false;
  int iters = 0;
  int attempts = 0;

  while (!done && attempts < c.max_attempts && iters < c.max_iterations) {
    if (attempts > 0) {
      for (int i = 0; i < kDof; ++i) q(i) = lo_(i) + rng.uniform() * (hi_(i) - lo_(i));
    }
    ++attempts;
    evaluate(q, ev, &J);
    ++iters;
    double mu = c.damping_scale;
    int k = 0;  // accepted + rejected steps in this attempt
    hist[0] = ev.cost;
    for (;;) {
      if (ev.cost < best.cost) {
        best = ev;
        best_q = q;
      }
      if (converged(ev)) {
        done = true;
        break;
      }
      if (k >= c.attempt_iterations || iters >= c.max_iterations) break;
      if (k >= c.stall_window && ev.cost > (1.0 - c.stall_ratio) * hist[(k - c.stall_window) % kMaxStallWindow]) break;

      // Damped Gauss-Newton step with joint-limit projection.
      Eigen::Matrix<double, kDof, kDof> A = J.transpose() * J;
      Eigen::Matrix<double, kDof, 1> g = J.transpose() * ev.e;
      A.diagonal().array() += mu * 2.0 * ev.cost + c.damping_floor;
      Eigen::LLT<Eigen::Matrix<double, kDof, kDof>> llt(A);
      ArmQ dq = llt.solve(g);
      bool frozen = false;
      for (int i = 0; i < kDof; ++i) {
        if ((q(i) <= lo_(i) && dq(i) < 0) || (q(i) >= hi_(i) && dq(i) > 0)) {
          A.row(i).setZero();
          A.col(i).setZero();
          A(i, i) = 1.0;
          g(i) = 0.0;
          frozen = true;
        }
      }
      if (frozen) {
        llt.compute(A);
        dq = llt.solve(g);
      }
      const ArmQ q_trial = (q + dq).cwiseMax(lo_).cwiseMin(hi_);
      evaluate(q_trial, trial, &J_trial);
      ++iters;
      ++k;
      if (trial.cost < ev.cost) {
        q = q_trial;
        ev = trial;
        J = J_trial;
        mu = std::max(0.5 * mu, 1e-3);
      } else {
        mu *= 4.0;
      }
      hist[k % kMaxStallWindow] = ev.cost;
    }
    if (attempts == 1) {
      seed_best = best;
      seed_best_q = best_q;
    }
  }

  if (!converged(best) && c.closest_from_seed) {
    best = seed_best;
    best_q = seed_best_q;
  }
  q_out = best_q;
  res.status = converged(best) ? IkStatus::kConverged : IkStatus::kUnreachable;
  res.iterations = iters;
  res.attempts = attempts;
  res.pos_error_m = best.pos_err;
  res.rot_error_rad = best.rot_err;
  res.residual = std::sqrt(2.0 * best.cost);
  return res;
}

}  // namespace egohumanoid
