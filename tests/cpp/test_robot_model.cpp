// RobotModel: URDF loading (the project's G1 and small synthetic URDFs written here), the SDK name
// tables against config/robot/g1.yaml, limits, and KDL FK against the compact chains.

#include <gtest/gtest.h>

#include "ci_require.hpp"

#include <filesystem>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "egohumanoid/robot_model.hpp"

using namespace egohumanoid;

namespace {

const std::string kG1Urdf = std::string(EGO_SOURCE_DIR) + "/models/g1/g1_29dof_dex3.urdf";
const std::string kG1Yaml = std::string(EGO_SOURCE_DIR) + "/config/robot/g1.yaml";

// A minimal URDF with every link and joint the model requires: pelvis, legs, waist, arms, EE links
// and a head camera; `with_hands` adds the 14 Dex3 joints under the wrists.
struct SyntheticUrdf {
  std::string joints_xml;
  std::string links_xml;
  void link(const std::string& n) { links_xml += "<link name=\"" + n + "\"/>\n"; }
  void joint(const std::string& name, const std::string& parent, const std::string& child, const std::string& xyz,
             const std::string& axis, const std::string& type = "revolute",
             const std::string& limit = "<limit lower=\"-1\" upper=\"1.5\" effort=\"20\" velocity=\"10\"/>") {
    link(child);
    joints_xml += "<joint name=\"" + name + "\" type=\"" + type + "\"><parent link=\"" + parent + "\"/><child link=\"" +
                  child + "\"/><origin xyz=\"" + xyz + "\" rpy=\"0.1 -0.2 0.3\"/>";
    if (type != "fixed") joints_xml += "<axis xyz=\"" + axis + "\"/>" + limit;
    joints_xml += "</joint>\n";
  }
  std::string str() const { return "<robot name=\"synthetic\">\n" + links_xml + joints_xml + "</robot>\n"; }
};

SyntheticUrdf synthetic(bool with_hands = false) {
  SyntheticUrdf u;
  u.link("pelvis");
  const char* axes[3] = {"0 1 0", "1 0 0", "0 0 1"};
  for (const std::string s : {"left", "right"}) {
    std::string parent = "pelvis";
    const char* leg[6] = {"hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll"};
    for (int i = 0; i < 6; ++i) {
      const std::string l = s + "_" + leg[i] + "_link";
      u.joint(s + "_" + leg[i] + "_joint", parent, l, "0 0.05 -0.1", axes[i % 3]);
      parent = l;
    }
  }
  u.joint("waist_yaw_joint", "pelvis", "waist_yaw_link", "0 0 0", "0 0 1");
  u.joint("waist_roll_joint", "waist_yaw_link", "waist_roll_link", "0 0 0.03", "1 0 0");
  u.joint("waist_pitch_joint", "waist_roll_link", "torso_link", "0 0 0.02", "0 1 0");
  for (const std::string s : {"left", "right"}) {
    const char* arm[7] = {"shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow",
                          "wrist_roll",     "wrist_pitch",   "wrist_yaw"};
    std::string parent = "torso_link";
    for (int i = 0; i < 7; ++i) {
      const std::string l = s + "_" + arm[i] + "_link";
      u.joint(s + "_" + arm[i] + "_joint", parent, l, i == 0 ? "0 0.1 0.25" : "0.03 0.01 -0.08", axes[i % 3]);
      parent = l;
    }
    u.joint(s + "_ee_joint", parent, s + "_ee_link", "0.1 0 0", "", "fixed");
    if (with_hands) {
      for (const char* h : {"thumb_0", "thumb_1", "thumb_2", "index_0", "index_1", "middle_0", "middle_1"}) {
        u.joint(s + "_hand_" + h + "_joint", parent, s + "_hand_" + h + "_link", "0.05 0 0", "0 0 1");
      }
    }
  }
  u.joint("head_joint", "torso_link", "head_link", "0 0 0.4", "", "fixed");
  u.joint("head_camera_joint", "head_link", "head_camera_link", "0.08 0 0.0", "", "fixed");
  return u;
}

std::string replace_once(std::string s, const std::string& from, const std::string& to) {
  const auto pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) s.replace(pos, from.size(), to);
  return s;
}

