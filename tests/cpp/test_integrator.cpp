// ActionIntegrator: delta integration round trip, workspace and height clamping, bins -> velocity,
// grippers -> Dex3 postures (mirrored, inside the joint ranges), reset, bad input, no allocation.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>
#include <random>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "egohumanoid/base_frame.hpp"
#include "egohumanoid/integrator.hpp"
#include "egohumanoid/se3.hpp"

#include "alloc_counter.hpp"

using namespace egohumanoid;
namespace s = egohumanoid::spec;
using Action = std::array<double, s::kActionDim>;

namespace {
Eigen::Isometry3d random_pose(std::mt19937_64& rng, const Eigen::Vector3d& centre, double spread) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  q.normalize();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = centre + spread * Eigen::Vector3d(n(rng), n(rng), n(rng));
  return T;
}

IntegratorConfig unbounded() {
  IntegratorConfig c;
  const double inf = std::numeric_limits<double>::infinity();
  c.left_workspace = {{-inf, -inf, -inf}, {inf, inf, inf}};
  c.right_workspace = c.left_workspace;
  c.height_min_m = -inf;
  c.height_max_m = inf;
  return c;
}

double pose_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.matrix() - b.matrix()).cwiseAbs().maxCoeff();
}
}  // namespace

TEST(Integrator, RoundTripOfDeltasReproducesPoses) {
  std::mt19937_64 rng(5);
  const char* env = std::getenv("EGO_TEST_ITERATIONS");
  const int sequences = env ? std::atoi(env) : 20;
  for (int seq = 0; seq < sequences; ++seq) {
    // A smooth-ish random sequence: small random steps in the wrist frame.
    std::vector<Eigen::Isometry3d> L{random_pose(rng, {0.3, 0.2, 0.1}, 0.05)},
        R{random_pose(rng, {0.3, -0.2, 0.1}, 0.05)};
    std::normal_distribution<double> n(0.0, 1.0);
    for (int t = 0; t < 100; ++t) {
      se3::Vec6 dl, dr;
      for (int i = 0; i < 6; ++i) {
        dl[i] = (i < 3 ? 0.01 : 0.1) * n(rng);
        dr[i] = (i < 3 ? 0.01 : 0.1) * n(rng);
      }
      L.push_back(se3::apply_delta(L.back(), dl));
      R.push_back(se3::apply_delta(R.back(), dr));
    }
    ActionIntegrator integ(unbounded());
    ASSERT_TRUE(integ.reset(L[0], R[0], 0.7));
    IntegratorOutput o;
    double worst = 0;
    for (size_t t = 0; t + 1 < L.size(); ++t) {
      Action a{};
      const se3::Vec6 dl = se3::delta(L[t], L[t + 1]), dr = se3::delta(R[t], R[t + 1]);
      for (int i = 0; i < 6; ++i) {
        a[s::kLeftWrist + i] = dl[i];
        a[s::kRightWrist + i] = dr[i];
      }
      ASSERT_TRUE(integ.step(a.data(), o));
      worst = std::max({worst, pose_error(o.left_wrist, L[t + 1]), pose_error(o.right_wrist, R[t + 1])});
    }
    EXPECT_LT(worst, 1e-9);
  }
}

TEST(Integrator, DeltaIsInTheWristFrame) {
  IntegratorConfig c = unbounded();
  ActionIntegrator integ(c);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();  // wrist x = base y
  T.translation() = Eigen::Vector3d(0.3, 0.2, 0.1);
  integ.reset(T, T, 0.7);
  Action a{};
  a[s::kLeftWrist + 0] = 0.01;  // +1 cm along the wrist's x
  a[s::kLeftWrist + 5] = 0.1;   // rotate 0.1 rad about the wrist's z
  IntegratorOutput o;
  integ.step(a.data(), o);
  EXPECT_NEAR((o.left_wrist.translation() - Eigen::Vector3d(0.3, 0.21, 0.1)).norm(), 0.0, 1e-12);
  const Eigen::Matrix3d want = T.linear() * Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_LT((o.left_wrist.linear() - want).norm(), 1e-12);
  EXPECT_LT(pose_error(o.right_wrist, T), 1e-15);  // zero delta: unchanged
}

