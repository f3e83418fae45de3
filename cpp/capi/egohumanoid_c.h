/* The C ABI of the egohumanoid C++ core, for Python (ctypes) and any other FFI.
 *
 * Conventions: opaque handles with *_create / *_destroy (destroy accepts NULL); every call returns
 * an int status (as ruckig does: EGO_OK = 0, positive codes for normal outcomes other than plain
 * success, such as an unreachable IK target or a rejected chunk, negatives for errors, grouped by
 * kind); results come back through pointer parameters; ego_last_error() returns a thread-local message for the last failing call on this
 * thread; no C++ exception ever crosses the boundary. Poses are 4x4 row-major doubles.
 * Guarded: NULL handles and NULL required pointers (EGO_ERR_ARG), counts and sizes passed as
 * arguments, invalid configs, non-finite inputs. Not detectable through a raw pointer, hence
 * undefined behaviour: a handle used after its *_destroy (or destroyed twice), an array shorter
 * than the call documents, one handle used from two threads at once. The Python wrappers
 * (python/egohumanoid/native/) refuse use after close() and check every array's shape first.
 * Each area has its own header section below and its own shim file cpp/capi/<area>_capi.cpp.
 */
#ifndef EGOHUMANOID_C_H
#define EGOHUMANOID_C_H

#ifdef __cplusplus
extern "C" {
#endif

/* 2: normal non-success outcomes became positive (EGO_UNREACHABLE, EGO_REJECTED); ego_status_name. */
/* 3: the in-process lock-step controller (ego_controller.h). */
#define EGO_ABI_VERSION 3

#define EGO_EXPORT __attribute__((visibility("default")))

/* Python (python/egohumanoid/native/_lib.py) mirrors this enum and checks it at load time through
 * ego_status_name; a test parses this header and compares. Keep one enumerator per line. */
enum ego_status {
  EGO_OK = 0,            /* success */
  EGO_UNREACHABLE = 1,   /* IK: a normal outcome, the closest solution is returned, target not reached */
  EGO_REJECTED = 2,      /* a chunk was rejected by a rule, a normal outcome (reason out, last error says why) */
  EGO_ERR_ARG = -1,      /* bad argument: null pointer, wrong size, non-finite value */
  EGO_ERR_FILE = -10,    /* a file could not be read or parsed */
  EGO_ERR_MODEL = -11,   /* the robot model lacks something required */
  EGO_ERR_INTERNAL = -99 /* an unexpected C++ exception, message in ego_last_error() */
};

/* --- common (cpp/capi/common_capi.cpp) ---------------------------------------------------- */
EGO_EXPORT int ego_abi_version(void);
EGO_EXPORT const char* ego_last_error(void);
/* The enumerator's name of a status code ("EGO_OK", "EGO_UNREACHABLE", ...); NULL for an unknown code. */
EGO_EXPORT const char* ego_status_name(int status);
/* The action layout as compiled into C++, for cross-checking against config/action_space.yaml:
 * out[0]=dim, [1]=chunk length, [2]=left wrist, [3]=right wrist, [4]=locomotion, [5]=gripper,
 * [6]=delta height, [7]=body joints, [8]=hand joints. n must be >= 9. */
EGO_EXPORT int ego_action_layout(int* out, int n);

#ifdef __cplusplus
}
#endif
#endif
