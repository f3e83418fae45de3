/* C ABI: the robot model (URDF -> KDL), forward kinematics and arm IK (cpp/capi/kinematics_capi.cpp).
 * Conventions as in egohumanoid_c.h: int status returns, results through pointers, poses 4x4
 * row-major doubles in the pelvis frame, joint vectors in Unitree SDK order [rad].
 * Thread-safety: one ego_robot_model may be used by one thread at a time (it holds the IK
 * workspaces and KDL's per-joint caches); create one per thread. Different handles are independent.
 */
#ifndef EGO_KINEMATICS_H
#define EGO_KINEMATICS_H

#include <stdint.h>

#include "egohumanoid_c.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ego_robot_model ego_robot_model;

#define EGO_SIDE_LEFT 0
#define EGO_SIDE_RIGHT 1
#define EGO_JOINTS_BODY 0 /* 29 body joints, SDK order */
#define EGO_JOINTS_HAND 1 /* 14 Dex3 joints, left 7 then right 7 */

/* Mirrors egohumanoid::IkConfig (see cpp/include/egohumanoid/ik.hpp for each field). */
typedef struct ego_ik_config {
  double pos_tolerance_m;
  double rot_tolerance_rad;
  double pos_weight;
  double rot_weight;
  int32_t max_iterations;
  int32_t max_attempts;
  int32_t attempt_iterations;
  int32_t stall_window;
  double stall_ratio;
  double damping_scale;
  double damping_floor;
  uint64_t restart_seed;
  int32_t closest_from_seed; /* 0 or 1 */
  int32_t reserved;
} ego_ik_config;

typedef struct ego_ik_result {
  int32_t status;     /* EGO_OK, EGO_UNREACHABLE or EGO_ERR_ARG (same as the return value) */
  int32_t iterations; /* FK + Jacobian evaluations */
  int32_t attempts;   /* 1 + random restarts */
  int32_t reserved;
  double pos_error_m;   /* |p_target - p(q_out)| [m] */
  double rot_error_rad; /* rotation angle between target and achieved [rad] */
  double residual;      /* weighted error norm */
} ego_ik_result;

/* Loads a URDF. EGO_ERR_FILE: unreadable / not a URDF; EGO_ERR_MODEL: a required link or joint
 * (pelvis, left_ee_link, right_ee_link, head_camera_link, 29 body joints with limits) is missing. */
EGO_EXPORT int ego_robot_model_create(const char* urdf_path, ego_robot_model** out);
EGO_EXPORT void ego_robot_model_destroy(ego_robot_model* model);

/* FK for the 29 body joints q (n_q must be 29): EE and head-camera poses in the pelvis frame.
 * Any output pointer may be NULL. */
EGO_EXPORT int ego_robot_model_fk(ego_robot_model* model, const double* q, int n_q, double* left_ee16,
                                  double* right_ee16, double* head_camera16);

/* Joint limits of a group (EGO_JOINTS_BODY: n = 29, EGO_JOINTS_HAND: n = 14); outputs may be NULL.
 * [rad], [rad], [rad/s], [N m]. EGO_ERR_MODEL for hands when the URDF has no hand joints. */
EGO_EXPORT int ego_robot_model_joint_limits(const ego_robot_model* model, int group, double* lower, double* upper,
                                            double* velocity, double* effort, int n);
EGO_EXPORT int ego_robot_model_has_hand_joints(const ego_robot_model* model, int* out);
/* The URDF joint name of a group's index (a static string). */
EGO_EXPORT int ego_joint_name(int group, int index, const char** out);

EGO_EXPORT int ego_ik_config_default(ego_ik_config* out);
/* Applies to both arms' solvers of this model. EGO_ERR_ARG for an invalid config. */
EGO_EXPORT int ego_robot_model_set_ik_config(ego_robot_model* model, const ego_ik_config* config);
EGO_EXPORT int ego_robot_model_get_ik_config(const ego_robot_model* model, ego_ik_config* out);

/* Arm IK: target EE pose (4x4 row-major, pelvis frame), seed 7 arm joints (the current solution for
 * a warm start; NULL = mid-range), waist 3 joints held fixed (NULL = zero). Writes the 7-vector
 * q_out (always within limits) and, when non-NULL, result. Returns EGO_OK when converged,
 * EGO_UNREACHABLE (positive: a normal outcome) when not (q_out = the closest configuration found), EGO_ERR_ARG for bad
 * input (null pointers, non-finite values, a non-rigid target). */
EGO_EXPORT int ego_robot_model_arm_ik(ego_robot_model* model, int side, const double* target16, const double* seed7,
                                      const double* waist3, double* q_out7, ego_ik_result* result);

#ifdef __cplusplus
}
#endif
#endif