TEST(Integrator, WorkspaceClampPerArmAndReported) {
  IntegratorConfig c;
  c.left_workspace = {{0.0, 0.0, 0.0}, {0.5, 0.5, 0.5}};
  c.right_workspace = {{0.0, -0.5, 0.0}, {0.5, 0.0, 0.5}};
  ActionIntegrator integ(c);
  Eigen::Isometry3d L = Eigen::Isometry3d::Identity(), R = Eigen::Isometry3d::Identity();
  L.translation() = Eigen::Vector3d(0.48, 0.2, 0.2);
  R.translation() = Eigen::Vector3d(0.2, -0.2, 0.2);
  integ.reset(L, R, 0.7);
  Action a{};
  a[s::kLeftWrist + 0] = 0.04;  // x: 0.48 -> 0.52, beyond 0.5
  a[s::kLeftWrist + 3] = 0.2;   // with a rotation that still applies
  IntegratorOutput o;
  ASSERT_TRUE(integ.step(a.data(), o));
  EXPECT_TRUE(o.left_clamped);
  EXPECT_FALSE(o.right_clamped);
  EXPECT_DOUBLE_EQ(o.left_wrist.translation().x(), 0.5);
  EXPECT_NEAR(o.left_wrist.translation().y(), 0.2, 1e-15);
  EXPECT_NEAR(Eigen::AngleAxisd(o.left_wrist.linear()).angle(), 0.2, 1e-12);
  EXPECT_EQ(integ.counters().left_clamps, 1);
  // Moving back inside: no clamp.
  a = {};
  a[s::kLeftWrist + 0] = -0.05;
  integ.step(a.data(), o);
  EXPECT_FALSE(o.left_clamped);
  // The right box is the mirror: y > 0 is outside for the right arm.
  a = {};
  a[s::kRightWrist + 1] = 0.3;  // right wrist frame = base frame here: y -0.2 -> 0.1
  integ.step(a.data(), o);
  EXPECT_TRUE(o.right_clamped);
  EXPECT_DOUBLE_EQ(o.right_wrist.translation().y(), 0.0);
  EXPECT_EQ(integ.counters().right_clamps, 1);
}

TEST(Integrator, HeightIntegratedWithinLimits) {
  IntegratorConfig c;
  c.height_min_m = 0.6;
  c.height_max_m = 0.8;
  ActionIntegrator integ(c);
  integ.reset(Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity(), 0.75);
  Action a{};
  a[s::kDeltaHeight] = 0.02;
  IntegratorOutput o;
  integ.step(a.data(), o);
  EXPECT_NEAR(o.height_m, 0.77, 1e-12);
  EXPECT_FALSE(o.height_clamped);
  integ.step(a.data(), o);
  integ.step(a.data(), o);
  EXPECT_DOUBLE_EQ(o.height_m, 0.8);
  EXPECT_TRUE(o.height_clamped);
  a[s::kDeltaHeight] = -0.1;
  for (int i = 0; i < 5; ++i) integ.step(a.data(), o);
  EXPECT_DOUBLE_EQ(o.height_m, 0.6);
  EXPECT_EQ(integ.counters().height_clamps, 1 + 3);  // 0.79 -> 0.8; 0.7, 0.6, then three below 0.6
}

TEST(Integrator, BinsToVelocityDefaults) {
  ActionIntegrator integ{IntegratorConfig{}};
  IntegratorOutput o;
  for (int bx = -1; bx <= 1; ++bx) {
    for (int by = -1; by <= 1; ++by) {
      for (int bw = -1; bw <= 1; ++bw) {
        Action a{};
        a[s::kLocomotion] = bx;
        a[s::kLocomotion + 1] = by;
        a[s::kLocomotion + 2] = bw;
        integ.step(a.data(), o);
        EXPECT_DOUBLE_EQ(o.vx_m_s, bx > 0 ? 0.2 : (bx < 0 ? -0.1 : 0.0));
        EXPECT_DOUBLE_EQ(o.vy_m_s, 0.2 * by);
        EXPECT_DOUBLE_EQ(o.yaw_rate_rad_s, 0.3 * bw);
      }
    }
  }
  integ.hold();
  EXPECT_EQ(integ.targets().vx_m_s, 0.0);
}

