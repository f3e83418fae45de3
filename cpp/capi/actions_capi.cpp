// C ABI shim for the chunk blender and the action integrator (ego_actions.h).
#include <cmath>
#include <cstring>
#include <string>

#include "capi_util.hpp"
#include "ego_actions.h"
#include "egohumanoid/blender.hpp"
#include "egohumanoid/integrator.hpp"
#include "egohumanoid/se3.hpp"

using namespace egohumanoid;

struct ego_blender {
  ChunkBlender impl;
  explicit ego_blender(const BlenderConfig& c) : impl(c) {}
};

struct ego_integrator {
  ActionIntegrator impl;
  explicit ego_integrator(const IntegratorConfig& c) : impl(c) {}
};

namespace {

BlenderConfig from_c(const ego_blender_config& c) {
  BlenderConfig b;
  b.rules.chunk_length = c.chunk_length;
  b.max_overlap = c.max_overlap;
  b.rules.step_period_s = c.step_period_s;
  b.rules.step_period_tolerance_s = c.step_period_tolerance_s;
  b.rules.max_wrist_translation_m = c.max_wrist_translation_m;
  b.rules.max_wrist_rotation_rad = c.max_wrist_rotation_rad;
  b.rules.max_delta_height_m = c.max_delta_height_m;
  b.rules.discrete_tolerance = c.discrete_tolerance;
  b.rules.max_obs_age_us = c.max_obs_age_us;
  b.rules.future_tolerance_us = c.future_tolerance_us;
  return b;
}

ego_blender_config to_c(const BlenderConfig& b) {
  ego_blender_config c{};
  c.chunk_length = b.rules.chunk_length;
  c.max_overlap = b.max_overlap;
  c.step_period_s = b.rules.step_period_s;
  c.step_period_tolerance_s = b.rules.step_period_tolerance_s;
  c.max_wrist_translation_m = b.rules.max_wrist_translation_m;
  c.max_wrist_rotation_rad = b.rules.max_wrist_rotation_rad;
  c.max_delta_height_m = b.rules.max_delta_height_m;
  c.discrete_tolerance = b.rules.discrete_tolerance;
  c.max_obs_age_us = b.rules.max_obs_age_us;
  c.future_tolerance_us = b.rules.future_tolerance_us;
  return c;
}

void copy3(const Eigen::Vector3d& v, double* o) {
  for (int i = 0; i < 3; ++i) o[i] = v[i];
}
Eigen::Vector3d vec3(const double* p) { return {p[0], p[1], p[2]}; }
void copy7(const HandPosture& h, double* o) {
  for (int i = 0; i < kDex3Joints; ++i) o[i] = h[i];
}
HandPosture posture(const double* p) {
  HandPosture h;
  for (int i = 0; i < kDex3Joints; ++i) h[i] = p[i];
  return h;
}

IntegratorConfig from_c(const ego_integrator_config& c) {
  IntegratorConfig g;
  g.left_workspace = {vec3(c.left_workspace_min_m), vec3(c.left_workspace_max_m)};
  g.right_workspace = {vec3(c.right_workspace_min_m), vec3(c.right_workspace_max_m)};
  g.height_min_m = c.height_min_m;
  g.height_max_m = c.height_max_m;
  g.vx_forward_m_s = c.vx_forward_m_s;
  g.vx_backward_m_s = c.vx_backward_m_s;
  g.vy_m_s = c.vy_m_s;
  g.yaw_rate_rad_s = c.yaw_rate_rad_s;
  g.left_open_rad = posture(c.left_open_rad);
  g.left_closed_rad = posture(c.left_closed_rad);
  g.right_open_rad = posture(c.right_open_rad);
  g.right_closed_rad = posture(c.right_closed_rad);
  g.gripper_threshold = c.gripper_threshold;
  return g;
}

ego_integrator_config to_c(const IntegratorConfig& g) {
  ego_integrator_config c{};
  copy3(g.left_workspace.min_m, c.left_workspace_min_m);
  copy3(g.left_workspace.max_m, c.left_workspace_max_m);
  copy3(g.right_workspace.min_m, c.right_workspace_min_m);
  copy3(g.right_workspace.max_m, c.right_workspace_max_m);
  c.height_min_m = g.height_min_m;
  c.height_max_m = g.height_max_m;
  c.vx_forward_m_s = g.vx_forward_m_s;
  c.vx_backward_m_s = g.vx_backward_m_s;
  c.vy_m_s = g.vy_m_s;
  c.yaw_rate_rad_s = g.yaw_rate_rad_s;
  copy7(g.left_open_rad, c.left_open_rad);
  copy7(g.left_closed_rad, c.left_closed_rad);
  copy7(g.right_open_rad, c.right_open_rad);
  copy7(g.right_closed_rad, c.right_closed_rad);
  c.gripper_threshold = g.gripper_threshold;
  return c;
}

void to_c(const IntegratorOutput& o, ego_integrator_output* out) {
  se3::to_row_major(o.left_wrist, out->left_wrist);
  se3::to_row_major(o.right_wrist, out->right_wrist);
  out->height_m = o.height_m;
  out->velocity[0] = o.vx_m_s;
  out->velocity[1] = o.vy_m_s;
  out->velocity[2] = o.yaw_rate_rad_s;
  for (int i = 0; i < spec::kNumHandJoints; ++i) out->hand_q_rad[i] = o.hand_q_rad[i];
  out->left_closed = o.left_closed;
  out->right_closed = o.right_closed;
  out->left_clamped = o.left_clamped;
  out->right_clamped = o.right_clamped;
  out->height_clamped = o.height_clamped;
  out->reserved = 0;
}

// A finite 4x4 row-major pose with an orthonormal rotation (1e-6) and last row 0 0 0 1.
bool valid_pose(const double* m, std::string& why) {
  for (int i = 0; i < 16; ++i) {
    if (!std::isfinite(m[i])) {
      why = "non-finite entry";
      return false;
    }
  }
  if (m[12] != 0.0 || m[13] != 0.0 || m[14] != 0.0 || m[15] != 1.0) {
    why = "last row must be 0 0 0 1";
    return false;
  }
  const Eigen::Isometry3d T = se3::from_row_major(m);
  const Eigen::Matrix3d R = T.linear();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0) {
    why = "rotation block is not a rotation matrix (orthonormal, det +1, within 1e-6)";
    return false;
  }
  return true;
}

}  // namespace

