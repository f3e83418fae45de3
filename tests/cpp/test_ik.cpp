// Arm IK on the project's G1 model: seeded round trips (count: EGO_IK_TEST_N, default 1000 per
// arm), limits respected, warm start, unreachable targets flagged with the closest solution,
// bounded iterations, bad input, no allocation after construction, determinism.

#include <gtest/gtest.h>

#include "ci_require.hpp"

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <new>
#include <random>
#include <string>

#include "egohumanoid/ik.hpp"
#include "egohumanoid/robot_model.hpp"
#include "egohumanoid/se3.hpp"

#include "alloc_counter.hpp"

using namespace egohumanoid;

namespace {

const std::string kG1Urdf = std::string(EGO_SOURCE_DIR) + "/models/g1/g1_29dof_dex3.urdf";

int test_count() {
  const char* v = std::getenv("EGO_IK_TEST_N");
  if (v == nullptr) return 1000;
  const int n = std::atoi(v);
  return n > 0 ? n : 1000;
}

bool within_limits(const ArmIk& ik, const ArmQ& q) {
  return (q.array() >= ik.lower().array()).all() && (q.array() <= ik.upper().array()).all();
}

double rot_angle(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return se3::so3_log(a.linear().transpose() * b.linear()).norm();
}

class ArmIkTest : public ::testing::Test {
 protected:
  void SetUp() override {
    EGO_REQUIRE_OR_SKIP(std::filesystem::exists(kG1Urdf),
                        kG1Urdf << " missing: generate it (egohumanoid model generate)");
    model_ = std::make_unique<RobotModel>(RobotModel::from_urdf_file(kG1Urdf));
  }
  ArmQ random_arm(const ArmIk& ik) {
    ArmQ q;
    for (int i = 0; i < 7; ++i) q(i) = ik.lower()(i) + u_(rng_) * (ik.upper()(i) - ik.lower()(i));
    return q;
  }
  WaistQ random_waist() {
    WaistQ w;
    for (int i = 0; i < 3; ++i) {
      const JointLimits& l = model_->body_limits(spec::kWaistFirst + i);
      w(i) = l.lower_rad + u_(rng_) * (l.upper_rad - l.lower_rad);
    }
    return w;
  }
  // The EE pose through the KDL chain of the full model (independent of ArmIk's own FK).
  Eigen::Isometry3d kdl_pose(Side s, const ArmQ& q, const WaistQ& w) const {
    BodyQ b = BodyQ::Zero();
    b.segment<3>(spec::kWaistFirst) = w;
    b.segment<7>(arm_first_index(s)) = q;
    return model_->ee_pose(s, b);
  }
  std::unique_ptr<RobotModel> model_;
  std::mt19937_64 rng_{20240601};
  std::uniform_real_distribution<double> u_{0.0, 1.0};
};

}  // namespace

TEST_F(ArmIkTest, FkMatchesKdl) {
  for (const Side s : {Side::kLeft, Side::kRight}) {
    const ArmIk ik(*model_, s);
    for (int t = 0; t < 200; ++t) {
      const ArmQ q = random_arm(ik);
      const WaistQ w = random_waist();
      EXPECT_LT((ik.fk(q, w).matrix() - kdl_pose(s, q, w).matrix()).cwiseAbs().maxCoeff(), 1e-12);
    }
  }
}

TEST_F(ArmIkTest, ColdRoundTripsFromMidRange) {
  const int n = test_count();
  for (const Side s : {Side::kLeft, Side::kRight}) {
    ArmIk ik(*model_, s);
    int ok = 0;
    for (int t = 0; t < n; ++t) {
      const ArmQ q = random_arm(ik);
      const WaistQ w = random_waist();
      const Eigen::Isometry3d target = kdl_pose(s, q, w);
      ArmQ sol;
      const IkResult r = ik.solve(target, ik.mid_range(), w, sol);
      ASSERT_TRUE(within_limits(ik, sol));
      EXPECT_LE(r.iterations, ik.config().max_iterations);
      EXPECT_LE(r.attempts, ik.config().max_attempts);
      const Eigen::Isometry3d got = kdl_pose(s, sol, w);
      const double dp = (got.translation() - target.translation()).norm();
      const double dr = rot_angle(got, target);
      EXPECT_NEAR(dp, r.pos_error_m, 1e-9);
      EXPECT_NEAR(dr, r.rot_error_rad, 1e-9);
      if (r.ok()) {
        ++ok;
        EXPECT_LE(dp, 1e-4);
        EXPECT_LE(dr, 1e-3);
      }
    }
    // The benchmark measures >= 99.9% on 10,000 poses; allow some slack for small n.
    EXPECT_GE(static_cast<double>(ok) / n, 0.99) << ok << " of " << n << " side " << static_cast<int>(s);
  }
}

