"""The C++ robot model through the C ABI: KDL forward kinematics and arm IK (numpy in, numpy out).

    from egohumanoid.native.kinematics import RobotModel
    with RobotModel() as robot:                       # models/g1/g1_29dof_dex3.urdf by default
        poses = robot.fk(q29)                         # {"left_ee": 4x4, "right_ee": 4x4, "head_camera": 4x4}
        res = robot.arm_ik("left", target_4x4, seed=q7, waist=q3)
        if res.ok: q7 = res.q

Poses are 4x4 homogeneous matrices in the pelvis frame; joint vectors are in Unitree SDK order [rad].
A RobotModel is for one thread at a time (it holds the IK workspaces); create one per thread.
"""

from __future__ import annotations

import ctypes
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from egohumanoid.model import ROBOT_URDF, load_robot_spec
from egohumanoid.native import _lib

_SPEC = load_robot_spec()
DEFAULT_URDF = ROBOT_URDF
NUM_BODY_JOINTS = len(_SPEC.body_joint_names)  # 29
NUM_HAND_JOINTS = len(_SPEC.all_hand_joint_names)  # 14
ARM_DOF = len(_SPEC.group("left_arm"))  # 7

_SIDES = {"left": 0, "right": 1, 0: 0, 1: 1}
_GROUPS = {"body": (0, NUM_BODY_JOINTS), "hand": (1, NUM_HAND_JOINTS)}


class _IkConfigC(ctypes.Structure):
    _fields_ = [
        ("pos_tolerance_m", ctypes.c_double),
        ("rot_tolerance_rad", ctypes.c_double),
        ("pos_weight", ctypes.c_double),
        ("rot_weight", ctypes.c_double),
        ("max_iterations", ctypes.c_int32),
        ("max_attempts", ctypes.c_int32),
        ("attempt_iterations", ctypes.c_int32),
        ("stall_window", ctypes.c_int32),
        ("stall_ratio", ctypes.c_double),
        ("damping_scale", ctypes.c_double),
        ("damping_floor", ctypes.c_double),
        ("restart_seed", ctypes.c_uint64),
        ("closest_from_seed", ctypes.c_int32),
        ("reserved", ctypes.c_int32),
    ]


class _IkResultC(ctypes.Structure):
    _fields_ = [
        ("status", ctypes.c_int32),
        ("iterations", ctypes.c_int32),
        ("attempts", ctypes.c_int32),
        ("reserved", ctypes.c_int32),
        ("pos_error_m", ctypes.c_double),
        ("rot_error_rad", ctypes.c_double),
        ("residual", ctypes.c_double),
    ]


@dataclass(frozen=True)
class IkConfig:
    """Mirror of egohumanoid::IkConfig (cpp/include/egohumanoid/ik.hpp); defaults come from C++."""

    pos_tolerance_m: float  # success: position error <= this [m]
    rot_tolerance_rad: float  # ... and rotation error <= this [rad]
    pos_weight: float  # weight of position error in the cost [1/m]
    rot_weight: float  # weight of orientation error in the cost [1/rad]
    max_iterations: int  # total FK + Jacobian evaluations over all attempts
    max_attempts: int  # the seed's attempt + random restarts
    attempt_iterations: int  # iterations before an attempt restarts
    stall_window: int  # restart when the cost fell by less than stall_ratio over this many iterations
    stall_ratio: float
    damping_scale: float  # initial scale of |e|^2 in the LM damping
    damping_floor: float  # constant part of the LM damping
    restart_seed: int  # seed of the deterministic restart configurations
    closest_from_seed: bool  # unreachable: closest from the seed's branch (True) or over all restarts


@dataclass(frozen=True)
class IkResult:
    q: np.ndarray  # (7,) arm joints [rad], always within limits (the closest found when not ok)
    ok: bool  # converged within both tolerances
    status: int  # _lib.EGO_OK or _lib.EGO_UNREACHABLE
    iterations: int
    attempts: int
    pos_error_m: float
    rot_error_rad: float
    residual: float


