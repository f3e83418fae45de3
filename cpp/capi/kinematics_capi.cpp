// C ABI shim for the robot model, FK and arm IK (see ego_kinematics.h).

#include <cmath>
#include <string>
#include <tuple>
#include <utility>

#include "capi_util.hpp"
#include "ego_kinematics.h"
#include "egohumanoid/ik.hpp"
#include "egohumanoid/robot_model.hpp"
#include "egohumanoid/se3.hpp"

using namespace egohumanoid;

struct ego_robot_model {
  RobotModel model;
  ArmIk ik[2];
  explicit ego_robot_model(RobotModel m)
      : model(std::move(m)), ik{ArmIk(model, Side::kLeft), ArmIk(model, Side::kRight)} {}
};

namespace {

bool all_finite(const double* v, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

// The fields ego_ik_config mirrors, listed once for both directions (same names; the C struct's
// int32_t / uint64_t are IkConfig's int / uint64_t). closest_from_seed (bool vs int32) is converted
// on its own.
constexpr auto kIkFields =
    std::make_tuple(std::make_pair(&IkConfig::pos_tolerance_m, &ego_ik_config::pos_tolerance_m),
                    std::make_pair(&IkConfig::rot_tolerance_rad, &ego_ik_config::rot_tolerance_rad),
                    std::make_pair(&IkConfig::pos_weight, &ego_ik_config::pos_weight),
                    std::make_pair(&IkConfig::rot_weight, &ego_ik_config::rot_weight),
                    std::make_pair(&IkConfig::max_iterations, &ego_ik_config::max_iterations),
                    std::make_pair(&IkConfig::max_attempts, &ego_ik_config::max_attempts),
                    std::make_pair(&IkConfig::attempt_iterations, &ego_ik_config::attempt_iterations),
                    std::make_pair(&IkConfig::stall_window, &ego_ik_config::stall_window),
                    std::make_pair(&IkConfig::stall_ratio, &ego_ik_config::stall_ratio),
                    std::make_pair(&IkConfig::damping_scale, &ego_ik_config::damping_scale),
                    std::make_pair(&IkConfig::damping_floor, &ego_ik_config::damping_floor),
                    std::make_pair(&IkConfig::restart_seed, &ego_ik_config::restart_seed));

template <class F>
void each_ik_field(F&& f) {
  std::apply([&](auto... field) { (f(field.first, field.second), ...); }, kIkFields);
}

IkConfig from_c(const ego_ik_config& c) {
  IkConfig k;
  each_ik_field([&](auto cpp, auto cc) { k.*cpp = c.*cc; });
  k.closest_from_seed = c.closest_from_seed != 0;
  return k;
}

ego_ik_config to_c(const IkConfig& k) {
  ego_ik_config c{};
  each_ik_field([&](auto cpp, auto cc) { c.*cc = k.*cpp; });
  c.closest_from_seed = k.closest_from_seed ? 1 : 0;
  c.reserved = 0;
  return c;
}

}  // namespace

extern "C" {

int ego_robot_model_create(const char* urdf_path, ego_robot_model** out) {
  return capi::guarded("ego_robot_model_create", [&]() -> int {
    if (out == nullptr) return capi::fail(EGO_ERR_ARG, "ego_robot_model_create: out is NULL");
    *out = nullptr;
    if (urdf_path == nullptr) return capi::fail(EGO_ERR_ARG, "ego_robot_model_create: urdf_path is NULL");
    try {
      *out = new ego_robot_model(RobotModel::from_urdf_file(urdf_path));
    } catch (const ModelError& e) {
      return capi::fail(e.kind() == ModelError::Kind::kFile ? EGO_ERR_FILE : EGO_ERR_MODEL, e.what());
    }
    return EGO_OK;
  });
}

void ego_robot_model_destroy(ego_robot_model* model) { delete model; }

int ego_robot_model_fk(ego_robot_model* model, const double* q, int n_q, double* left_ee16, double* right_ee16,
                       double* head_camera16) {
  return capi::guarded("ego_robot_model_fk", [&]() -> int {
    if (model == nullptr || q == nullptr) return capi::fail(EGO_ERR_ARG, "ego_robot_model_fk: model or q is NULL");
    if (n_q != kNumBodyJoints) {
      return capi::fail(EGO_ERR_ARG,
                        "ego_robot_model_fk: q must have 29 body joints (SDK order), got " + std::to_string(n_q));
    }
    if (!all_finite(q, n_q)) return capi::fail(EGO_ERR_ARG, "ego_robot_model_fk: q has non-finite values");
    const BodyQ qv = Eigen::Map<const BodyQ>(q);
    if (left_ee16 != nullptr) se3::to_row_major(model->model.ee_pose(Side::kLeft, qv), left_ee16);
    if (right_ee16 != nullptr) se3::to_row_major(model->model.ee_pose(Side::kRight, qv), right_ee16);
    if (head_camera16 != nullptr) se3::to_row_major(model->model.head_camera_pose(qv), head_camera16);
    return EGO_OK;
  });
}

int ego_robot_model_joint_limits(const ego_robot_model* model, int group, double* lower, double* upper,
                                 double* velocity, double* effort, int n) {
  return capi::guarded("ego_robot_model_joint_limits", [&]() -> int {
    if (model == nullptr) return capi::fail(EGO_ERR_ARG, "ego_robot_model_joint_limits: model is NULL");
    if (group != EGO_JOINTS_BODY && group != EGO_JOINTS_HAND) {
      return capi::fail(EGO_ERR_ARG, "ego_robot_model_joint_limits: group must be 0 (body) or 1 (hands)");
    }
    const int want = group == EGO_JOINTS_BODY ? kNumBodyJoints : kNumHandJoints;
    if (n != want) {
      return capi::fail(EGO_ERR_ARG, "ego_robot_model_joint_limits: n must be " + std::to_string(want) + ", got " +
                                         std::to_string(n));
    }
    if (group == EGO_JOINTS_HAND && !model->model.has_hand_joints()) {
      return capi::fail(EGO_ERR_MODEL,
                        "ego_robot_model_joint_limits: " + model->model.origin() + " has no Dex3 hand joints");
    }
    for (int i = 0; i < n; ++i) {
      const JointLimits& l = group == EGO_JOINTS_BODY ? model->model.body_limits(i) : model->model.hand_limits(i);
      if (lower != nullptr) lower[i] = l.lower_rad;
      if (upper != nullptr) upper[i] = l.upper_rad;
      if (velocity != nullptr) velocity[i] = l.velocity_rad_s;
      if (effort != nullptr) effort[i] = l.effort_nm;
    }
    return EGO_OK;
  });
}

int ego_robot_model_has_hand_joints(const ego_robot_model* model, int* out) {
  if (model == nullptr || out == nullptr)
    return capi::fail(EGO_ERR_ARG, "ego_robot_model_has_hand_joints: NULL argument");
  *out = model->model.has_hand_joints() ? 1 : 0;
  return EGO_OK;
}

int ego_joint_name(int group, int index, const char** out) {
  if (out == nullptr) return capi::fail(EGO_ERR_ARG, "ego_joint_name: out is NULL");
  const int n = group == EGO_JOINTS_BODY ? kNumBodyJoints : group == EGO_JOINTS_HAND ? kNumHandJoints : -1;
  if (n < 0) return capi::fail(EGO_ERR_ARG, "ego_joint_name: group must be 0 (body) or 1 (hands)");
  if (index < 0 || index >= n) {
    return capi::fail(EGO_ERR_ARG,
                      "ego_joint_name: index " + std::to_string(index) + " not in [0, " + std::to_string(n) + ")");
  }
  const auto u = static_cast<std::size_t>(index);
  *out = (group == EGO_JOINTS_BODY ? kBodyJointNames[u] : kHandJointNames[u]).data();
  return EGO_OK;
}

int ego_ik_config_default(ego_ik_config* out) {
  if (out == nullptr) return capi::fail(EGO_ERR_ARG, "ego_ik_config_default: out is NULL");
  *out = to_c(IkConfig{});
  return EGO_OK;
}

int ego_robot_model_set_ik_config(ego_robot_model* model, const ego_ik_config* config) {
  return capi::guarded("ego_robot_model_set_ik_config", [&]() -> int {
    if (model == nullptr || config == nullptr)
      return capi::fail(EGO_ERR_ARG, "ego_robot_model_set_ik_config: NULL argument");
    if (config->closest_from_seed != 0 && config->closest_from_seed != 1) {
      return capi::fail(EGO_ERR_ARG, "ego_robot_model_set_ik_config: closest_from_seed must be 0 or 1");
    }
    const IkConfig k = from_c(*config);
    try {
      model->ik[0].set_config(k);
      model->ik[1].set_config(k);
    } catch (const std::invalid_argument& e) {
      return capi::fail(EGO_ERR_ARG, std::string("ego_robot_model_set_ik_config: ") + e.what());
    }
    return EGO_OK;
  });
}

int ego_robot_model_get_ik_config(const ego_robot_model* model, ego_ik_config* out) {
  if (model == nullptr || out == nullptr)
    return capi::fail(EGO_ERR_ARG, "ego_robot_model_get_ik_config: NULL argument");
  *out = to_c(model->ik[0].config());
  return EGO_OK;
}

int ego_robot_model_arm_ik(ego_robot_model* model, int side, const double* target16, const double* seed7,
                           const double* waist3, double* q_out7, ego_ik_result* result) {
  return capi::guarded("ego_robot_model_arm_ik", [&]() -> int {
    if (model == nullptr || target16 == nullptr || q_out7 == nullptr) {
      return capi::fail(EGO_ERR_ARG, "ego_robot_model_arm_ik: model, target or q_out is NULL");
    }
    if (side != EGO_SIDE_LEFT && side != EGO_SIDE_RIGHT) {
      return capi::fail(EGO_ERR_ARG,
                        "ego_robot_model_arm_ik: side must be 0 (left) or 1 (right), got " + std::to_string(side));
    }
    if (!all_finite(target16, 16) || (seed7 != nullptr && !all_finite(seed7, 7)) ||
        (waist3 != nullptr && !all_finite(waist3, 3))) {
      return capi::fail(EGO_ERR_ARG, "ego_robot_model_arm_ik: non-finite target, seed or waist");
    }
    const double* m = target16;
    if (std::abs(m[12]) > 1e-9 || std::abs(m[13]) > 1e-9 || std::abs(m[14]) > 1e-9 || std::abs(m[15] - 1.0) > 1e-9) {
      return capi::fail(EGO_ERR_ARG, "ego_robot_model_arm_ik: target's last row must be (0, 0, 0, 1)");
    }
    const Eigen::Isometry3d T = se3::from_row_major(target16);
    const double ortho = (T.linear().transpose() * T.linear() - Eigen::Matrix3d::Identity()).norm();
    if (ortho > 1e-6 || T.linear().determinant() < 0) {
      return capi::fail(EGO_ERR_ARG,
                        "ego_robot_model_arm_ik: target's rotation is not a rotation matrix (|R^T R - I| = " +
                            std::to_string(ortho) + ")");
    }
    ArmIk& ik = model->ik[side];
    const ArmQ seed = seed7 != nullptr ? ArmQ(Eigen::Map<const ArmQ>(seed7)) : ik.mid_range();
    const WaistQ waist = waist3 != nullptr ? WaistQ(Eigen::Map<const WaistQ>(waist3)) : WaistQ::Zero();
    ArmQ q;
    const IkResult r = ik.solve(T, seed, waist, q);
    for (int i = 0; i < spec::kArmDof; ++i) q_out7[i] = q(i);
    const int status = r.status == IkStatus::kConverged     ? EGO_OK
                       : r.status == IkStatus::kUnreachable ? EGO_UNREACHABLE
                                                            : EGO_ERR_ARG;
    if (result != nullptr) {
      result->status = status;
      result->iterations = r.iterations;
      result->attempts = r.attempts;
      result->reserved = 0;
      result->pos_error_m = r.pos_error_m;
      result->rot_error_rad = r.rot_error_rad;
      result->residual = r.residual;
    }
    if (status == EGO_UNREACHABLE) {
      capi::set_last_error("ego_robot_model_arm_ik: target not reached (closest: position error " +
                           std::to_string(r.pos_error_m) + " m, rotation error " + std::to_string(r.rot_error_rad) +
                           " rad after " + std::to_string(r.iterations) + " iterations)");
    }
    return status;
  });
}
}
