"""The action space's base frame through the C ABI (cpp/capi/ego_frames.h): the controller's own
conversion, so Python tests and tools can check data against what the robot executes.

    from egohumanoid.native.frames import base_R_pelvis
    B_R_P = base_R_pelvis(robot_state.base_quat)     # 3x3: pelvis link orientation in the base frame
"""

from __future__ import annotations

import ctypes

import numpy as np

from egohumanoid.native import _lib

_D = ctypes.POINTER(ctypes.c_double)
_C = _lib.Symbols({"ego_base_R_pelvis": ([_D, _D], ctypes.c_int)})


def base_R_pelvis(world_q_pelvis_wxyz) -> np.ndarray:
    """3x3 rotation of the pelvis link in the base frame (pelvis origin, z up, x the pelvis's heading;
    cpp/include/egohumanoid/base_frame.hpp) from its world orientation (unit quaternion w x y z)."""
    q = np.ascontiguousarray(world_q_pelvis_wxyz, dtype=np.float64)
    if q.shape != (4,):
        raise ValueError(f"world_q_pelvis_wxyz must have shape (4,), got {q.shape}")
    R = np.zeros((3, 3))
    _lib.check(_C.ego_base_R_pelvis(q.ctypes.data_as(_D), R.ctypes.data_as(_D)), "ego_base_R_pelvis")
    return R
