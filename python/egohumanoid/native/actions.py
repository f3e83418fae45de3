"""The controller's chunk blender and action integrator through the C ABI (numpy in, numpy out).

The very same C++ code runs in the controller (cpp/include/egohumanoid/{blender,integrator}.hpp),
so Python tools (alignment checks, tests, replays) see exactly what the robot would do::

    from egohumanoid.native.actions import Blender, Integrator, integrate_deltas

    with Blender() as b:
        res = b.submit(chunk_50x18, seq=1, t_obs_us=0, t_now_us=130_000)   # SubmitResult
        step = b.next_action(t_now_us=130_000)                             # StepAction

    left, right, heights, clamps = integrate_deltas(T_left0, T_right0, actions_Tx18)

Poses are 4x4 homogeneous matrices in the base (pelvis) frame; times are int microseconds.
Handles are for one thread at a time; close them or use them as context managers.
"""

from __future__ import annotations

import ctypes
import dataclasses
from dataclasses import dataclass, field

import numpy as np

from egohumanoid import spec
from egohumanoid.native import _lib
from egohumanoid.native._actions_abi import (  # noqa: F401 - REJECT_NONE, NUM_*: part of this module's interface
    _C,
    _D,
    _F,
    _I,
    _I64,
    NUM_BLENDER_COUNTERS,
    NUM_REJECT_REASONS,
    REJECT_NONE,
    _BlenderConfigC,
    _BlenderHandle,
    _IntegratorConfigC,
    _IntegratorHandle,
    _IntegratorOutputC,
)

ACTION_DIM = spec.ACTION_DIM


def reject_reason_name(code: int) -> str:
    """'none', 'shape', 'stale', 'future', 'too_old', 'step_period', 'nonfinite', 'discrete',
    'wrist_translation', 'wrist_rotation', 'height' (or 'unknown')."""
    return _C.ego_reject_reason_name(int(code)).decode()


def _pose(T, what: str) -> np.ndarray:
    a = np.ascontiguousarray(T, dtype=np.float64)
    if a.shape != (4, 4):
        raise ValueError(f"{what} must be a 4x4 pose, got shape {a.shape}")
    return a


# --- blender --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BlenderConfig:
    """Mirror of egohumanoid::BlenderConfig + ChunkRules (cpp/include/egohumanoid/{blender,chunk}.hpp).
    Defaults come from C++ (``BlenderConfig.default()``)."""

    chunk_length: int  # required actions per chunk
    max_overlap: int  # cap on the blend length m [steps]; 1 disables blending
    step_period_s: float  # required step period and grid period [s]
    step_period_tolerance_s: float  # [s]
    max_wrist_translation_m: float  # per step, per wrist [m]
    max_wrist_rotation_rad: float  # per step, per wrist [rad]
    max_delta_height_m: float  # per step [m]
    discrete_tolerance: float  # accepted |value - allowed value| (snapped)
    max_obs_age_us: int  # t_now - t_obs beyond this: rejected [us]
    future_tolerance_us: int  # t_obs beyond t_now + this: rejected [us]

    @staticmethod
    def default() -> BlenderConfig:
        c = _BlenderConfigC()
        _lib.check(_C.ego_blender_default_config(ctypes.byref(c)), "ego_blender_default_config")
        return BlenderConfig(**{f: getattr(c, f) for f, _ in _BlenderConfigC._fields_})

    @staticmethod
    def from_controller_yaml(path) -> BlenderConfig:
        """The blender the controller builds from its config file's ``chunk`` section
        (config/controller.yaml, read by :func:`egohumanoid.native.controller_config.load_controller_config`;
        cpp/src/loop/controller.cpp ``blender_config``): the controller's values, its defaults for keys
        the file does not set; the rules the controller does not configure keep the C++ defaults."""
        from egohumanoid.native.controller_config import load_controller_config

        c = load_controller_config(path).chunk
        return dataclasses.replace(
            BlenderConfig.default(),
            max_overlap=c.max_overlap,
            max_wrist_translation_m=c.max_wrist_translation_m,
            max_wrist_rotation_rad=c.max_wrist_rotation_rad,
            max_delta_height_m=c.max_delta_height_m,
            # int64_t(ms * 1000.0), as the controller converts (truncation toward zero)
            max_obs_age_us=int(c.max_age_ms * 1000.0),
            future_tolerance_us=int(c.max_future_ms * 1000.0),
        )

    def _to_c(self) -> _BlenderConfigC:
        return _BlenderConfigC(**dataclasses.asdict(self))