_D = ctypes.POINTER(ctypes.c_double)
_int = ctypes.c_int
#: Typed handle (ego_robot_model*): no other handle kind can be passed where it is expected.
_RobotModelHandle = _lib.handle_type("ego_robot_model")

_C = _lib.Symbols(
    {
        "ego_robot_model_create": ([ctypes.c_char_p, ctypes.POINTER(_RobotModelHandle)], _int),
        "ego_robot_model_destroy": ([_RobotModelHandle], None),
        "ego_robot_model_fk": ([_RobotModelHandle, _D, _int, _D, _D, _D], _int),
        "ego_robot_model_joint_limits": ([_RobotModelHandle, _int, _D, _D, _D, _D, _int], _int),
        "ego_robot_model_has_hand_joints": ([_RobotModelHandle, ctypes.POINTER(_int)], _int),
        "ego_joint_name": ([_int, _int, ctypes.POINTER(ctypes.c_char_p)], _int),
        "ego_ik_config_default": ([ctypes.POINTER(_IkConfigC)], _int),
        "ego_robot_model_set_ik_config": ([_RobotModelHandle, ctypes.POINTER(_IkConfigC)], _int),
        "ego_robot_model_get_ik_config": ([_RobotModelHandle, ctypes.POINTER(_IkConfigC)], _int),
        "ego_robot_model_arm_ik": ([_RobotModelHandle, _int, _D, _D, _D, _D, ctypes.POINTER(_IkResultC)], _int),
    }
)


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(_D)


def _vector(x, n: int, what: str) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=np.float64)
    if a.shape != (n,):
        raise ValueError(f"{what} must have shape ({n},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what} has non-finite values")
    return a


def _side(side) -> int:
    try:
        return _SIDES[side]
    except (KeyError, TypeError):
        raise ValueError(f"side must be 'left' or 'right' (or 0/1), got {side!r}") from None


def joint_names(group: str = "body") -> tuple[str, ...]:
    """URDF joint names in SDK order: group 'body' (29) or 'hand' (14, left 7 then right 7)."""
    if group not in _GROUPS:
        raise ValueError(f"group must be 'body' or 'hand', got {group!r}")
    g, n = _GROUPS[group]
    out = ctypes.c_char_p()
    names = []
    for i in range(n):
        _lib.check(_C.ego_joint_name(g, i, ctypes.byref(out)), "ego_joint_name")
        names.append(out.value.decode())
    return tuple(names)


def default_ik_config() -> IkConfig:
    c = _IkConfigC()
    _lib.check(_C.ego_ik_config_default(ctypes.byref(c)), "ego_ik_config_default")
    return _config_from_c(c)


def _config_from_c(c: _IkConfigC) -> IkConfig:
    d = {f: getattr(c, f) for f, _ in _IkConfigC._fields_ if f != "reserved"}
    d["closest_from_seed"] = bool(d["closest_from_seed"])
    return IkConfig(**d)


