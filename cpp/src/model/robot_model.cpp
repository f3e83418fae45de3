// URDF (urdfdom) -> KDL chains + compact chains + limits. Written here instead of using
// kdl_parser, which on Debian depends on ROS (see FIELD_NOTES).

#include "egohumanoid/robot_model.hpp"

#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

#include <urdf_parser/urdf_parser.h>

namespace egohumanoid {
namespace {

using Kind = ModelError::Kind;

[[noreturn]] void model_error(const std::string& origin, const std::string& msg) {
  throw ModelError(Kind::kModel, origin + ": " + msg);
}

Eigen::Isometry3d to_eigen(const urdf::Pose& pose) {
  double x, y, z, w;
  pose.rotation.getQuaternion(x, y, z, w);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z);
  return T;
}

KDL::Frame to_kdl(const Eigen::Isometry3d& T) {
  const Eigen::Matrix3d& R = T.linear();
  return KDL::Frame(KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)),
                    KDL::Vector(T.translation().x(), T.translation().y(), T.translation().z()));
}

bool is_rotational(int type) { return type == urdf::Joint::REVOLUTE || type == urdf::Joint::CONTINUOUS; }

// Joints from base_link down to tip_link, in chain order.
std::vector<urdf::JointConstSharedPtr> joints_between(const urdf::ModelInterface& m, const std::string& base,
                                                      const std::string& tip, const std::string& origin) {
  if (!m.getLink(base)) model_error(origin, "link '" + base + "' not found (the chains start at the pelvis)");
  urdf::LinkConstSharedPtr link = m.getLink(tip);
  if (!link) model_error(origin, "link '" + tip + "' not found (required end frame)");
  std::vector<urdf::JointConstSharedPtr> rev;
  while (link->name != base) {
    if (!link->parent_joint) model_error(origin, "link '" + tip + "' is not below link '" + base + "'");
    rev.push_back(link->parent_joint);
    link = m.getLink(link->parent_joint->parent_link_name);
    if (!link) model_error(origin, "broken parent link of joint '" + rev.back()->name + "'");
  }
  return {rev.rbegin(), rev.rend()};
}

struct BuiltChain {
  KDL::Chain kdl;
  SerialChain compact;
  std::vector<int> sdk_indices;  // per movable joint
};

BuiltChain build_chain(const urdf::ModelInterface& m, const std::string& tip, const std::string& origin) {
  BuiltChain out;
  for (const auto& j : joints_between(m, kBaseLink, tip, origin)) {
    const Eigen::Isometry3d F = to_eigen(j->parent_to_joint_origin_transform);
    const KDL::Frame Fk = to_kdl(F);
    if (j->type == urdf::Joint::FIXED) {
      out.kdl.addSegment(KDL::Segment(j->child_link_name, KDL::Joint(j->name, KDL::Joint::Fixed), Fk));
      out.compact.add_fixed(F);
    } else if (is_rotational(j->type)) {
      const Eigen::Vector3d axis(j->axis.x, j->axis.y, j->axis.z);
      if (!(axis.norm() > 1e-9)) model_error(origin, "joint '" + j->name + "' has a zero axis");
      const Eigen::Vector3d a = axis.normalized();
      const KDL::Vector axis_parent = Fk.M * KDL::Vector(a.x(), a.y(), a.z());
      out.kdl.addSegment(
          KDL::Segment(j->child_link_name, KDL::Joint(j->name, Fk.p, axis_parent, KDL::Joint::RotAxis), Fk));
      out.compact.add_joint(F, a);
      const int idx = body_joint_index(j->name);
      if (idx < 0) {
        model_error(origin, "movable joint '" + j->name + "' on the chain to '" + tip +
                                "' is not one of the 29 body joints (Unitree names expected)");
      }
      out.sdk_indices.push_back(idx);
    } else {
      model_error(origin, "joint '" + j->name + "' on the chain to '" + tip +
                              "' has an unsupported type (only revolute, continuous and fixed)");
    }
  }
  return out;
}

JointLimits read_limits(const urdf::ModelInterface& m, std::string_view name, const std::string& origin) {
  const std::string n(name);
  const urdf::JointConstSharedPtr j = m.getJoint(n);
  if (!j) model_error(origin, "joint '" + n + "' not found");
  if (j->type != urdf::Joint::REVOLUTE) model_error(origin, "joint '" + n + "' must be revolute with limits");
  if (!j->limits) model_error(origin, "joint '" + n + "' has no <limit>");
  const urdf::JointLimits& l = *j->limits;
  JointLimits out{l.lower, l.upper, l.velocity, l.effort};
  if (!(std::isfinite(out.lower_rad) && std::isfinite(out.upper_rad) && out.lower_rad < out.upper_rad)) {
    model_error(origin, "joint '" + n + "' needs finite limits with lower < upper");
  }
  if (!(out.velocity_rad_s > 0) || !(out.effort_nm > 0)) {
    model_error(origin, "joint '" + n + "' needs positive velocity and effort limits");
  }
  return out;
}

}  // namespace

int body_joint_index(std::string_view name) {
  for (int i = 0; i < kNumBodyJoints; ++i) {
    if (kBodyJointNames[static_cast<std::size_t>(i)] == name) return i;
  }
  return -1;
}

