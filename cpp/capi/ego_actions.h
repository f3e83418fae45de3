/* C ABI: chunk blending and action integration (cpp/capi/actions_capi.cpp).
 * C++ API and semantics: cpp/include/egohumanoid/{chunk,blender,integrator}.hpp.
 * Conventions as in egohumanoid_c.h: int status returns, results through pointers, poses 4x4
 * row-major doubles in the base (pelvis) frame, times int64 microseconds, actions row-major.
 * Thread-safety: a handle is used by one thread at a time; different handles are independent.
 */
#ifndef EGO_ACTIONS_H
#define EGO_ACTIONS_H

#include <stdint.h>

#include "egohumanoid_c.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ego_blender ego_blender;
typedef struct ego_integrator ego_integrator;

/* Reject reason codes (egohumanoid::RejectReason); ego_reject_reason_name gives "shape", ... */
#define EGO_REJECT_NONE 0
#define EGO_REJECT_SHAPE 1
#define EGO_REJECT_STALE 2
#define EGO_REJECT_FUTURE 3
#define EGO_REJECT_TOO_OLD 4
#define EGO_REJECT_STEP_PERIOD 5
#define EGO_REJECT_NONFINITE 6
#define EGO_REJECT_DISCRETE 7
#define EGO_REJECT_WRIST_TRANSLATION 8
#define EGO_REJECT_WRIST_ROTATION 9
#define EGO_REJECT_HEIGHT 10
#define EGO_NUM_REJECT_REASONS 11

/* Mirrors egohumanoid::BlenderConfig / ChunkRules (units in the names). */
typedef struct ego_blender_config {
  int32_t chunk_length;
  int32_t max_overlap;
  double step_period_s;
  double step_period_tolerance_s;
  double max_wrist_translation_m;
  double max_wrist_rotation_rad;
  double max_delta_height_m;
  double discrete_tolerance;
  int64_t max_obs_age_us;
  int64_t future_tolerance_us;
} ego_blender_config;

/* Layout of ego_blender_counters' int64 output (n >= EGO_BLENDER_NUM_COUNTERS):
 * [0] received [1] accepted [2] rejected [3] blended [4] reanchored [5] exhausted
 * [6] skipped_steps [7] last_seq (INT64_MIN: none) [8] last_k [9] last_m
 * [10 .. 10 + EGO_NUM_REJECT_REASONS) rejections by reason code ([10] = reason 0, always 0). */
#define EGO_BLENDER_NUM_COUNTERS (10 + EGO_NUM_REJECT_REASONS)

/* Mirrors egohumanoid::IntegratorConfig. Hand postures [rad] in Dex3 SDK order. */
typedef struct ego_integrator_config {
  double left_workspace_min_m[3];
  double left_workspace_max_m[3];
  double right_workspace_min_m[3];
  double right_workspace_max_m[3];
  double height_min_m;
  double height_max_m;
  double vx_forward_m_s;
  double vx_backward_m_s;
  double vy_m_s;
  double yaw_rate_rad_s;
  double left_open_rad[7];
  double left_closed_rad[7];
  double right_open_rad[7];
  double right_closed_rad[7];
  double gripper_threshold;
} ego_integrator_config;

/* One integrator step's targets (egohumanoid::IntegratorOutput). */
typedef struct ego_integrator_output {
  double left_wrist[16];  /* O_T_L, row-major */
  double right_wrist[16]; /* O_T_R */
  double height_m;
  double velocity[3];    /* vx [m/s], vy [m/s], yaw rate [rad/s] */
  double hand_q_rad[14]; /* left 7 then right 7 */
  int32_t left_closed;
  int32_t right_closed;
  int32_t left_clamped; /* the step clamped that wrist's position to its workspace box */
  int32_t right_clamped;
  int32_t height_clamped;
  int32_t reserved;
} ego_integrator_output;

/* sizeof of the structs above as compiled, for the Python mirror to check:
 * out[0] ego_blender_config, [1] ego_integrator_config, [2] ego_integrator_output. n >= 3. */
EGO_EXPORT int ego_actions_struct_sizes(int* out, int n);

/* Name of a reject reason code ("none", "shape", "stale", ...; "unknown" otherwise). Never NULL. */
EGO_EXPORT const char* ego_reject_reason_name(int code);

/* --- blender ------------------------------------------------------------------------------ */
EGO_EXPORT int ego_blender_default_config(ego_blender_config* out);
/* EGO_ERR_ARG with the bad field in ego_last_error() for an invalid config. */
EGO_EXPORT int ego_blender_create(const ego_blender_config* config, ego_blender** out);
EGO_EXPORT void ego_blender_destroy(ego_blender* blender);
/* Submit one chunk (num_steps x action_dim floats, row-major) at controller time t_now_us.
 * Returns EGO_OK when accepted, EGO_REJECTED (positive: a normal outcome) when rejected (reason in
 * *reason_out and ego_last_error()), EGO_ERR_ARG for a NULL handle. reason_out, k_out, m_out may be NULL. */
EGO_EXPORT int ego_blender_submit(ego_blender* blender, int64_t seq, int64_t t_obs_us, double step_period_s,
                                  int num_steps, int action_dim, const float* actions, int64_t t_now_us,
                                  int* reason_out, int64_t* k_out, int* m_out);
/* The action for the grid step containing t_now_us: action18 (18 floats) valid when *available.
 * *new_step is 1 the first time a grid step is returned. step_out (grid step index) may be NULL. */
EGO_EXPORT int ego_blender_next_action(ego_blender* blender, int64_t t_now_us, float* action18, int* available,
                                       int* new_step, int64_t* step_out);
EGO_EXPORT int ego_blender_counters(const ego_blender* blender, int64_t* out, int n);
/* Copy the current plan: up to capacity_steps rows of 18 floats; *n_steps rows exist from grid
 * step *first_step on (n_steps may exceed capacity_steps: then only capacity_steps are copied). */
EGO_EXPORT int ego_blender_plan(const ego_blender* blender, float* out, int capacity_steps, int* n_steps,
                                int64_t* first_step);
EGO_EXPORT int ego_blender_reset(ego_blender* blender);

/* --- integrator --------------------------------------------------------------------------- */
EGO_EXPORT int ego_integrator_default_config(ego_integrator_config* out);
EGO_EXPORT int ego_integrator_create(const ego_integrator_config* config, ego_integrator** out);
EGO_EXPORT void ego_integrator_destroy(ego_integrator* integrator);
/* Re-anchor the targets to measured poses; hands open. */
EGO_EXPORT int ego_integrator_reset(ego_integrator* integrator, const double* left16, const double* right16,
                                    double height_m);
/* One step with one 18-D action (doubles). EGO_ERR_ARG for a non-finite action (targets kept). */
EGO_EXPORT int ego_integrator_step(ego_integrator* integrator, const double* action18, ego_integrator_output* out);
/* Batch, from the given initial poses and height, with this handle's config (workspace and height
 * clamping included; the handle's own state is not touched): integrates n_steps actions
 * (n_steps x 18 doubles, row-major) and writes n_steps + 1 poses (initial first) into
 * left_out / right_out ((n_steps + 1) x 16 doubles) and heights into height_out (n_steps + 1,
 * may be NULL). *clamp_count (may be NULL) = steps in which any clamp fired. */
EGO_EXPORT int ego_integrator_integrate(const ego_integrator* integrator, const double* left0_16,
                                        const double* right0_16, double height0_m, const double* actions, int n_steps,
                                        double* left_out, double* right_out, double* height_out, int* clamp_count);

#ifdef __cplusplus
}
#endif
#endif
