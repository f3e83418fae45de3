"""The C ABI of the blender and the integrator (cpp/capi/ego_actions.h) as ctypes declarations: the
structs' mirrors (their sizes checked against the library's on first use), the typed handles and the
function table. native/actions.py wraps them in Python classes; nothing else should need this module.
"""

from __future__ import annotations

import ctypes

from egohumanoid.native import _lib

#: Reject reason codes (egohumanoid::RejectReason); names come from C++.
REJECT_NONE = 0
NUM_REJECT_REASONS = 11
NUM_BLENDER_COUNTERS = 10 + NUM_REJECT_REASONS


class _BlenderConfigC(ctypes.Structure):
    _fields_ = [
        ("chunk_length", ctypes.c_int32),
        ("max_overlap", ctypes.c_int32),
        ("step_period_s", ctypes.c_double),
        ("step_period_tolerance_s", ctypes.c_double),
        ("max_wrist_translation_m", ctypes.c_double),
        ("max_wrist_rotation_rad", ctypes.c_double),
        ("max_delta_height_m", ctypes.c_double),
        ("discrete_tolerance", ctypes.c_double),
        ("max_obs_age_us", ctypes.c_int64),
        ("future_tolerance_us", ctypes.c_int64),
    ]


_D3 = ctypes.c_double * 3
_D7 = ctypes.c_double * 7


class _IntegratorConfigC(ctypes.Structure):
    _fields_ = [
        ("left_workspace_min_m", _D3),
        ("left_workspace_max_m", _D3),
        ("right_workspace_min_m", _D3),
        ("right_workspace_max_m", _D3),
        ("height_min_m", ctypes.c_double),
        ("height_max_m", ctypes.c_double),
        ("vx_forward_m_s", ctypes.c_double),
        ("vx_backward_m_s", ctypes.c_double),
        ("vy_m_s", ctypes.c_double),
        ("yaw_rate_rad_s", ctypes.c_double),
        ("left_open_rad", _D7),
        ("left_closed_rad", _D7),
        ("right_open_rad", _D7),
        ("right_closed_rad", _D7),
        ("gripper_threshold", ctypes.c_double),
    ]


class _IntegratorOutputC(ctypes.Structure):
    _fields_ = [
        ("left_wrist", ctypes.c_double * 16),
        ("right_wrist", ctypes.c_double * 16),
        ("height_m", ctypes.c_double),
        ("velocity", _D3),
        ("hand_q_rad", ctypes.c_double * 14),
        ("left_closed", ctypes.c_int32),
        ("right_closed", ctypes.c_int32),
        ("left_clamped", ctypes.c_int32),
        ("right_clamped", ctypes.c_int32),
        ("height_clamped", ctypes.c_int32),
        ("reserved", ctypes.c_int32),
    ]


_D = ctypes.POINTER(ctypes.c_double)
_F = ctypes.POINTER(ctypes.c_float)
_I = ctypes.POINTER(ctypes.c_int)
_I64 = ctypes.POINTER(ctypes.c_int64)
_int, _i64, _dbl = ctypes.c_int, ctypes.c_int64, ctypes.c_double
#: Typed handles (ego_blender*, ego_integrator*): one cannot be passed for the other.
_BlenderHandle = _lib.handle_type("ego_blender")
_IntegratorHandle = _lib.handle_type("ego_integrator")


def _check_struct_sizes(c: _lib.Symbols) -> None:
    sizes = (ctypes.c_int * 3)()
    _lib.check(c.ego_actions_struct_sizes(sizes, 3), "ego_actions_struct_sizes")
    mine = [ctypes.sizeof(_BlenderConfigC), ctypes.sizeof(_IntegratorConfigC), ctypes.sizeof(_IntegratorOutputC)]
    if list(sizes) != mine:
        raise _lib.NativeLibraryMissing(
            f"ego_actions.h struct sizes {list(sizes)} differ from the Python mirror {mine}: "
            "rebuild the library (make build) or update python/egohumanoid/native/_actions_abi.py"
        )


_C = _lib.Symbols(
    {
        "ego_actions_struct_sizes": ([_I, _int], _int),
        "ego_reject_reason_name": ([_int], ctypes.c_char_p),
        "ego_blender_default_config": ([ctypes.POINTER(_BlenderConfigC)], _int),
        "ego_blender_create": ([ctypes.POINTER(_BlenderConfigC), ctypes.POINTER(_BlenderHandle)], _int),
        "ego_blender_destroy": ([_BlenderHandle], None),
        "ego_blender_submit": ([_BlenderHandle, _i64, _i64, _dbl, _int, _int, _F, _i64, _I, _I64, _I], _int),
        "ego_blender_next_action": ([_BlenderHandle, _i64, _F, _I, _I, _I64], _int),
        "ego_blender_counters": ([_BlenderHandle, _I64, _int], _int),
        "ego_blender_plan": ([_BlenderHandle, _F, _int, _I, _I64], _int),
        "ego_blender_reset": ([_BlenderHandle], _int),
        "ego_integrator_default_config": ([ctypes.POINTER(_IntegratorConfigC)], _int),
        "ego_integrator_create": ([ctypes.POINTER(_IntegratorConfigC), ctypes.POINTER(_IntegratorHandle)], _int),
        "ego_integrator_destroy": ([_IntegratorHandle], None),
        "ego_integrator_reset": ([_IntegratorHandle, _D, _D, _dbl], _int),
        "ego_integrator_step": ([_IntegratorHandle, _D, ctypes.POINTER(_IntegratorOutputC)], _int),
        "ego_integrator_integrate": ([_IntegratorHandle, _D, _D, _dbl, _D, _int, _D, _D, _D, _I], _int),
    },
    after=_check_struct_sizes,
)