ModelError::Kind load_error_kind(const std::string& xml, std::string* msg) {
  try {
    (void)RobotModel::from_urdf_string(xml, "test.urdf");
  } catch (const ModelError& e) {
    *msg = e.what();
    return e.kind();
  }
  *msg = "no error";
  return static_cast<ModelError::Kind>(-1);
}

BodyQ random_q(const RobotModel& m, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  BodyQ q;
  for (int i = 0; i < kNumBodyJoints; ++i)
    q(i) = m.body_limits(i).lower_rad + u(rng) * (m.body_limits(i).upper_rad - m.body_limits(i).lower_rad);
  return q;
}

double pose_diff(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.matrix() - b.matrix()).cwiseAbs().maxCoeff();
}

template <class Idx>
Eigen::Isometry3d compact_fk(const SerialChain& c, const Idx& idx, const BodyQ& q) {
  double qc[SerialChain::kMaxJoints];
  for (int i = 0; i < c.num_joints(); ++i) qc[i] = q(idx[static_cast<std::size_t>(i)]);
  return c.pose(qc);
}

}  // namespace

// The tables are generated from config/robot/g1.yaml; read the YAML here (independently of the
// generator) and compare the whole ordered lists and the group ranges.
TEST(JointNames, TablesEqualTheSpecYaml) {
  const YAML::Node spec_yaml = YAML::LoadFile(kG1Yaml);
  std::vector<std::string> order;
  for (const auto& n : spec_yaml["sdk_joint_order"]) order.push_back(n.as<std::string>());
  ASSERT_EQ(order.size(), static_cast<std::size_t>(kNumBodyJoints + kNumHandJoints));
  std::vector<std::string> table;
  for (const auto& n : kBodyJointNames) table.emplace_back(n);
  for (const auto& n : kHandJointNames) table.emplace_back(n);
  EXPECT_EQ(table, order);
  for (int i = 0; i < kNumBodyJoints; ++i) EXPECT_EQ(body_joint_index(order[static_cast<std::size_t>(i)]), i);
  for (int i = kNumBodyJoints; i < kNumBodyJoints + kNumHandJoints; ++i) {
    EXPECT_EQ(body_joint_index(order[static_cast<std::size_t>(i)]), -1) << "hand joints are not body joints";
  }
  EXPECT_EQ(body_joint_index("no_such_joint"), -1);
  // The spec's groups, [start, stop) in sdk_joint_order, are the C++ index constants.
  const YAML::Node g = spec_yaml["joint_groups"];
  auto range = [&](const char* name) { return std::pair{g[name][0].as<int>(), g[name][1].as<int>()}; };
  EXPECT_EQ(range("waist"), std::pair(spec::kWaistFirst, spec::kWaistFirst + kNumWaistJoints));
  EXPECT_EQ(range("left_arm"), std::pair(spec::kLeftArmFirst, spec::kLeftArmFirst + spec::kArmDof));
  EXPECT_EQ(range("right_arm"), std::pair(spec::kRightArmFirst, spec::kRightArmFirst + spec::kArmDof));
  EXPECT_EQ(range("left_hand"), std::pair(kNumBodyJoints, kNumBodyJoints + g1::kHandJointsPerSide));
  EXPECT_EQ(range("right_hand").second, kNumBodyJoints + kNumHandJoints);
}

TEST(RobotModelSynthetic, LoadsChainsAndLimits) {
  const RobotModel m = RobotModel::from_urdf_string(synthetic().str());
  EXPECT_FALSE(m.has_hand_joints());
  EXPECT_THROW((void)m.hand_limits(0), ModelError);
  EXPECT_THROW((void)m.body_limits(29), std::out_of_range);
  for (int s = 0; s < 2; ++s) {
    const auto& idx = m.arm_chain_indices(static_cast<Side>(s));
    for (int k = 0; k < kArmChainJoints; ++k) {
      EXPECT_EQ(idx[static_cast<std::size_t>(k)], k < 3 ? 12 + k : arm_first_index(static_cast<Side>(s)) + k - 3);
    }
    EXPECT_EQ(m.arm_kdl_chain(static_cast<Side>(s)).getNrOfJoints(), 10u);
  }
  EXPECT_EQ(m.head_chain_num_joints(), 3);
  EXPECT_DOUBLE_EQ(m.body_limits(0).lower_rad, -1.0);
  EXPECT_DOUBLE_EQ(m.body_limits(0).upper_rad, 1.5);
  EXPECT_DOUBLE_EQ(m.body_limits(0).velocity_rad_s, 10.0);
  EXPECT_DOUBLE_EQ(m.body_limits(0).effort_nm, 20.0);
  const RobotModel mh = RobotModel::from_urdf_string(synthetic(true).str());
  EXPECT_TRUE(mh.has_hand_joints());
  EXPECT_DOUBLE_EQ(mh.hand_limits(13).upper_rad, 1.5);
}

