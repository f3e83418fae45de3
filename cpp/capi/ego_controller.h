/* C ABI: the controller's control loop in lock-step with a simulator in the same process
 * (cpp/capi/controller_capi.cpp). The very code of the lock-step controller process
 * (cpp/apps/ego_controller.cpp --clock sim): Controller, ControlLoop on an ExternalClock moved
 * through a SimClockGate, the input checks of the LCM bridge (cpp/src/loop/input_checks.hpp); only
 * the transport is gone. One control period of a lock-step run at simulated time t [us]:
 *
 *   ego_controller_push_state(h, &state_at_t)            the robot state the sim publishes at t
 *   ego_controller_push_chunk(h, ...)                     when a chunk is due at t (lock-step protocol)
 *   ego_controller_step(h, t, &jc, &lc, &produced)        the clock tick at t: runs every cycle due
 *                                                         by t, returns the newest commands
 *
 * in the order the LCM process receives them (state, chunk, clock tick: sim/lockstep.py).
 * Conventions as in egohumanoid_c.h: int status returns, results through pointers, times int64
 * microseconds on the sim clock, joint order Unitree SDK (29 body), hands left 7 then right 7.
 * Thread-safety: a handle is used by one thread at a time; different handles are independent.
 */
#ifndef EGO_CONTROLLER_H
#define EGO_CONTROLLER_H

#include <stdint.h>

#include "egohumanoid_c.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ego_controller ego_controller;

/* Mirrors egohumanoid::RobotState (and lcm_types/robot_state_t.lcm). */
typedef struct ego_robot_state {
  int64_t timestamp_us;   /* capture time [us], sim clock */
  double q[29];           /* [rad] */
  double dq[29];          /* [rad/s] */
  double tau[29];         /* [N m] */
  double hand_q[14];      /* [rad] */
  double hand_dq[14];     /* [rad/s] */
  double base_pos[3];     /* world [m] */
  double base_quat[4];    /* world, w x y z */
  double base_lin_vel[3]; /* world [m/s] */
  double base_ang_vel[3]; /* pelvis frame [rad/s] */
} ego_robot_state;

/* Mirrors egohumanoid::JointCommand (lcm_types/joint_command_t.lcm). */
typedef struct ego_joint_command {
  int64_t timestamp_us;
  int64_t seq;
  double q[29];  /* targets [rad] */
  double dq[29]; /* [rad/s] */
  double kp[29];
  double kd[29];
  double hand_q[14];
  double hand_kp[14];
  double hand_kd[14];
} ego_joint_command;

/* Mirrors egohumanoid::LocoCommand (lcm_types/locomotion_command_t.lcm). */
typedef struct ego_loco_command {
  int64_t timestamp_us;
  int64_t seq;
  double vx;          /* base frame [m/s] */
  double vy;          /* [m/s] */
  double yaw_rate;    /* [rad/s] */
  double base_height; /* [m] */
} ego_loco_command;

/* The controller's status (egohumanoid::StatusSnapshot plus this handle's input counters): the
 * fields of lcm_types/controller_status_t.lcm a run report reads. mode: 0 IDLE, 1 RUNNING,
 * 2 HOLD, 3 FAULT, 4 ESTOP (the LCM type's constants). */
typedef struct ego_controller_status {
  int64_t timestamp_us;
  int32_t mode;
  int32_t reserved;
  int64_t mode_since_us;
  int64_t cycles;
  int64_t overruns;
  int64_t chunks_received; /* chunks pushed (shape checked or not) */
  int64_t chunks_accepted;
  int64_t reject_stale;     /* the controller's rules ... */
  int64_t reject_nonfinite; /* ... plus the input checks' (step period) */
  int64_t reject_shape;     /* ... plus the input checks' (shape) */
  int64_t reject_bounds;
  int64_t messages_rejected; /* robot states refused by the input checks */
  int64_t chunks_superseded; /* chunks replaced by a newer one before a cycle took them */
  int64_t states_out_of_order;
  int64_t ik_unreachable;
  int64_t active_chunk_seq;  /* -1: none */
  int64_t last_chunk_age_us; /* -1: none */
  int64_t state_age_us;      /* -1: none */
  int64_t error_count;
  int64_t last_error_us; /* -1: never */
  double cycle_mean_us;  /* cycle compute time, measured on the monotonic clock [us] */
  double cycle_p99_us;
  double cycle_max_us;
  char mode_name[16];
  char mode_reason[160];
  char last_error[160]; /* the newest error, of the controller or of the input checks */
} ego_controller_status;