TEST_F(ArmIkTest, WarmStartConvergesFastAndStaysNearTheSeed) {
  const int n = test_count();
  for (const Side s : {Side::kLeft, Side::kRight}) {
    ArmIk ik(*model_, s);
    long iters_warm = 0, iters_cold = 0;
    int ok = 0;
    double max_jump = 0;
    for (int t = 0; t < n; ++t) {
      const ArmQ q0 = random_arm(ik);
      ArmQ q1 = q0;
      for (int i = 0; i < 7; ++i) q1(i) = std::clamp(q0(i) + 0.1 * (u_(rng_) - 0.5), ik.lower()(i), ik.upper()(i));
      const WaistQ w = random_waist();
      const Eigen::Isometry3d target = kdl_pose(s, q1, w);
      ArmQ warm, cold;
      const IkResult rw = ik.solve(target, q0, w, warm);
      const IkResult rc = ik.solve(target, ik.mid_range(), w, cold);
      iters_warm += rw.iterations;
      iters_cold += rc.iterations;
      if (rw.ok()) {
        ++ok;
        if (rw.attempts == 1) max_jump = std::max(max_jump, (warm - q0).cwiseAbs().maxCoeff());
      }
    }
    EXPECT_GE(ok, n - n / 200);
    EXPECT_LT(static_cast<double>(iters_warm) / n, 8.0);
    EXPECT_LT(iters_warm * 3, iters_cold);
    // A warm solution without restarts stays near the current configuration (no branch flips).
    EXPECT_LT(max_jump, 0.5);
  }
}

TEST_F(ArmIkTest, TrackingAStreamOfNearbyTargets) {
  // As in the loop: a smooth reachable path (FK of a joint-space path), each target a few mm from
  // the last, seeded with the previous solution: converges without restarts and moves little.
  for (const Side s : {Side::kLeft, Side::kRight}) {
    ArmIk ik(*model_, s);
    const WaistQ w(0.1, -0.05, 0.08);
    const ArmQ centre = ik.mid_range() + 0.25 * (random_arm(ik) - ik.mid_range());
    const ArmQ amp = 0.2 * (ik.upper() - ik.lower()).cwiseMin(ArmQ::Constant(2.0));
    auto path = [&](int t) {
      ArmQ q;
      for (int i = 0; i < 7; ++i) q(i) = centre(i) + 0.5 * amp(i) * std::sin(0.01 * t * (1.0 + 0.3 * i) + i);
      return ArmQ(q.cwiseMax(ik.lower()).cwiseMin(ik.upper()));
    };
    ArmQ q = path(0);
    for (int t = 1; t < 400; ++t) {
      ArmQ next;
      const IkResult r = ik.solve(ik.fk(path(t), w), q, w, next);
      ASSERT_TRUE(r.ok()) << "step " << t << " pos err " << r.pos_error_m << " rot err " << r.rot_error_rad;
      EXPECT_EQ(r.attempts, 1) << "step " << t;
      EXPECT_LE(r.iterations, 6) << "step " << t;
      EXPECT_LT((next - q).cwiseAbs().maxCoeff(), 0.1) << "step " << t;
      q = next;
    }
  }
}

TEST_F(ArmIkTest, TargetMovingBeyondReachStopsAtTheBoundaryWithoutBranchFlips) {
  // The default (closest_from_seed) keeps the seed's branch when a target leaves the workspace.
  ArmIk ik(*model_, Side::kRight);
  const WaistQ w = WaistQ::Zero();
  ArmQ q = ik.mid_range();
  const Eigen::Isometry3d start = ik.fk(q, w);
  int unreachable = 0;
  for (int t = 0; t < 120; ++t) {
    Eigen::Isometry3d target = start;
    target.translation() += Eigen::Vector3d(0.01 * t, -0.005 * t, 0.0);  // up to 1.2 m away
    ArmQ next;
    const IkResult r = ik.solve(target, q, w, next);
    unreachable += r.ok() ? 0 : 1;
    EXPECT_LT((next - q).cwiseAbs().maxCoeff(), 0.6) << "step " << t;
    q = next;
  }
  EXPECT_GT(unreachable, 40);
}