TEST(RobotModelSynthetic, KdlFkEqualsCompactChainAndHandComputation) {
  const RobotModel m = RobotModel::from_urdf_string(synthetic().str());
  std::mt19937_64 rng(7);
  for (int t = 0; t < 200; ++t) {
    const BodyQ q = random_q(m, rng);
    for (int s = 0; s < 2; ++s) {
      const Side side = static_cast<Side>(s);
      EXPECT_LT(pose_diff(m.ee_pose(side, q), compact_fk(m.arm_chain(side), m.arm_chain_indices(side), q)), 1e-12);
    }
  }
  // At q = 0 the head camera is the product of its fixed origins: check one by hand.
  const BodyQ zero = BodyQ::Zero();
  const Eigen::Isometry3d head = m.head_camera_pose(zero);
  auto origin = [](double x, double y, double z) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translate(Eigen::Vector3d(x, y, z));
    // URDF rpy = (0.1, -0.2, 0.3): R = Rz(yaw) Ry(pitch) Rx(roll).
    T.rotate(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()) *
             Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()));
    return T;
  };
  const Eigen::Isometry3d expect =
      origin(0, 0, 0) * origin(0, 0, 0.03) * origin(0, 0, 0.02) * origin(0, 0, 0.4) * origin(0.08, 0, 0);
  EXPECT_LT(pose_diff(head, expect), 1e-12);
}

TEST(RobotModelErrors, FileProblemsAreKindFile) {
  std::string msg;
  EXPECT_THROW(RobotModel::from_urdf_file("/nonexistent/robot.urdf"), ModelError);
  try {
    (void)RobotModel::from_urdf_file("/nonexistent/robot.urdf");
  } catch (const ModelError& e) {
    EXPECT_EQ(e.kind(), ModelError::Kind::kFile);
    EXPECT_NE(std::string(e.what()).find("/nonexistent/robot.urdf"), std::string::npos);
  }
  EXPECT_EQ(load_error_kind("<robot name='x'><link name='a'>", &msg), ModelError::Kind::kFile) << msg;
  EXPECT_EQ(load_error_kind("not xml at all", &msg), ModelError::Kind::kFile) << msg;
}

TEST(RobotModelErrors, MissingPartsAreKindModelWithAClearMessage) {
  const std::string good = synthetic().str();
  std::string msg;
  // No left EE link.
  std::string xml = replace_once(good, "<link name=\"left_ee_link\"/>", "");
  xml = replace_once(xml, "<child link=\"left_ee_link\"/>", "<child link=\"left_ee_lnk\"/>");
  xml = replace_once(xml, "</robot>", "<link name=\"left_ee_lnk\"/></robot>");
  EXPECT_EQ(load_error_kind(xml, &msg), ModelError::Kind::kModel) << msg;
  EXPECT_NE(msg.find("left_ee_link"), std::string::npos) << msg;
  // A body joint without limits (continuous).
  xml = replace_once(good, "name=\"left_elbow_joint\" type=\"revolute\"",
                     "name=\"left_elbow_joint\" type=\"continuous\"");
  EXPECT_EQ(load_error_kind(xml, &msg), ModelError::Kind::kModel) << msg;
  EXPECT_NE(msg.find("left_elbow_joint"), std::string::npos) << msg;
  // A renamed body joint.
  xml = replace_once(good, "name=\"waist_roll_joint\"", "name=\"torso_roll_joint\"");
  EXPECT_EQ(load_error_kind(xml, &msg), ModelError::Kind::kModel) << msg;
  EXPECT_NE(msg.find("waist_roll_joint"), std::string::npos) << msg;
  // A prismatic joint on an arm chain.
  xml = replace_once(good, "name=\"right_elbow_joint\" type=\"revolute\"",
                     "name=\"right_elbow_joint\" type=\"prismatic\"");
  EXPECT_EQ(load_error_kind(xml, &msg), ModelError::Kind::kModel) << msg;
  // Only some hand joints.
  SyntheticUrdf u = synthetic();
  u.joint("left_hand_thumb_0_joint", "left_wrist_yaw_link", "left_hand_thumb_0_link", "0.05 0 0", "0 0 1");
  EXPECT_EQ(load_error_kind(u.str(), &msg), ModelError::Kind::kModel) << msg;
  EXPECT_NE(msg.find("hand"), std::string::npos) << msg;
  // Lower >= upper.
  xml = replace_once(good, "<limit lower=\"-1\" upper=\"1.5\"", "<limit lower=\"2\" upper=\"1.5\"");
  EXPECT_EQ(load_error_kind(xml, &msg), ModelError::Kind::kModel) << msg;
}