@dataclass(frozen=True)
class SubmitResult:
    accepted: bool
    reason: str  # 'none' when accepted
    reason_code: int
    k: int  # actions dropped for latency (accepted chunks)
    m: int  # blend length used
    message: str  # the C++ explanation when rejected


@dataclass(frozen=True)
class StepAction:
    available: bool  # False: no plan covers the time (the controller holds)
    new_step: bool  # True the first time this grid step is returned
    step: int  # grid step index
    action: np.ndarray = field(repr=False)  # (18,) float32, valid when available


class Blender(_lib.NativeHandle):
    """egohumanoid::ChunkBlender (see blender.hpp for the grid, drop and blend rules)."""

    _DESTROY = (_C, "ego_blender_destroy")

    def __init__(self, config: BlenderConfig | None = None):
        self._h = None
        self.config = config or BlenderConfig.default()
        self._h = _BlenderHandle()
        c = self.config._to_c()
        _lib.check(_C.ego_blender_create(ctypes.byref(c), ctypes.byref(self._h)), "ego_blender_create")

    def submit(
        self, actions, *, seq: int, t_obs_us: int, t_now_us: int, step_period_s: float | None = None
    ) -> SubmitResult:
        """Offer one chunk (num_steps, action_dim) float32; rejection is a result, not an exception."""
        a = np.ascontiguousarray(actions, dtype=np.float32)
        if a.ndim != 2:
            raise ValueError(f"actions must be 2-D (num_steps, {ACTION_DIM}), got shape {a.shape}")
        period = self.config.step_period_s if step_period_s is None else float(step_period_s)
        reason, k, m = ctypes.c_int(), ctypes.c_int64(), ctypes.c_int()
        st = _C.ego_blender_submit(
            self._handle(),
            int(seq),
            int(t_obs_us),
            period,
            a.shape[0],
            a.shape[1],
            a.ctypes.data_as(_F),
            int(t_now_us),
            ctypes.byref(reason),
            ctypes.byref(k),
            ctypes.byref(m),
        )
        _lib.check(st, "ego_blender_submit")  # errors raise; EGO_REJECTED is a result
        msg = _lib.last_error() if st == _lib.EGO_REJECTED else ""
        return SubmitResult(st == _lib.EGO_OK, reject_reason_name(reason.value), reason.value, k.value, m.value, msg)

    def next_action(self, t_now_us: int) -> StepAction:
        out = np.zeros(ACTION_DIM, dtype=np.float32)
        avail, new, step = ctypes.c_int(), ctypes.c_int(), ctypes.c_int64()
        _lib.check(
            _C.ego_blender_next_action(
                self._handle(),
                int(t_now_us),
                out.ctypes.data_as(_F),
                ctypes.byref(avail),
                ctypes.byref(new),
                ctypes.byref(step),
            ),
            "ego_blender_next_action",
        )
        return StepAction(bool(avail.value), bool(new.value), step.value, out)

    def plan(self) -> tuple[int, np.ndarray]:
        """(first grid step, (n, 18) float32 copy of the executing plan)."""
        n, first = ctypes.c_int(), ctypes.c_int64()
        buf = np.zeros((self.config.chunk_length, ACTION_DIM), dtype=np.float32)
        _lib.check(
            _C.ego_blender_plan(
                self._handle(), buf.ctypes.data_as(_F), buf.shape[0], ctypes.byref(n), ctypes.byref(first)
            ),
            "ego_blender_plan",
        )
        return first.value, buf[: n.value].copy()

    def counters(self) -> dict[str, int]:
        """received, accepted, rejected, blended, reanchored, exhausted, skipped_steps, last_seq, last_k,
        last_m, and rejected_<reason> for every reason."""
        buf = (ctypes.c_int64 * NUM_BLENDER_COUNTERS)()
        _lib.check(_C.ego_blender_counters(self._handle(), buf, NUM_BLENDER_COUNTERS), "ego_blender_counters")
        keys = [
            "received",
            "accepted",
            "rejected",
            "blended",
            "reanchored",
            "exhausted",
            "skipped_steps",
            "last_seq",
            "last_k",
            "last_m",
        ]
        d = dict(zip(keys, list(buf)[:10]))
        for code in range(1, NUM_REJECT_REASONS):
            d[f"rejected_{reject_reason_name(code)}"] = buf[10 + code]
        return d

    def reset(self) -> None:
        _lib.check(_C.ego_blender_reset(self._handle()), "ego_blender_reset")


