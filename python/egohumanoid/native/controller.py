"""The controller's control loop in lock-step, in this process, through the C ABI (cpp/capi/ego_controller.h).

The very C++ code of the lock-step controller process (``ego_controller --clock sim``): ``Controller``,
``ControlLoop`` on the simulator's clock, the LCM bridge's input checks and clock gate; only LCM is
gone. One control period at simulated time ``t`` [us], in the order the process receives them::

    from egohumanoid.native.controller import LockstepController

    with LockstepController() as ctl:                 # config/controller.yaml
        ctl.push_state(t, robot_state)                # FakeRobot.state() (q, dq, tau, hand_q, ...)
        ctl.push_chunk(seq, t_obs, t_obs, chunk)      # when a chunk is due at t (sim/lockstep.py)
        cmd = ctl.step(t)                             # None, or (joint command dict, locomotion dict)
        ctl.status(t)["mode_name"]

The joint command dict has the ``joint_command_t`` fields (timestamp_us, seq, q, dq, kp, kd, hand_q,
hand_kp, hand_kd), the locomotion dict those of ``locomotion_command_t``; arrays are float64 (what
LCM carries: no rounding). One thread at a time per handle.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from egohumanoid import spec
from egohumanoid.native import _lib
from egohumanoid.paths import CONFIG_DIR, REPO_ROOT

NB, NH = 29, 14  # body joints (SDK order), hand joints (left 7, right 7): the structs of ego_controller.h
_DB, _DH = ctypes.c_double * NB, ctypes.c_double * NH


class _StateC(ctypes.Structure):
    _fields_ = [
        ("timestamp_us", ctypes.c_int64),
        ("q", _DB),
        ("dq", _DB),
        ("tau", _DB),
        ("hand_q", _DH),
        ("hand_dq", _DH),
        ("base_pos", ctypes.c_double * 3),
        ("base_quat", ctypes.c_double * 4),
        ("base_lin_vel", ctypes.c_double * 3),
        ("base_ang_vel", ctypes.c_double * 3),
    ]


class _JointC(ctypes.Structure):
    _fields_ = [
        ("timestamp_us", ctypes.c_int64),
        ("seq", ctypes.c_int64),
        ("q", _DB),
        ("dq", _DB),
        ("kp", _DB),
        ("kd", _DB),
        ("hand_q", _DH),
        ("hand_kp", _DH),
        ("hand_kd", _DH),
    ]


class _LocoC(ctypes.Structure):
    _fields_ = [
        ("timestamp_us", ctypes.c_int64),
        ("seq", ctypes.c_int64),
        ("vx", ctypes.c_double),
        ("vy", ctypes.c_double),
        ("yaw_rate", ctypes.c_double),
        ("base_height", ctypes.c_double),
    ]


_I64_FIELDS = (
    "mode_since_us",
    "cycles",
    "overruns",
    "chunks_received",
    "chunks_accepted",
    "reject_stale",
    "reject_nonfinite",
    "reject_shape",
    "reject_bounds",
    "messages_rejected",
    "chunks_superseded",
    "states_out_of_order",
    "ik_unreachable",
    "active_chunk_seq",
    "last_chunk_age_us",
    "state_age_us",
    "error_count",
    "last_error_us",
)


class _StatusC(ctypes.Structure):
    _fields_ = [
        ("timestamp_us", ctypes.c_int64),
        ("mode", ctypes.c_int32),
        ("reserved", ctypes.c_int32),
        *((f, ctypes.c_int64) for f in _I64_FIELDS),
        ("cycle_mean_us", ctypes.c_double),
        ("cycle_p99_us", ctypes.c_double),
        ("cycle_max_us", ctypes.c_double),
        ("mode_name", ctypes.c_char * 16),
        ("mode_reason", ctypes.c_char * 160),
        ("last_error", ctypes.c_char * 160),
    ]


_Handle = _lib.handle_type("ego_controller")
_I = ctypes.POINTER(ctypes.c_int)
_I64 = ctypes.POINTER(ctypes.c_int64)
_F = ctypes.POINTER(ctypes.c_float)
_int, _i64 = ctypes.c_int, ctypes.c_int64


def _check_struct_sizes(c: _lib.Symbols) -> None:
    sizes = (ctypes.c_int * 4)()
    _lib.check(c.ego_controller_struct_sizes(sizes, 4), "ego_controller_struct_sizes")
    mine = [ctypes.sizeof(t) for t in (_StateC, _JointC, _LocoC, _StatusC)]
    if list(sizes) != mine:
        raise _lib.NativeLibraryMissing(
            f"ego_controller.h struct sizes {list(sizes)} differ from the Python mirror {mine}: "
            "rebuild the library (make build) or update python/egohumanoid/native/controller.py"
        )


_C = _lib.Symbols(
    {
        "ego_controller_struct_sizes": ([_I, _int], _int),
        "ego_controller_create": ([ctypes.c_char_p, ctypes.c_char_p, ctypes.POINTER(_Handle)], _int),
        "ego_controller_destroy": ([_Handle], None),
        "ego_controller_period_us": ([_Handle, _I64], _int),
        "ego_controller_push_state": ([_Handle, ctypes.POINTER(_StateC)], _int),
        "ego_controller_push_chunk": ([_Handle, _i64, _i64, _i64, ctypes.c_float, _int, _int, _F], _int),
        "ego_controller_push_operator": ([_Handle, _i64, _int], _int),
        "ego_controller_step": ([_Handle, _i64, ctypes.POINTER(_JointC), ctypes.POINTER(_LocoC), _I], _int),
        "ego_controller_status_get": ([_Handle, _i64, ctypes.POINTER(_StatusC)], _int),
    },
    after=_check_struct_sizes,
)

#: Operator commands (operator_command_t's constants).
START, HOLD, ESTOP, RESET = 1, 2, 3, 4
_JOINT_ARRAYS = ("q", "dq", "kp", "kd", "hand_q", "hand_kp", "hand_kd")
_STATE_ARRAYS = (
    ("q", NB),
    ("dq", NB),
    ("tau", NB),
    ("hand_q", NH),
    ("hand_dq", NH),
    ("base_pos", 3),
    ("base_quat", 4),
    ("base_lin_vel", 3),
    ("base_ang_vel", 3),
)


#: The state's doubles follow its timestamp without padding, in _STATE_ARRAYS order (one copy per state).
_STATE_DOUBLES = sum(n for _, n in _STATE_ARRAYS)
assert ctypes.sizeof(_StateC) == _StateC.q.offset + 8 * _STATE_DOUBLES


def _fill(dst, values, n: int, name: str) -> None:
    a = np.ascontiguousarray(values, dtype=np.float64).reshape(-1)
    if a.size != n:
        raise ValueError(f"robot state {name} has {a.size} entries, expected {n}")
    ctypes.memmove(dst, a.ctypes.data, 8 * n)


class LockstepController(_lib.NativeHandle):
    """One controller on a simulator clock; see the module docstring."""

    _DESTROY = (_C, "ego_controller_destroy")

    def __init__(self, config: str | Path = CONFIG_DIR / "controller.yaml", urdf: str | Path | None = None):
        """``urdf``: the robot model (default: the config's ``model.urdf``, relative to the repository root)."""
        self._h = _Handle()
        if urdf is None:
            from egohumanoid.native.controller_config import load_controller_config

            urdf = Path(load_controller_config(config).model.urdf)
            urdf = urdf if urdf.is_absolute() else REPO_ROOT / urdf
        _lib.check(
            _C.ego_controller_create(str(config).encode(), str(urdf).encode(), ctypes.byref(self._h)),
            "ego_controller_create",
        )
        self._state, self._jc, self._lc = _StateC(), _JointC(), _LocoC()
        # numpy views, made once: of the command struct's arrays (as_array per field and step costs more
        # than the copy) and of the state struct's doubles (filled in place)
        self._jc_views = {f: np.ctypeslib.as_array(getattr(self._jc, f)) for f in _JOINT_ARRAYS}
        self._state_doubles = np.frombuffer(
            (ctypes.c_double * _STATE_DOUBLES).from_address(ctypes.addressof(self._state) + _StateC.q.offset),
            dtype=np.float64,
        )
        self._produced = ctypes.c_int(0)
        p = ctypes.c_int64(0)
        _lib.check(_C.ego_controller_period_us(self._h, ctypes.byref(p)), "ego_controller_period_us")
        self.period_us = int(p.value)

    def push_state(self, timestamp_us: int, state: dict) -> bool:
        """Hand a robot state (``FakeRobot.state()``'s keys) to the next cycle; False when the input
        checks refused it (counted in the status' ``messages_rejected``, the reason in ``last_error``)."""
        s = self._state
        s.timestamp_us = int(timestamp_us)
        parts = [np.asarray(state[name], dtype=np.float64).reshape(-1) for name, _ in _STATE_ARRAYS]
        try:
            np.concatenate(parts, out=self._state_doubles)  # into the struct, in _STATE_ARRAYS order
        except ValueError:  # not as many doubles as the struct holds: name the wrong array
            for name, n in _STATE_ARRAYS:
                _fill(getattr(s, name), state[name], n, name)
            raise
        return (
            _lib.check(_C.ego_controller_push_state(self._handle(), ctypes.byref(s)), "ego_controller_push_state")
            == _lib.EGO_OK
        )

    def push_chunk(
        self,
        seq: int,
        obs_timestamp_us: int,
        publish_timestamp_us: int,
        actions: np.ndarray,
        step_period_s: float = spec.STEP_PERIOD_S,
    ) -> bool:
        """Hand an action chunk (num_steps x 18, as float32 on the wire) to the next cycle; False when its
        shape or step period is refused (as the LCM bridge refuses them)."""
        a = np.ascontiguousarray(actions, dtype=np.float32)
        if a.ndim != 2:
            raise ValueError(f"actions must be (num_steps, {spec.ACTION_DIM}), got shape {a.shape}")
        st = _C.ego_controller_push_chunk(
            self._handle(),
            int(seq),
            int(obs_timestamp_us),
            int(publish_timestamp_us),
            float(step_period_s),
            int(a.shape[0]),
            int(a.shape[1]),
            a.ctypes.data_as(_F),
        )
        return _lib.check(st, "ego_controller_push_chunk") == _lib.EGO_OK

    def push_operator(self, timestamp_us: int, action: int) -> bool:
        st = _C.ego_controller_push_operator(self._handle(), int(timestamp_us), int(action))
        return _lib.check(st, "ego_controller_push_operator") == _lib.EGO_OK

    def step(self, t_us: int) -> tuple[dict, dict] | None:
        """The simulator's clock tick at ``t_us``: every cycle due by then runs; the newest (joint,
        locomotion) commands, or None when no cycle produced any (no state yet, not a deadline, or a
        tick the clock gate refused)."""
        st = _C.ego_controller_step(
            self._handle(), int(t_us), ctypes.byref(self._jc), ctypes.byref(self._lc), ctypes.byref(self._produced)
        )
        _lib.check(st, "ego_controller_step")
        if not self._produced.value:
            return None
        j, lo = self._jc, self._lc
        joint = {"timestamp_us": int(j.timestamp_us), "seq": int(j.seq)}
        for f, v in self._jc_views.items():
            joint[f] = v.copy()
        loco = {
            "timestamp_us": int(lo.timestamp_us),
            "seq": int(lo.seq),
            "vx": float(lo.vx),
            "vy": float(lo.vy),
            "yaw_rate": float(lo.yaw_rate),
            "base_height": float(lo.base_height),
        }
        return joint, loco

    def status(self, t_us: int) -> dict:
        """The status the controller process would publish at ``t_us`` (controller_status_t's fields)."""
        s = _StatusC()
        _lib.check(
            _C.ego_controller_status_get(self._handle(), int(t_us), ctypes.byref(s)), "ego_controller_status_get"
        )
        out = {
            "timestamp_us": int(s.timestamp_us),
            "mode": int(s.mode),
            **{f: int(getattr(s, f)) for f in _I64_FIELDS},
            "cycle_mean_us": s.cycle_mean_us,
            "cycle_p99_us": s.cycle_p99_us,
            "cycle_max_us": s.cycle_max_us,
        }
        for f in ("mode_name", "mode_reason", "last_error"):
            out[f] = getattr(s, f).decode("utf-8", "replace")
        out["chunks_rejected"] = (
            out["reject_stale"] + out["reject_nonfinite"] + out["reject_shape"] + out["reject_bounds"]
        )
        return out