TEST_F(ArmIkTest, UnreachableTargetIsFlaggedWithTheClosestSolution) {
  for (const Side s : {Side::kLeft, Side::kRight}) {
    IkConfig global;
    global.closest_from_seed = false;  // the closest over all restarts
    ArmIk ik(*model_, s, global);
    ArmIk local(*model_, s);
    const WaistQ w = WaistQ::Zero();
    Eigen::Isometry3d target = Eigen::Isometry3d::Identity();
    target.translation() = Eigen::Vector3d(1.5, s == Side::kLeft ? 0.5 : -0.5, 0.6);  // far beyond reach
    ArmQ sol;
    const IkResult r = ik.solve(target, ik.mid_range(), w, sol);
    EXPECT_EQ(r.status, IkStatus::kUnreachable);
    EXPECT_FALSE(r.ok());
    EXPECT_TRUE(within_limits(ik, sol));
    EXPECT_GT(r.pos_error_m, 0.5);
    EXPECT_LE(r.iterations, ik.config().max_iterations);
    // Closest: no random in-limit configuration has a lower weighted residual.
    const double wp = ik.config().pos_weight, wr = ik.config().rot_weight;
    double best_random = 1e9;
    for (int t = 0; t < 5000; ++t) {
      const Eigen::Isometry3d T = ik.fk(random_arm(ik), w);
      const double e2 =
          std::pow(wp * (T.translation() - target.translation()).norm(), 2) + std::pow(wr * rot_angle(T, target), 2);
      best_random = std::min(best_random, std::sqrt(e2));
    }
    EXPECT_LE(r.residual, best_random + 1e-6);
    // And the residual reported is that of the returned configuration.
    const Eigen::Isometry3d got = kdl_pose(s, sol, w);
    EXPECT_NEAR(r.pos_error_m, (got.translation() - target.translation()).norm(), 1e-9);
    // From the seed's branch: flagged too, never closer than the global search.
    ArmQ sol_local;
    const IkResult rl = local.solve(target, local.mid_range(), w, sol_local);
    EXPECT_EQ(rl.status, IkStatus::kUnreachable);
    EXPECT_TRUE(within_limits(local, sol_local));
    EXPECT_GE(rl.residual, r.residual - 1e-12);
  }
}

TEST_F(ArmIkTest, IterationBudgetIsHonoured) {
  IkConfig c;
  c.max_iterations = 7;
  ArmIk ik(*model_, Side::kLeft, c);
  Eigen::Isometry3d target = Eigen::Isometry3d::Identity();
  target.translation() = Eigen::Vector3d(2.0, 0.0, 0.0);
  ArmQ sol;
  const IkResult r = ik.solve(target, ik.mid_range(), WaistQ::Zero(), sol);
  EXPECT_EQ(r.status, IkStatus::kUnreachable);
  EXPECT_LE(r.iterations, 7);
  EXPECT_TRUE(within_limits(ik, sol));
}

TEST_F(ArmIkTest, LimitsRespectedForTargetsNeedingOutOfRangeJoints) {
  // Targets from configurations beyond the limits (FK without limits) and seeds outside them.
  ArmIk ik(*model_, Side::kLeft);
  for (int t = 0; t < 200; ++t) {
    ArmQ q = random_arm(ik);
    const int j = t % 7;
    q(j) = (t % 2 == 0) ? ik.upper()(j) + 0.4 : ik.lower()(j) - 0.4;
    const WaistQ w = random_waist();
    ArmQ seed = ik.mid_range();
    seed(j) = q(j);  // outside the limits: clamped
    ArmQ sol;
    (void)ik.solve(ik.fk(q, w), seed, w, sol);
    ASSERT_TRUE(within_limits(ik, sol)) << t;
  }
}

TEST_F(ArmIkTest, BadInputIsReportedNotThrown) {
  ArmIk ik(*model_, Side::kLeft);
  Eigen::Isometry3d target = ik.fk(ik.mid_range(), WaistQ::Zero());
  target.translation().x() = std::numeric_limits<double>::quiet_NaN();
  ArmQ seed = ik.mid_range();
  seed(0) = ik.upper()(0) + 1.0;
  ArmQ sol;
  IkResult r = ik.solve(target, seed, WaistQ::Zero(), sol);
  EXPECT_EQ(r.status, IkStatus::kBadInput);
  EXPECT_DOUBLE_EQ(sol(0), ik.upper()(0));  // the seed, clamped
  seed(1) = std::numeric_limits<double>::infinity();
  r = ik.solve(ik.fk(ik.mid_range(), WaistQ::Zero()), seed, WaistQ::Zero(), sol);
  EXPECT_EQ(r.status, IkStatus::kBadInput);
  EXPECT_TRUE(within_limits(ik, sol));
}