TEST(Integrator, GrippersToDex3Postures) {
  const IntegratorConfig c;
  // Ranges from /work/shared/reference/dex3_hand.md (Menagerie g1_with_hands), SDK order.
  const double lo_l[7] = {-1.0472, -0.724312, 0, -1.5708, -1.74533, -1.5708, -1.74533};
  const double hi_l[7] = {1.0472, 1.0472, 1.74533, 0, 0, 0, 0};
  const double lo_r[7] = {-1.0472, -1.0472, -1.74533, 0, 0, 0, 0};
  const double hi_r[7] = {1.0472, 0.724312, 0, 1.5708, 1.74533, 1.5708, 1.74533};
  for (int j = 0; j < 7; ++j) {
    for (const HandPosture* p : {&c.left_open_rad, &c.left_closed_rad}) {
      EXPECT_GE((*p)[j], lo_l[j]);
      EXPECT_LE((*p)[j], hi_l[j]);
    }
    for (const HandPosture* p : {&c.right_open_rad, &c.right_closed_rad}) {
      EXPECT_GE((*p)[j], lo_r[j]);
      EXPECT_LE((*p)[j], hi_r[j]);
    }
    EXPECT_EQ(c.right_closed_rad[j], j == 0 ? c.left_closed_rad[j] : -c.left_closed_rad[j]);
  }
  // Closed curls the fingers: index/middle toward the range end away from 0.
  EXPECT_LT(c.left_closed_rad[3], -0.5);
  EXPECT_GT(c.right_closed_rad[3], 0.5);

  ActionIntegrator integ(c);
  Action a{};
  a[s::kGripper] = 1.0;
  IntegratorOutput o;
  integ.step(a.data(), o);
  EXPECT_TRUE(o.left_closed);
  EXPECT_FALSE(o.right_closed);
  for (int j = 0; j < 7; ++j) {
    EXPECT_EQ(o.hand_q_rad[j], c.left_closed_rad[j]);
    EXPECT_EQ(o.hand_q_rad[7 + j], c.right_open_rad[j]);
  }
  a[s::kGripper] = 0.0;
  a[s::kGripper + 1] = 1.0;
  integ.step(a.data(), o);
  for (int j = 0; j < 7; ++j) {
    EXPECT_EQ(o.hand_q_rad[j], c.left_open_rad[j]);
    EXPECT_EQ(o.hand_q_rad[7 + j], c.right_closed_rad[j]);
  }
}

// The default postures are config/robot/g1.yaml's hand_postures (read here with yaml-cpp,
// independently of the generator), and the right hand mirrors the left.
TEST(Integrator, DefaultPosturesAreTheSpecYamls) {
  const YAML::Node y = YAML::LoadFile(std::string(EGO_SOURCE_DIR) + "/config/robot/g1.yaml");
  std::vector<std::string> order;
  for (const auto& n : y["sdk_joint_order"]) order.push_back(n.as<std::string>());
  ASSERT_EQ(order.size(), 43u);
  auto posture = [&](const char* name, int first) {
    HandPosture p{};
    const YAML::Node angles = y["hand_postures"][name];
    for (int j = 0; j < kDex3Joints; ++j) {
      const YAML::Node v = angles[order[static_cast<std::size_t>(29 + first + j)]];
      p[static_cast<std::size_t>(j)] = v ? v.as<double>() : 0.0;
    }
    return p;
  };
  const IntegratorConfig c;
  EXPECT_EQ(c.left_open_rad, posture("open", 0));
  EXPECT_EQ(c.right_open_rad, posture("open", 7));
  EXPECT_EQ(c.left_closed_rad, posture("closed", 0));
  EXPECT_EQ(c.right_closed_rad, posture("closed", 7));
  EXPECT_EQ(c.right_closed_rad, mirror_dex3(c.left_closed_rad));
  EXPECT_NE(c.left_closed_rad, c.left_open_rad);
}

// base_frame.hpp: B_R_P = Rz(yaw)^T W_R_P keeps the pelvis's pitch and roll and drops its heading.
TEST(BaseFrame, PitchedPelvis) {
  using Eigen::AngleAxisd;
  using Eigen::Vector3d;
  const Eigen::Matrix3d tilt =
      (AngleAxisd(0.2, Vector3d::UnitY()) * AngleAxisd(-0.1, Vector3d::UnitX())).toRotationMatrix();
  for (double yaw : {0.0, 0.7, -2.9, 3.1}) {
    const Eigen::Quaterniond W_q_P(AngleAxisd(yaw, Vector3d::UnitZ()) * AngleAxisd(0.2, Vector3d::UnitY()) *
                                   AngleAxisd(-0.1, Vector3d::UnitX()));
    EXPECT_LT((base_frame::base_R_pelvis(W_q_P) - tilt).cwiseAbs().maxCoeff(), 1e-12) << yaw;
  }
  EXPECT_TRUE(base_frame::base_R_pelvis(Eigen::Quaterniond(AngleAxisd(1.0, Vector3d::UnitZ())))
                  .isApprox(Eigen::Matrix3d::Identity(), 1e-12));
  EXPECT_TRUE(base_frame::base_R_pelvis(Eigen::Quaterniond(0, 0, 0, 0)).isIdentity());
  Eigen::Isometry3d P_T = Eigen::Isometry3d::Identity();
  P_T.translate(Vector3d(0.3, 0.2, 0.1));
  P_T.rotate(AngleAxisd(0.5, Vector3d(1, 2, 3).normalized()));
  const Eigen::Isometry3d B_T = base_frame::pelvis_to_base(P_T, tilt);
  EXPECT_TRUE(B_T.translation().isApprox(tilt * P_T.translation(), 1e-12));
  EXPECT_TRUE(base_frame::base_to_pelvis(B_T, tilt).matrix().isApprox(P_T.matrix(), 1e-12));
}