# --- integrator -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class IntegratorConfig:
    """Mirror of egohumanoid::IntegratorConfig (cpp/include/egohumanoid/integrator.hpp).
    Defaults come from C++ (``IntegratorConfig.default()``); use ``unbounded()`` for pure integration."""

    left_workspace_min_m: tuple[float, float, float]  # wrist position box in the base frame [m]
    left_workspace_max_m: tuple[float, float, float]
    right_workspace_min_m: tuple[float, float, float]
    right_workspace_max_m: tuple[float, float, float]
    height_min_m: float  # base height target range [m]
    height_max_m: float
    vx_forward_m_s: float  # bin -> velocity
    vx_backward_m_s: float  # magnitude
    vy_m_s: float
    yaw_rate_rad_s: float
    left_open_rad: tuple[float, ...]  # Dex3 postures, SDK order [rad]
    left_closed_rad: tuple[float, ...]
    right_open_rad: tuple[float, ...]
    right_closed_rad: tuple[float, ...]
    gripper_threshold: float  # gripper >= this: closed

    @staticmethod
    def default() -> IntegratorConfig:
        c = _IntegratorConfigC()
        _lib.check(_C.ego_integrator_default_config(ctypes.byref(c)), "ego_integrator_default_config")
        d = {}
        for f, _t in _IntegratorConfigC._fields_:
            v = getattr(c, f)
            d[f] = tuple(v) if isinstance(v, ctypes.Array) else v
        return IntegratorConfig(**d)

    @staticmethod
    def from_controller_yaml(path) -> IntegratorConfig:
        """The integrator the controller builds from its config file (config/controller.yaml's
        ``workspace`` and ``locomotion`` sections; cpp/src/loop/controller.cpp ``integrator_config``):
        the controller's values, the C++ defaults for what it does not configure (the Dex3 postures, the
        gripper threshold). ``default()`` is the C++ struct's own defaults, which differ (another box,
        heights 0.55-0.8 m)."""
        from egohumanoid.native.controller_config import load_controller_config

        c = load_controller_config(path)
        w, lo = c.workspace, c.locomotion
        return dataclasses.replace(
            IntegratorConfig.default(),
            left_workspace_min_m=tuple(w.left_min_m),
            left_workspace_max_m=tuple(w.left_max_m),
            right_workspace_min_m=tuple(w.right_min_m),
            right_workspace_max_m=tuple(w.right_max_m),
            height_min_m=lo.min_base_height_m,
            height_max_m=lo.max_base_height_m,
            vx_forward_m_s=lo.vx_forward_m_s,
            vx_backward_m_s=lo.vx_backward_m_s,
            vy_m_s=lo.vy_m_s,
            yaw_rate_rad_s=lo.yaw_rad_s,
        )

    @staticmethod
    def unbounded() -> IntegratorConfig:
        """Defaults without workspace or height clamping."""
        inf = float("inf")
        return dataclasses.replace(
            IntegratorConfig.default(),
            left_workspace_min_m=(-inf,) * 3,
            left_workspace_max_m=(inf,) * 3,
            right_workspace_min_m=(-inf,) * 3,
            right_workspace_max_m=(inf,) * 3,
            height_min_m=-inf,
            height_max_m=inf,
        )

    def _to_c(self) -> _IntegratorConfigC:
        c = _IntegratorConfigC()
        for f, t in _IntegratorConfigC._fields_:
            v = getattr(self, f)
            if isinstance(v, tuple):
                if len(v) != t._length_:
                    raise ValueError(f"IntegratorConfig.{f} needs {t._length_} values, got {len(v)}")
                setattr(c, f, t(*v))
            else:
                setattr(c, f, v)
        return c