TEST_F(ArmIkTest, ConfigIsValidated) {
  IkConfig c;
  c.pos_tolerance_m = 0;
  EXPECT_THROW(ArmIk(*model_, Side::kLeft, c), std::invalid_argument);
  c = IkConfig{};
  c.stall_window = 100;
  EXPECT_THROW(ArmIk(*model_, Side::kLeft, c), std::invalid_argument);
  c = IkConfig{};
  c.rot_weight = -1;
  ArmIk ik(*model_, Side::kLeft);
  EXPECT_THROW(ik.set_config(c), std::invalid_argument);
}

TEST_F(ArmIkTest, NoAllocationAfterConstruction) {
  ArmIk left(*model_, Side::kLeft);
  ArmIk right(*model_, Side::kRight);
  // Prepare the inputs first (the test's own containers may allocate).
  constexpr int kN = 300;
  std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>> targets;
  std::vector<ArmQ> seeds;
  std::vector<WaistQ> waists;
  for (int t = 0; t < kN; ++t) {
    const WaistQ w = random_waist();
    const ArmQ q = random_arm(left);
    targets.push_back(left.fk(q, w));
    seeds.push_back(t % 2 == 0 ? left.mid_range() : ArmQ((q.array() + 0.05).cwiseMin(left.upper().array())));
    waists.push_back(w);
  }
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(3, 0, 0);
  Eigen::Isometry3d bad = targets[0];
  bad.translation().x() = std::numeric_limits<double>::quiet_NaN();
  ArmQ sol;
  int converged = 0;
  const long before = g_allocations.load();
  for (int t = 0; t < kN; ++t) {
    converged += left.solve(targets[t], seeds[t], waists[t], sol).ok() ? 1 : 0;
    (void)right.solve(right.fk(seeds[t], waists[t]), right.mid_range(), waists[t], sol);
  }
  (void)left.solve(far, left.mid_range(), WaistQ::Zero(), sol);
  (void)left.solve(bad, left.mid_range(), WaistQ::Zero(), sol);
  const long after_ik = g_allocations.load();
  // RobotModel's KDL FK does not allocate either.
  BodyQ qb = BodyQ::Zero();
  double sum = 0;
  for (int t = 0; t < kN; ++t) {
    qb.segment<7>(spec::kLeftArmFirst) = seeds[t];
    qb.segment<3>(spec::kWaistFirst) = waists[t];
    const FkResult f = model_->fk(qb);
    sum += f.left_ee.translation().x() + f.head_camera.translation().z();
  }
  const long after = g_allocations.load();
  EXPECT_EQ(after_ik - before, 0) << "solve() allocated";
  EXPECT_EQ(after - after_ik, 0) << "RobotModel::fk() allocated";
  EXPECT_TRUE(std::isfinite(sum));
  EXPECT_GT(converged, kN * 9 / 10);
  // The counter works: an allocation is seen.
  auto* p = new int(3);
  EXPECT_GT(g_allocations.load(), after);
  delete p;
}

TEST_F(ArmIkTest, DeterministicAcrossCallsAndInstances) {
  ArmIk a(*model_, Side::kRight);
  ArmIk b(*model_, Side::kRight);
  for (int t = 0; t < 200; ++t) {
    const ArmQ q = random_arm(a);
    const WaistQ w = random_waist();
    const Eigen::Isometry3d target = a.fk(q, w);
    ArmQ s1, s2, s3;
    const IkResult r1 = a.solve(target, a.mid_range(), w, s1);
    // Another solve in between must not change the next result (no hidden state).
    ArmQ junk;
    (void)a.solve(a.fk(random_arm(a), w), random_arm(a), w, junk);
    const IkResult r2 = a.solve(target, a.mid_range(), w, s2);
    const IkResult r3 = b.solve(target, b.mid_range(), w, s3);
    EXPECT_EQ(s1, s2);
    EXPECT_EQ(s1, s3);
    EXPECT_EQ(r1.iterations, r2.iterations);
    EXPECT_EQ(r1.iterations, r3.iterations);
    EXPECT_EQ(r1.residual, r3.residual);
  }
}