class G1Model : public ::testing::Test {
 protected:
  void SetUp() override {
    EGO_REQUIRE_OR_SKIP(std::filesystem::exists(kG1Urdf),
                        kG1Urdf << " missing: generate it (egohumanoid model generate)");
  }
};

TEST_F(G1Model, LoadsWithHandsAndSaneLimits) {
  const RobotModel m = RobotModel::from_urdf_file(kG1Urdf);
  EXPECT_TRUE(m.has_hand_joints());
  for (int i = 0; i < kNumBodyJoints; ++i) {
    const JointLimits& l = m.body_limits(i);
    EXPECT_LT(l.lower_rad, l.upper_rad) << kBodyJointNames[static_cast<std::size_t>(i)];
    EXPECT_GT(l.velocity_rad_s, 0) << kBodyJointNames[static_cast<std::size_t>(i)];
    EXPECT_GT(l.effort_nm, 0) << kBodyJointNames[static_cast<std::size_t>(i)];
  }
  // Unitree's reference: elbow range [-1.0472, 2.0944].
  EXPECT_NEAR(m.body_limits(18).lower_rad, -1.0472, 1e-3);
  EXPECT_NEAR(m.body_limits(18).upper_rad, 2.0944, 1e-3);
}

TEST_F(G1Model, KdlFkEqualsCompactChainsAndIsPlausible) {
  const RobotModel m = RobotModel::from_urdf_file(kG1Urdf);
  std::mt19937_64 rng(11);
  for (int t = 0; t < 1000; ++t) {
    const BodyQ q = random_q(m, rng);
    const FkResult r = m.fk(q);
    EXPECT_LT(pose_diff(r.left_ee, compact_fk(m.arm_chain(Side::kLeft), m.arm_chain_indices(Side::kLeft), q)), 1e-12);
    EXPECT_LT(pose_diff(r.right_ee, compact_fk(m.arm_chain(Side::kRight), m.arm_chain_indices(Side::kRight), q)),
              1e-12);
    double qh[SerialChain::kMaxJoints];
    for (int i = 0; i < m.head_chain_num_joints(); ++i) qh[i] = q(m.head_chain_index(i));
    EXPECT_LT(pose_diff(r.head_camera, m.head_chain().pose(qh)), 1e-12);
    // The hands stay within an arm's reach of the pelvis.
    EXPECT_LT(r.left_ee.translation().norm(), 1.0);
    EXPECT_LT(r.right_ee.translation().norm(), 1.0);
  }
  // At q = 0 the left hand is on the left (+y), the right on the right; the camera is above the pelvis.
  const FkResult z = m.fk(BodyQ::Zero());
  EXPECT_GT(z.left_ee.translation().y(), 0.1);
  EXPECT_LT(z.right_ee.translation().y(), -0.1);
  EXPECT_GT(z.head_camera.translation().z(), 0.3);
}

TEST_F(G1Model, CopiesAreIndependent) {
  const RobotModel a = RobotModel::from_urdf_file(kG1Urdf);
  const RobotModel b = a;  // NOLINT: a copy on purpose (one per thread)
  std::mt19937_64 rng(3);
  const BodyQ q = random_q(a, rng);
  EXPECT_EQ(pose_diff(a.ee_pose(Side::kLeft, q), b.ee_pose(Side::kLeft, q)), 0.0);
}