extern "C" {

int ego_actions_struct_sizes(int* out, int n) {
  if (out == nullptr || n < 3) return capi::fail(EGO_ERR_ARG, "ego_actions_struct_sizes: need an int[3] buffer");
  out[0] = static_cast<int>(sizeof(ego_blender_config));
  out[1] = static_cast<int>(sizeof(ego_integrator_config));
  out[2] = static_cast<int>(sizeof(ego_integrator_output));
  return EGO_OK;
}

const char* ego_reject_reason_name(int code) {
  if (code < 0 || code >= kNumRejectReasons) return "unknown";
  return reject_reason_name(static_cast<RejectReason>(code));
}

int ego_blender_default_config(ego_blender_config* out) {
  if (out == nullptr) return capi::fail(EGO_ERR_ARG, "ego_blender_default_config: out is NULL");
  *out = to_c(BlenderConfig{});
  return EGO_OK;
}

int ego_blender_create(const ego_blender_config* config, ego_blender** out) {
  return capi::guarded("ego_blender_create", [&]() -> int {
    if (config == nullptr || out == nullptr) return capi::fail(EGO_ERR_ARG, "ego_blender_create: NULL argument");
    *out = nullptr;
    try {
      *out = new ego_blender(from_c(*config));
    } catch (const std::invalid_argument& e) {
      return capi::fail(EGO_ERR_ARG, std::string("ego_blender_create: ") + e.what());
    }
    return EGO_OK;
  });
}

void ego_blender_destroy(ego_blender* blender) { delete blender; }

int ego_blender_submit(ego_blender* b, int64_t seq, int64_t t_obs_us, double step_period_s, int num_steps,
                       int action_dim, const float* actions, int64_t t_now_us, int* reason_out, int64_t* k_out,
                       int* m_out) {
  return capi::guarded("ego_blender_submit", [&]() -> int {
    if (b == nullptr) return capi::fail(EGO_ERR_ARG, "ego_blender_submit: blender is NULL");
    const ChunkView v{seq, t_obs_us, step_period_s, num_steps, action_dim, actions};
    const SubmitResult r = b->impl.submit(v, t_now_us);
    if (reason_out) *reason_out = static_cast<int>(r.reason);
    if (k_out) *k_out = r.k;
    if (m_out) *m_out = r.m;
    if (!r.accepted()) {
      const auto& rules = b->impl.config().rules;
      std::string msg = std::string("chunk seq ") + std::to_string(seq) + " rejected: " + reject_reason_name(r.reason);
      switch (r.reason) {
        case RejectReason::kShape:
          msg += " (got " + std::to_string(num_steps) + "x" + std::to_string(action_dim) + ", need " +
                 std::to_string(rules.chunk_length) + "x" + std::to_string(spec::kActionDim) + ")";
          break;
        case RejectReason::kStale:
          msg += " (last accepted seq " + std::to_string(b->impl.counters().last_seq) + ")";
          break;
        case RejectReason::kFuture:
        case RejectReason::kTooOld:
          msg += " (t_now - t_obs = " + std::to_string(saturating_sub(t_now_us, t_obs_us)) + " us, max age " +
                 std::to_string(rules.max_obs_age_us) + " us)";
          break;
        case RejectReason::kStepPeriod:
          msg += " (got " + std::to_string(step_period_s) + " s, need " + std::to_string(rules.step_period_s) + " s)";
          break;
        default: break;
      }
      return capi::fail(EGO_REJECTED, msg);
    }
    return EGO_OK;
  });
}

int ego_blender_next_action(ego_blender* b, int64_t t_now_us, float* action18, int* available, int* new_step,
                            int64_t* step_out) {
  if (b == nullptr || action18 == nullptr || available == nullptr || new_step == nullptr) {
    return capi::fail(EGO_ERR_ARG, "ego_blender_next_action: NULL argument");
  }
  StepAction s;
  b->impl.next_action(t_now_us, s);
  std::memcpy(action18, s.action.data(), sizeof(float) * spec::kActionDim);
  *available = s.available;
  *new_step = s.new_step;
  if (step_out) *step_out = s.step;
  return EGO_OK;
}

int ego_blender_counters(const ego_blender* b, int64_t* out, int n) {
  if (b == nullptr || out == nullptr || n < EGO_BLENDER_NUM_COUNTERS) {
    return capi::fail(EGO_ERR_ARG, "ego_blender_counters: NULL argument or n < EGO_BLENDER_NUM_COUNTERS");
  }
  const BlenderCounters& c = b->impl.counters();
  const int64_t head[10] = {c.received,  c.accepted,      c.rejected, c.blended, c.reanchored,
                            c.exhausted, c.skipped_steps, c.last_seq, c.last_k,  c.last_m};
  for (int i = 0; i < 10; ++i) out[i] = head[i];
  for (int i = 0; i < kNumRejectReasons; ++i) out[10 + i] = c.by_reason[i];
  return EGO_OK;
}

int ego_blender_plan(const ego_blender* b, float* out, int capacity_steps, int* n_steps, int64_t* first_step) {
  if (b == nullptr || n_steps == nullptr || first_step == nullptr || (out == nullptr && capacity_steps > 0)) {
    return capi::fail(EGO_ERR_ARG, "ego_blender_plan: NULL argument");
  }
  const int n = b->impl.plan_length();
  *n_steps = n;
  *first_step = b->impl.plan_first_step();
  const int c = n < capacity_steps ? n : capacity_steps;
  if (c > 0) std::memcpy(out, b->impl.plan_row(0), sizeof(float) * spec::kActionDim * static_cast<size_t>(c));
  return EGO_OK;
}

int ego_blender_reset(ego_blender* b) {
  if (b == nullptr) return capi::fail(EGO_ERR_ARG, "ego_blender_reset: blender is NULL");
  b->impl.reset();
  return EGO_OK;
}

int ego_integrator_default_config(ego_integrator_config* out) {
  if (out == nullptr) return capi::fail(EGO_ERR_ARG, "ego_integrator_default_config: out is NULL");
  *out = to_c(IntegratorConfig{});
  return EGO_OK;
}

int ego_integrator_create(const ego_integrator_config* config, ego_integrator** out) {
  return capi::guarded("ego_integrator_create", [&]() -> int {
    if (config == nullptr || out == nullptr) return capi::fail(EGO_ERR_ARG, "ego_integrator_create: NULL argument");
    *out = nullptr;
    try {
      *out = new ego_integrator(from_c(*config));
    } catch (const std::invalid_argument& e) {
      return capi::fail(EGO_ERR_ARG, std::string("ego_integrator_create: ") + e.what());
    }
    return EGO_OK;
  });
}

void ego_integrator_destroy(ego_integrator* integrator) { delete integrator; }

int ego_integrator_reset(ego_integrator* h, const double* left16, const double* right16, double height_m) {
  return capi::guarded("ego_integrator_reset", [&]() -> int {
    if (h == nullptr || left16 == nullptr || right16 == nullptr) {
      return capi::fail(EGO_ERR_ARG, "ego_integrator_reset: NULL argument");
    }
    std::string why;
    if (!valid_pose(left16, why)) return capi::fail(EGO_ERR_ARG, "ego_integrator_reset: left pose: " + why);
    if (!valid_pose(right16, why)) return capi::fail(EGO_ERR_ARG, "ego_integrator_reset: right pose: " + why);
    if (!std::isfinite(height_m)) return capi::fail(EGO_ERR_ARG, "ego_integrator_reset: height_m is not finite");
    h->impl.reset(se3::from_row_major(left16), se3::from_row_major(right16), height_m);
    return EGO_OK;
  });
}

int ego_integrator_step(ego_integrator* h, const double* action18, ego_integrator_output* out) {
  return capi::guarded("ego_integrator_step", [&]() -> int {
    if (h == nullptr || action18 == nullptr || out == nullptr) {
      return capi::fail(EGO_ERR_ARG, "ego_integrator_step: NULL argument");
    }
    IntegratorOutput o;
    const bool ok = h->impl.step(action18, o);
    to_c(o, out);
    if (!ok) return capi::fail(EGO_ERR_ARG, "ego_integrator_step: non-finite action (targets kept, velocity zeroed)");
    return EGO_OK;
  });
}

int ego_integrator_integrate(const ego_integrator* h, const double* left0, const double* right0, double height0_m,
                             const double* actions, int n_steps, double* left_out, double* right_out,
                             double* height_out, int* clamp_count) {
  return capi::guarded("ego_integrator_integrate", [&]() -> int {
    if (h == nullptr || left0 == nullptr || right0 == nullptr || left_out == nullptr || right_out == nullptr ||
        (actions == nullptr && n_steps > 0)) {
      return capi::fail(EGO_ERR_ARG, "ego_integrator_integrate: NULL argument");
    }
    if (n_steps < 0) return capi::fail(EGO_ERR_ARG, "ego_integrator_integrate: n_steps < 0");
    std::string why;
    if (!valid_pose(left0, why)) return capi::fail(EGO_ERR_ARG, "ego_integrator_integrate: left pose: " + why);
    if (!valid_pose(right0, why)) return capi::fail(EGO_ERR_ARG, "ego_integrator_integrate: right pose: " + why);
    if (!std::isfinite(height0_m)) return capi::fail(EGO_ERR_ARG, "ego_integrator_integrate: height0_m is not finite");
    ActionIntegrator integ(h->impl.config());  // own state: the handle is untouched
    integ.reset(se3::from_row_major(left0), se3::from_row_major(right0), height0_m);
    se3::to_row_major(integ.targets().left_wrist, left_out);
    se3::to_row_major(integ.targets().right_wrist, right_out);
    if (height_out) height_out[0] = height0_m;
    int clamps = 0;
    IntegratorOutput o;
    for (int t = 0; t < n_steps; ++t) {
      const double* a = actions + static_cast<std::ptrdiff_t>(t) * spec::kActionDim;
      if (!integ.step(a, o)) {
        return capi::fail(EGO_ERR_ARG, "ego_integrator_integrate: non-finite action at step " + std::to_string(t));
      }
      se3::to_row_major(o.left_wrist, left_out + 16 * static_cast<std::ptrdiff_t>(t + 1));
      se3::to_row_major(o.right_wrist, right_out + 16 * static_cast<std::ptrdiff_t>(t + 1));
      if (height_out) height_out[t + 1] = o.height_m;
      clamps += (o.left_clamped || o.right_clamped || o.height_clamped);
    }
    if (clamp_count) *clamp_count = clamps;
    return EGO_OK;
  });
}

}  // extern "C"