@dataclass(frozen=True)
class IntegratorStep:
    left_wrist: np.ndarray  # (4, 4) target, base frame
    right_wrist: np.ndarray
    height_m: float
    velocity: np.ndarray  # (3,) vx [m/s], vy [m/s], yaw rate [rad/s]
    hand_q_rad: np.ndarray  # (14,) left 7 then right 7
    left_closed: bool
    right_closed: bool
    left_clamped: bool
    right_clamped: bool
    height_clamped: bool


class Integrator(_lib.NativeHandle):
    """egohumanoid::ActionIntegrator: wrist targets T <- T * D(delta), workspace/height clamps, bins ->
    velocity, grippers -> Dex3 postures."""

    _DESTROY = (_C, "ego_integrator_destroy")

    def __init__(self, config: IntegratorConfig | None = None):
        self._h = None
        self.config = config or IntegratorConfig.default()
        self._h = _IntegratorHandle()
        c = self.config._to_c()
        _lib.check(_C.ego_integrator_create(ctypes.byref(c), ctypes.byref(self._h)), "ego_integrator_create")

    def reset(self, left_wrist, right_wrist, height_m: float) -> None:
        """Re-anchor the targets to measured poses (4x4, base frame); hands open."""
        L, R = _pose(left_wrist, "left_wrist"), _pose(right_wrist, "right_wrist")
        _lib.check(
            _C.ego_integrator_reset(self._handle(), L.ctypes.data_as(_D), R.ctypes.data_as(_D), float(height_m)),
            "ego_integrator_reset",
        )

    def step(self, action) -> IntegratorStep:
        a = np.ascontiguousarray(action, dtype=np.float64)
        if a.shape != (ACTION_DIM,):
            raise ValueError(f"action must have shape ({ACTION_DIM},), got {a.shape}")
        o = _IntegratorOutputC()
        _lib.check(_C.ego_integrator_step(self._handle(), a.ctypes.data_as(_D), ctypes.byref(o)), "ego_integrator_step")
        return IntegratorStep(
            np.array(o.left_wrist).reshape(4, 4),
            np.array(o.right_wrist).reshape(4, 4),
            o.height_m,
            np.array(o.velocity),
            np.array(o.hand_q_rad),
            bool(o.left_closed),
            bool(o.right_closed),
            bool(o.left_clamped),
            bool(o.right_clamped),
            bool(o.height_clamped),
        )

    def integrate(self, left0, right0, actions, height0_m: float = 0.0):
        """Integrate (T, 18) actions from the initial poses with this config (clamps included), without
        touching this handle's state. Returns (left (T+1, 4, 4), right (T+1, 4, 4), heights (T+1,),
        number of steps in which a clamp fired)."""
        L, R = _pose(left0, "left0"), _pose(right0, "right0")
        a = np.ascontiguousarray(actions, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != ACTION_DIM:
            raise ValueError(f"actions must have shape (T, {ACTION_DIM}), got {a.shape}")
        n = a.shape[0]
        left = np.zeros((n + 1, 4, 4))
        right = np.zeros((n + 1, 4, 4))
        heights = np.zeros(n + 1)
        clamps = ctypes.c_int()
        _lib.check(
            _C.ego_integrator_integrate(
                self._handle(),
                L.ctypes.data_as(_D),
                R.ctypes.data_as(_D),
                float(height0_m),
                a.ctypes.data_as(_D),
                n,
                left.ctypes.data_as(_D),
                right.ctypes.data_as(_D),
                heights.ctypes.data_as(_D),
                ctypes.byref(clamps),
            ),
            "ego_integrator_integrate",
        )
        return left, right, heights, clamps.value


def integrate_deltas(left0, right0, actions, height0_m: float = 0.0, config: IntegratorConfig | None = None):
    """One-shot batch integration (default: no workspace or height clamping, so the result is the pure
    T_(t+1) = T_t @ D_t chain). Returns (left (T+1, 4, 4), right (T+1, 4, 4), heights (T+1,), clamps)."""
    with Integrator(config or IntegratorConfig.unbounded()) as integ:
        return integ.integrate(left0, right0, actions, height0_m)
