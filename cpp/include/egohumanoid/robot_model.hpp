#pragma once
// The G1 robot model for the controller: URDF (urdfdom) -> KDL chains from the pelvis to both
// end-effector frames and the head camera, joint limits, and the joint name table mapping chain
// joints to Unitree SDK indices.
//
// Frames: every pose is in the pelvis (base) frame: origin at the pelvis, x forward, y left, z up.
// Joint vectors are in Unitree SDK order: 29 body joints (kBodyJointNames), hands 14 (kHandJointNames).
//
// Thread-safety: a RobotModel is immutable after loading, but fk() runs KDL's Segment::pose, and
// KDL::Joint caches its last pose in a `mutable` member: do not call fk() on ONE RobotModel from
// two threads at once (copy the model per thread instead; copies are independent). The compact
// chains (arm_chain(), head_chain()) and everything else are safe to read concurrently.
// Allocation: loading allocates; fk() and the accessors do not.

#include <array>
#include <stdexcept>
#include <string>
#include <string_view>

#include <Eigen/Geometry>
#include <kdl/chain.hpp>

#include "egohumanoid/action_spec.hpp"
#include "egohumanoid/generated/g1_tables.hpp"
#include "egohumanoid/robot_model_chain.hpp"

namespace egohumanoid {

enum class Side : int { kLeft = 0, kRight = 1 };

inline constexpr int kNumBodyJoints = spec::kNumBodyJoints;  // 29
inline constexpr int kNumHandJoints = spec::kNumHandJoints;  // 14
inline constexpr int kNumWaistJoints = 3;
inline constexpr int kArmChainJoints = kNumWaistJoints + spec::kArmDof;  // waist 3 + arm 7

// Unitree's URDF joint names in SDK order (index = SDK motor index) and the Dex3 hand joints, left 7
// then right 7, each in Dex3 SDK order: generated from config/robot/g1.yaml.
inline constexpr const auto& kBodyJointNames = g1::kBodyJointNames;
inline constexpr const auto& kHandJointNames = g1::kHandJointNames;

inline constexpr const char* kBaseLink = "pelvis";
inline constexpr const char* kLeftEeLink = "left_ee_link";
inline constexpr const char* kRightEeLink = "right_ee_link";
inline constexpr const char* kHeadCameraLink = "head_camera_link";

// SDK index of a body joint name, or -1.
int body_joint_index(std::string_view name);
// First SDK index of a side's 7 arm joints (15 left, 22 right).
constexpr int arm_first_index(Side s) { return s == Side::kLeft ? spec::kLeftArmFirst : spec::kRightArmFirst; }

struct JointLimits {
  double lower_rad = 0;       // [rad]
  double upper_rad = 0;       // [rad]
  double velocity_rad_s = 0;  // [rad/s]
  double effort_nm = 0;       // [N m]
};

// Thrown by RobotModel loading. kind() says whether the file was unreadable/unparsable or the
// model lacks something the controller needs (a link, a joint, a limit).
class ModelError : public std::runtime_error {
 public:
  enum class Kind { kFile, kModel };
  ModelError(Kind kind, const std::string& msg) : std::runtime_error(msg), kind_(kind) {}
  Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

using BodyQ = Eigen::Matrix<double, kNumBodyJoints, 1>;  // [rad], SDK order

// Poses in the pelvis frame.
struct FkResult {
  Eigen::Isometry3d left_ee = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d right_ee = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d head_camera = Eigen::Isometry3d::Identity();
};

class RobotModel {
 public:
  // Loads a URDF. Requires links pelvis, left_ee_link, right_ee_link, head_camera_link; the 29 body
  // joints revolute with limits; each arm chain = the 3 waist joints then that arm's 7 joints in
  // SDK order. Hand joints are optional (has_hand_joints()). Throws ModelError saying what is wrong.
  static RobotModel from_urdf_file(const std::string& path);
  static RobotModel from_urdf_string(const std::string& xml, const std::string& origin = "<string>");

  // KDL forward kinematics of both end-effectors and the head camera, pelvis frame. No allocation;
  // see the thread-safety note at the top.
  FkResult fk(const BodyQ& q) const;
  Eigen::Isometry3d ee_pose(Side side, const BodyQ& q) const;
  Eigen::Isometry3d head_camera_pose(const BodyQ& q) const;

  // KDL chains (pelvis -> ee: waist 3 + arm 7 joints; pelvis -> head camera).
  const KDL::Chain& arm_kdl_chain(Side side) const { return arm_kdl_[static_cast<int>(side)]; }
  const KDL::Chain& head_kdl_chain() const { return head_kdl_; }
  // The same chains in compact form (thread-safe FK, used by IK).
  const SerialChain& arm_chain(Side side) const { return arm_chain_[static_cast<int>(side)]; }
  const SerialChain& head_chain() const { return head_chain_; }
  // SDK index of each movable joint of a chain, in chain order.
  const std::array<int, kArmChainJoints>& arm_chain_indices(Side side) const {
    return arm_idx_[static_cast<int>(side)];
  }
  int head_chain_num_joints() const { return head_chain_.num_joints(); }
  int head_chain_index(int i) const { return head_idx_[static_cast<std::size_t>(i)]; }

  // Limits from the URDF. body_limits: SDK index 0..28; hand_limits: 0..13 (throws
  // std::out_of_range for a bad index, ModelError when the URDF has no hand joints).
  const JointLimits& body_limits(int sdk_index) const;
  bool has_hand_joints() const { return has_hands_; }
  const JointLimits& hand_limits(int hand_index) const;

  const std::string& origin() const { return origin_; }

 private:
  RobotModel() = default;

  std::array<KDL::Chain, 2> arm_kdl_;
  KDL::Chain head_kdl_;
  std::array<SerialChain, 2> arm_chain_;
  SerialChain head_chain_;
  std::array<std::array<int, kArmChainJoints>, 2> arm_idx_{};
  std::array<int, SerialChain::kMaxJoints> head_idx_{};
  std::array<JointLimits, kNumBodyJoints> body_limits_{};
  std::array<JointLimits, kNumHandJoints> hand_limits_{};
  bool has_hands_ = false;
  std::string origin_;
};

}  // namespace egohumanoid