TEST(Integrator, ResetReanchorsAndBadInputIsRefused) {
  ActionIntegrator integ{IntegratorConfig{}};
  std::mt19937_64 rng(9);
  const Eigen::Isometry3d L = random_pose(rng, {0.3, 0.2, 0.1}, 0.02), R = random_pose(rng, {0.3, -0.2, 0.1}, 0.02);
  ASSERT_TRUE(integ.reset(L, R, 0.7));
  EXPECT_LT(pose_error(integ.targets().left_wrist, L), 1e-15);
  Action a{};
  a[s::kLeftWrist] = 0.01;
  a[s::kLocomotion] = 1;
  a[s::kGripper] = 1;
  IntegratorOutput o;
  integ.step(a.data(), o);
  // a NaN action: refused, targets kept, velocity zeroed, counted
  Action bad = a;
  bad[4] = std::numeric_limits<double>::quiet_NaN();
  const Eigen::Isometry3d before = integ.targets().left_wrist;
  EXPECT_FALSE(integ.step(bad.data(), o));
  EXPECT_LT(pose_error(o.left_wrist, before), 1e-15);
  EXPECT_EQ(o.vx_m_s, 0.0);
  EXPECT_EQ(integ.counters().nonfinite_actions, 1);
  // reset with a NaN pose: refused
  Eigen::Isometry3d nanpose = L;
  nanpose.translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(integ.reset(nanpose, R, 0.7));
  // reset re-anchors and opens the hands (unless asked to keep them)
  ASSERT_TRUE(integ.reset(R, L, 0.65, /*keep_grippers=*/true));
  EXPECT_TRUE(integ.targets().left_closed);
  ASSERT_TRUE(integ.reset(R, L, 0.65));
  EXPECT_FALSE(integ.targets().left_closed);
  EXPECT_LT(pose_error(integ.targets().left_wrist, R), 1e-15);
  EXPECT_EQ(integ.targets().height_m, 0.65);
}

TEST(Integrator, ConfigValidation) {
  auto bad = [](auto mutate, const char* field) {
    IntegratorConfig c;
    mutate(c);
    try {
      ActionIntegrator i(c);
      ADD_FAILURE() << "accepted bad " << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  bad([](IntegratorConfig& c) { c.left_workspace.min_m.x() = 1.0; }, "left_workspace");
  bad([](IntegratorConfig& c) { c.height_min_m = 0.9; }, "height_min_m");
  bad([](IntegratorConfig& c) { c.vx_backward_m_s = -0.1; }, "vx_backward_m_s");
  bad([](IntegratorConfig& c) { c.right_closed_rad[2] = std::nan(""); }, "right_closed_rad");
  bad([](IntegratorConfig& c) { c.gripper_threshold = 1.0; }, "gripper_threshold");
}

TEST(Integrator, NoAllocationPerStep) {
  ActionIntegrator integ{IntegratorConfig{}};
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-0.01, 0.01);
  IntegratorOutput o;
  const long before = g_allocations.load();
  integ.reset(Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity(), 0.7);
  for (int t = 0; t < 10000; ++t) {
    Action a{};
    for (int i = 0; i < 12; ++i) a[i] = u(rng);
    std::array<float, s::kActionDim> f{};
    for (int i = 0; i < s::kActionDim; ++i) f[i] = static_cast<float>(a[i]);
    if (t % 2) {
      integ.step(a.data(), o);
    } else {
      integ.step(f.data(), o);
    }
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
}
