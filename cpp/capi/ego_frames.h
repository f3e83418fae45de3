/* C ABI: the action space's base frame (cpp/capi/frames_capi.cpp; C++: cpp/include/egohumanoid/base_frame.hpp).
 * Conventions as in egohumanoid_c.h: int status returns, results through pointers, matrices
 * row-major doubles, quaternions w x y z. Pure functions: any thread.
 */
#ifndef EGO_FRAMES_H
#define EGO_FRAMES_H

#include "egohumanoid_c.h"

#ifdef __cplusplus
extern "C" {
#endif

/* B_R_P: the pelvis link's rotation in the base frame (pelvis origin, z up, x the pelvis's heading)
 * from its world orientation (a finite unit quaternion w x y z); 3x3 row-major out.
 * EGO_ERR_ARG for NULL pointers or a quaternion that is not finite and unit. */
EGO_EXPORT int ego_base_R_pelvis(const double* world_q_pelvis_wxyz, double* base_R_pelvis9);

#ifdef __cplusplus
}
#endif
#endif