class RobotModel(_lib.NativeHandle):
    """The project's G1 model loaded in C++ (URDF -> KDL). Close it, or use it as a context manager."""

    _DESTROY = (_C, "ego_robot_model_destroy")

    def __init__(self, urdf_path: str | Path = DEFAULT_URDF):
        self._h = _RobotModelHandle()
        path = Path(urdf_path)
        _lib.check(_C.ego_robot_model_create(str(path).encode(), ctypes.byref(self._h)), "ego_robot_model_create")
        self.urdf_path = path

    # -- lifetime ---------------------------------------------------------------------------------
    # -- kinematics -------------------------------------------------------------------------------
    def fk(self, q) -> dict[str, np.ndarray]:
        """KDL FK of the 29 body joints q (29,) or a batch (N, 29) [rad, SDK order].

        Returns {"left_ee", "right_ee", "head_camera"}: 4x4 (or (N, 4, 4)) poses in the pelvis frame.
        """
        a = np.ascontiguousarray(q, dtype=np.float64)
        single = a.ndim == 1
        batch = a[None, :] if single else a
        if batch.ndim != 2 or batch.shape[1] != NUM_BODY_JOINTS:
            raise ValueError(f"q must have shape (29,) or (N, 29), got {a.shape}")
        if not np.all(np.isfinite(batch)):
            raise ValueError("q has non-finite values")
        n = batch.shape[0]
        out = {k: np.empty((n, 4, 4)) for k in ("left_ee", "right_ee", "head_camera")}
        h = self._handle()
        for i in range(n):
            row = np.ascontiguousarray(batch[i])
            _lib.check(
                _C.ego_robot_model_fk(
                    h,
                    _ptr(row),
                    NUM_BODY_JOINTS,
                    _ptr(out["left_ee"][i]),
                    _ptr(out["right_ee"][i]),
                    _ptr(out["head_camera"][i]),
                ),
                "ego_robot_model_fk",
            )
        return {k: v[0] for k, v in out.items()} if single else out

    def arm_ik(self, side, target, seed=None, waist=None) -> IkResult:
        """IK for one arm: target 4x4 EE pose in the pelvis frame, seed (7,) = current arm joints
        (None: mid-range), waist (3,) held fixed (None: zero). Unreachable targets return the
        closest configuration with ok=False; bad input raises ValueError / NativeError."""
        s = _side(side)
        t = np.ascontiguousarray(target, dtype=np.float64)
        if t.shape != (4, 4):
            raise ValueError(f"target must be a 4x4 pose, got shape {t.shape}")
        seed_a = None if seed is None else _vector(seed, ARM_DOF, "seed")
        waist_a = None if waist is None else _vector(waist, 3, "waist")
        q = np.empty(ARM_DOF)
        r = _IkResultC()
        status = _C.ego_robot_model_arm_ik(
            self._handle(),
            s,
            _ptr(t),
            None if seed_a is None else _ptr(seed_a),
            None if waist_a is None else _ptr(waist_a),
            _ptr(q),
            ctypes.byref(r),
        )
        _lib.check(status, "ego_robot_model_arm_ik")  # errors raise; EGO_UNREACHABLE is a result
        return IkResult(
            q=q,
            ok=status == _lib.EGO_OK,
            status=status,
            iterations=r.iterations,
            attempts=r.attempts,
            pos_error_m=r.pos_error_m,
            rot_error_rad=r.rot_error_rad,
            residual=r.residual,
        )

    # -- model facts ------------------------------------------------------------------------------
    def joint_limits(self, group: str = "body") -> dict[str, np.ndarray]:
        """{"lower", "upper"} [rad], {"velocity"} [rad/s], {"effort"} [N m] per joint in SDK order."""
        if group not in _GROUPS:
            raise ValueError(f"group must be 'body' or 'hand', got {group!r}")
        g, n = _GROUPS[group]
        out = {k: np.empty(n) for k in ("lower", "upper", "velocity", "effort")}
        _lib.check(
            _C.ego_robot_model_joint_limits(
                self._handle(), g, _ptr(out["lower"]), _ptr(out["upper"]), _ptr(out["velocity"]), _ptr(out["effort"]), n
            ),
            "ego_robot_model_joint_limits",
        )
        return out

    @property
    def has_hand_joints(self) -> bool:
        v = ctypes.c_int()
        _lib.check(
            _C.ego_robot_model_has_hand_joints(self._handle(), ctypes.byref(v)), "ego_robot_model_has_hand_joints"
        )
        return bool(v.value)

    @property
    def ik_config(self) -> IkConfig:
        c = _IkConfigC()
        _lib.check(_C.ego_robot_model_get_ik_config(self._handle(), ctypes.byref(c)), "ego_robot_model_get_ik_config")
        return _config_from_c(c)

    def set_ik_config(self, config: IkConfig) -> None:
        """Applies to both arms. Raises NativeError (EGO_ERR_ARG) for invalid values."""
        d = asdict(config)
        d["closest_from_seed"] = int(bool(d["closest_from_seed"]))
        c = _IkConfigC(**d)
        _lib.check(_C.ego_robot_model_set_ik_config(self._handle(), ctypes.byref(c)), "ego_robot_model_set_ik_config")
