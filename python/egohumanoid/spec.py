"""The unified action space (config/action_space.yaml), loaded once.

Layout of one 18-D float32 action at 20 Hz::

    [0:6]   left wrist delta  (dx, dy, dz, rx, ry, rz)   translation in the wrist frame at t [m],
    [6:12]  right wrist delta (dx, dy, dz, rx, ry, rz)   rotation vector (SO(3) log) [rad]
    [12:15] locomotion bins (vx, vy, yaw) in {-1, 0, +1}
    [15:17] grippers (left, right) in {0 open, 1 closed}
    [17]    delta height [m]

With ``T_t`` a wrist pose in the base frame, ``D_t = inv(T_t) @ T_(t+1)``; execution is
``T_(t+1) = T_t @ D_t``. The C++ constants (cpp/include/egohumanoid/generated/action_spec.hpp) are
generated from this module by ``egohumanoid model generate``; the two are checked against each other
across the C ABI in the tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import yaml

from egohumanoid.paths import config_path

with open(config_path("action_space.yaml")) as _f:
    _SPEC = yaml.safe_load(_f)

ACTION_DIM: int = int(_SPEC["dim"])
CHUNK_LENGTH: int = int(_SPEC["chunk_length"])
RATE_HZ: float = float(_SPEC["rate_hz"])
STEP_PERIOD_S: float = 1.0 / RATE_HZ
QUATERNION_ORDER: str = _SPEC["quaternion_order"]

_F = _SPEC["fields"]
LEFT_WRIST = slice(_F["left_wrist_delta"]["start"], _F["left_wrist_delta"]["stop"])
RIGHT_WRIST = slice(_F["right_wrist_delta"]["start"], _F["right_wrist_delta"]["stop"])
WRISTS = (LEFT_WRIST, RIGHT_WRIST)
LOCOMOTION = slice(_F["locomotion"]["start"], _F["locomotion"]["stop"])
GRIPPER = slice(_F["gripper"]["start"], _F["gripper"]["stop"])
DELTA_HEIGHT = _F["delta_height"]["start"]

#: Indices of the discrete dimensions (locomotion bins and grippers).
DISCRETE_DIMS: tuple[int, ...] = tuple(range(LOCOMOTION.start, LOCOMOTION.stop)) + tuple(
    range(GRIPPER.start, GRIPPER.stop)
)
#: Per-dimension names, e.g. "left_wrist_delta.dx".
ACTION_NAMES: tuple[str, ...] = tuple(
    f"{field}.{n}" for field, d in sorted(_F.items(), key=lambda kv: kv[1]["start"]) for n in d["names"]
)
assert len(ACTION_NAMES) == ACTION_DIM


@dataclass(frozen=True)
class LocomotionVelocity:
    """Bin -> velocity mapping [m/s, rad/s]."""

    vx_forward_m_s: float = float(_SPEC["locomotion_velocity"]["vx_forward_m_s"])
    vx_backward_m_s: float = float(_SPEC["locomotion_velocity"]["vx_backward_m_s"])
    vy_m_s: float = float(_SPEC["locomotion_velocity"]["vy_m_s"])
    yaw_rad_s: float = float(_SPEC["locomotion_velocity"]["yaw_rad_s"])

    def to_velocity(self, bins: np.ndarray) -> np.ndarray:
        """(..., 3) bins in {-1, 0, 1} -> (..., 3) (vx, vy, yaw_rate)."""
        b = np.asarray(bins, dtype=np.float64)
        vx = np.where(b[..., 0] > 0, self.vx_forward_m_s, np.where(b[..., 0] < 0, -self.vx_backward_m_s, 0.0))
        return np.stack([vx, b[..., 1] * self.vy_m_s, b[..., 2] * self.yaw_rad_s], axis=-1)


def empty_actions(n: int) -> np.ndarray:
    """(n, ACTION_DIM) float32 zeros: no motion, grippers open."""
    return np.zeros((n, ACTION_DIM), dtype=np.float32)


def validate_actions(actions: np.ndarray) -> np.ndarray:
    """Check shape, finiteness and discrete values; return float32 (T, 18). Raises ValueError."""
    a = np.asarray(actions)
    if a.ndim != 2 or a.shape[1] != ACTION_DIM:
        raise ValueError(f"actions must have shape (T, {ACTION_DIM}), got {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise ValueError(f"actions contain a non-finite value at step {bad[0]}, dimension {ACTION_NAMES[bad[1]]}")
    loco = a[:, LOCOMOTION]
    if not np.all(np.isin(loco, (-1, 0, 1))):
        raise ValueError("locomotion bins must be -1, 0 or +1")
    if not np.all(np.isin(a[:, GRIPPER], (0, 1))):
        raise ValueError("gripper values must be 0 (open) or 1 (closed)")
    return a.astype(np.float32, copy=False)