RobotModel RobotModel::from_urdf_file(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw ModelError(Kind::kFile, "cannot open URDF file '" + path + "'");
  std::ostringstream ss;
  ss << f.rdbuf();
  return from_urdf_string(ss.str(), path);
}

RobotModel RobotModel::from_urdf_string(const std::string& xml, const std::string& origin) {
  const urdf::ModelInterfaceSharedPtr m = urdf::parseURDF(xml);
  if (!m) {
    throw ModelError(Kind::kFile, origin + ": not a valid URDF (urdfdom could not parse it; its message is on stderr)");
  }
  RobotModel model;
  model.origin_ = origin;
  for (int i = 0; i < kNumBodyJoints; ++i) {
    model.body_limits_[static_cast<std::size_t>(i)] =
        read_limits(*m, kBodyJointNames[static_cast<std::size_t>(i)], origin);
  }
  int hands_found = 0;
  for (const auto& n : kHandJointNames) hands_found += m->getJoint(std::string(n)) ? 1 : 0;
  if (hands_found != 0 && hands_found != kNumHandJoints) {
    model_error(origin, "has " + std::to_string(hands_found) + " of the 14 Dex3 hand joints: all or none");
  }
  model.has_hands_ = hands_found == kNumHandJoints;
  if (model.has_hands_) {
    for (int i = 0; i < kNumHandJoints; ++i) {
      model.hand_limits_[static_cast<std::size_t>(i)] =
          read_limits(*m, kHandJointNames[static_cast<std::size_t>(i)], origin);
    }
  }
  const char* tips[2] = {kLeftEeLink, kRightEeLink};
  for (int s = 0; s < 2; ++s) {
    BuiltChain c = build_chain(*m, tips[s], origin);
    const int arm0 = arm_first_index(static_cast<Side>(s));
    bool ok = static_cast<int>(c.sdk_indices.size()) == kArmChainJoints;
    for (int k = 0; ok && k < kArmChainJoints; ++k) {
      const int want = k < kNumWaistJoints ? spec::kWaistFirst + k : arm0 + (k - kNumWaistJoints);
      ok = c.sdk_indices[static_cast<std::size_t>(k)] == want;
    }
    if (!ok) {
      std::string got;
      for (int idx : c.sdk_indices)
        got += std::string(got.empty() ? "" : ", ") + std::string(kBodyJointNames[static_cast<std::size_t>(idx)]);
      model_error(origin, std::string("the chain pelvis -> ") + tips[s] +
                              " must pass the 3 waist joints then the 7 arm joints in SDK order; it has: " + got);
    }
    model.arm_kdl_[static_cast<std::size_t>(s)] = std::move(c.kdl);
    model.arm_chain_[static_cast<std::size_t>(s)] = c.compact;
    for (int k = 0; k < kArmChainJoints; ++k) {
      model.arm_idx_[static_cast<std::size_t>(s)][static_cast<std::size_t>(k)] =
          c.sdk_indices[static_cast<std::size_t>(k)];
    }
  }
  BuiltChain h = build_chain(*m, kHeadCameraLink, origin);
  model.head_kdl_ = std::move(h.kdl);
  model.head_chain_ = h.compact;
  for (std::size_t k = 0; k < h.sdk_indices.size(); ++k) model.head_idx_[k] = h.sdk_indices[k];
  return model;
}

namespace {
// KDL FK: product of the segments' poses (what ChainFkSolverPos_recursive does), reading each
// movable joint's position from the 29-vector through the chain's SDK index table.
template <class Idx>
Eigen::Isometry3d kdl_fk(const KDL::Chain& chain, const Idx& idx, const BodyQ& q) {
  KDL::Frame f = KDL::Frame::Identity();
  std::size_t k = 0;
  for (unsigned int i = 0; i < chain.getNrOfSegments(); ++i) {
    const KDL::Segment& seg = chain.getSegment(i);
    const double qi = seg.getJoint().getType() == KDL::Joint::Fixed ? 0.0 : q(idx[k++]);
    f = f * seg.pose(qi);
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = f.M(r, c);
    T.translation()(r) = f.p(r);
  }
  return T;
}
}  // namespace

Eigen::Isometry3d RobotModel::ee_pose(Side side, const BodyQ& q) const {
  return kdl_fk(arm_kdl_chain(side), arm_chain_indices(side), q);
}

Eigen::Isometry3d RobotModel::head_camera_pose(const BodyQ& q) const { return kdl_fk(head_kdl_, head_idx_, q); }

FkResult RobotModel::fk(const BodyQ& q) const {
  FkResult r;
  r.left_ee = ee_pose(Side::kLeft, q);
  r.right_ee = ee_pose(Side::kRight, q);
  r.head_camera = head_camera_pose(q);
  return r;
}

const JointLimits& RobotModel::body_limits(int i) const {
  if (i < 0 || i >= kNumBodyJoints)
    throw std::out_of_range("body joint index " + std::to_string(i) + " not in [0, 29)");
  return body_limits_[static_cast<std::size_t>(i)];
}

const JointLimits& RobotModel::hand_limits(int i) const {
  if (i < 0 || i >= kNumHandJoints)
    throw std::out_of_range("hand joint index " + std::to_string(i) + " not in [0, 14)");
  if (!has_hands_) throw ModelError(Kind::kModel, origin_ + ": the model has no Dex3 hand joints");
  return hand_limits_[static_cast<std::size_t>(i)];
}

}  // namespace egohumanoid