/* sizeof of the structs above as compiled, for the Python mirror to check: out[0]
 * ego_robot_state, [1] ego_joint_command, [2] ego_loco_command, [3] ego_controller_status. n >= 4. */
EGO_EXPORT int ego_controller_struct_sizes(int* out, int n);

/* A controller from config/controller.yaml at config_path (a relative path: as the controller
 * process resolves it, against the working directory, else the source checkout) with the robot
 * model at urdf_path (NULL: the config's model.urdf, resolved the same way). The loop runs on a
 * simulator clock (lock-step), its duration unbounded. EGO_ERR_FILE for a config or URDF that
 * cannot be read or is invalid (the message names the key or file), EGO_ERR_ARG for NULL pointers. */
EGO_EXPORT int ego_controller_create(const char* config_path, const char* urdf_path, ego_controller** out);
EGO_EXPORT void ego_controller_destroy(ego_controller* controller);

/* The control period [us] (loop.rate_hz). */
EGO_EXPORT int ego_controller_period_us(const ego_controller* controller, int64_t* out);

/* Hand one robot state to the next cycle. EGO_REJECTED (counted in messages_rejected, the reason
 * in ego_last_error() and the status' last_error) for a state the LCM bridge would refuse:
 * non-finite values, a non-unit quaternion, timestamp_us <= 0. EGO_ERR_ARG for NULL. */
EGO_EXPORT int ego_controller_push_state(ego_controller* controller, const ego_robot_state* state);

/* Hand one action chunk (num_steps x action_dim floats, row-major, as on the wire) to the next
 * cycle; a newer chunk replaces one no cycle has taken yet (latest wins, counted). EGO_REJECTED
 * for a shape that does not fit (action_dim != 18, num_steps outside 1..64) or a step period that
 * is not finite and > 0, as the LCM bridge rejects them; the blender's rules are applied by the
 * cycle that takes it (see the status). EGO_ERR_ARG for NULL. */
EGO_EXPORT int ego_controller_push_chunk(ego_controller* controller, int64_t seq, int64_t obs_timestamp_us,
                                         int64_t publish_timestamp_us, float step_period_s, int num_steps,
                                         int action_dim, const float* actions);

/* An operator command (1 START, 2 HOLD, 3 ESTOP, 4 RESET) for the next cycle; EGO_REJECTED for
 * another code. */
EGO_EXPORT int ego_controller_push_operator(ego_controller* controller, int64_t timestamp_us, int action);

/* The simulator's clock tick at t_us: offered to the clock gate (a tick that jumps more than
 * timeouts.max_clock_jump_ms ahead needs confirmations, one that goes backwards is refused: both
 * EGO_REJECTED, as the LCM bridge counts them), then every control cycle whose deadline is <= the
 * clock runs. *produced = 1 when a cycle produced commands (then jc and lc hold the newest), 0
 * when none did (no cycle due, or no robot state yet). jc, lc may be NULL. Never blocks. */
EGO_EXPORT int ego_controller_step(ego_controller* controller, int64_t t_us, ego_joint_command* jc,
                                   ego_loco_command* lc, int* produced);

/* The status as the controller process would publish it at t_us. */
EGO_EXPORT int ego_controller_status_get(const ego_controller* controller, int64_t t_us, ego_controller_status* out);

#ifdef __cplusplus
}
#endif
#endif
