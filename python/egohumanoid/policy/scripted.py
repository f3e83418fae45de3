"""``scripted:NAME``: hand-written action sequences for tests and the demo.

Motions are written in the base frame and turned into the spec's wrist-frame deltas with the
wrist orientations of the first observation (the scripts never rotate the wrists, so the
orientation stays the same). Translation profiles are minimum-jerk. Names: reach, walk, turn,
squat, grasp, demo.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable

import numpy as np

from egohumanoid import spec
from egohumanoid.policy.base import Observation, PolicyUnavailable
from egohumanoid.policy.sequence import SequencePolicy

STEP_S = spec.STEP_PERIOD_S


def _min_jerk_increments(n: int) -> np.ndarray:
    """(n,) increments of a minimum-jerk profile from 0 to 1 over n steps (sum 1)."""
    s = np.linspace(0.0, 1.0, n + 1)
    p = 10 * s**3 - 15 * s**4 + 6 * s**5
    return np.diff(p)


class Script:
    """Builds a (T, 18) action sequence. ``rot`` are the wrists' rotations in the base frame."""

    def __init__(self, rot_left: np.ndarray, rot_right: np.ndarray):
        self.rot = (np.asarray(rot_left), np.asarray(rot_right))
        self.rows: list[np.ndarray] = []
        self.grip = np.zeros(2, dtype=np.float32)

    def _blank(self, n: int) -> np.ndarray:
        a = np.zeros((n, spec.ACTION_DIM), dtype=np.float32)
        a[:, spec.GRIPPER] = self.grip
        return a

    def hold(self, seconds: float) -> Script:
        self.rows.append(self._blank(max(1, int(round(seconds / STEP_S)))))
        return self

    def move(self, seconds: float, left_m=(0, 0, 0), right_m=(0, 0, 0)) -> Script:
        """Translate the wrists by these base-frame displacements [m] over ``seconds``."""
        n = max(1, int(round(seconds / STEP_S)))
        a = self._blank(n)
        inc = _min_jerk_increments(n)[:, None]
        for h, (sl, d) in enumerate(((spec.LEFT_WRIST, left_m), (spec.RIGHT_WRIST, right_m))):
            d_wrist = self.rot[h].T @ np.asarray(d, dtype=float)  # base-frame -> wrist-frame translation
            a[:, sl.start : sl.start + 3] = inc * d_wrist
        self.rows.append(a)
        return self

    def loco(self, seconds: float, vx: int = 0, vy: int = 0, yaw: int = 0) -> Script:
        a = self._blank(max(1, int(round(seconds / STEP_S))))
        a[:, spec.LOCOMOTION] = (vx, vy, yaw)
        self.rows.append(a)
        return self

    def height(self, seconds: float, dz_m: float) -> Script:
        n = max(1, int(round(seconds / STEP_S)))
        a = self._blank(n)
        a[:, spec.DELTA_HEIGHT] = _min_jerk_increments(n) * dz_m
        self.rows.append(a)
        return self

    def gripper(self, left: int | None = None, right: int | None = None, seconds: float = 0.5) -> Script:
        if left is not None:
            self.grip[0] = left
        if right is not None:
            self.grip[1] = right
        return self.hold(seconds)

    def actions(self) -> np.ndarray:
        return np.concatenate(self.rows) if self.rows else np.zeros((0, spec.ACTION_DIM), np.float32)


_V = spec.LocomotionVelocity()


def _walk_seconds(distance_m: float) -> float:
    return distance_m / _V.vx_forward_m_s


def _turn_seconds(angle_rad: float) -> float:
    return angle_rad / _V.yaw_rad_s


def reach(s: Script) -> Script:
    return s.hold(0.5).move(2.0, (0.10, 0, 0), (0.10, 0, 0)).hold(1.0).move(2.0, (-0.10, 0, 0), (-0.10, 0, 0)).hold(0.5)


def walk(s: Script) -> Script:
    return s.hold(0.5).loco(_walk_seconds(1.0), vx=1).hold(1.5)


def turn(s: Script) -> Script:
    return s.hold(0.5).loco(_turn_seconds(math.pi / 2), yaw=1).hold(1.5)


def squat(s: Script) -> Script:
    return s.hold(0.5).height(2.0, -0.15).hold(1.0).height(2.0, 0.15).hold(0.5)


def grasp(s: Script) -> Script:
    from egohumanoid.sim.scenes import TABLE_OBJECT_OFFSET_M  # where the table scene puts the box

    off = tuple(float(v) for v in TABLE_OBJECT_OFFSET_M)
    return s.hold(0.5).move(2.5, left_m=off).gripper(left=1, seconds=1.0).move(2.0, left_m=(0, 0, 0.10)).hold(1.0)


def demo(s: Script) -> Script:
    """Walk ~1 m, turn 90 deg left, reach forward with both hands and back, squat and stand."""
    return (
        s.hold(0.5)
        .loco(_walk_seconds(1.0), vx=1)
        .hold(1.0)
        .loco(_turn_seconds(math.pi / 2), yaw=1)
        .hold(1.0)
        .move(2.0, (0.10, 0, 0.05), (0.10, 0, 0.05))
        .hold(0.5)
        .move(2.0, (-0.10, 0, -0.05), (-0.10, 0, -0.05))
        .height(2.0, -0.15)
        .hold(1.0)
        .height(2.0, 0.15)
        .hold(1.0)
    )


SCRIPTS: dict[str, Callable[[Script], Script]] = {
    "reach": reach,
    "walk": walk,
    "turn": turn,
    "squat": squat,
    "grasp": grasp,
    "demo": demo,
}


def script_names() -> list[str]:
    return list(SCRIPTS)


def build_actions(name: str, rot_left: np.ndarray | None = None, rot_right: np.ndarray | None = None) -> np.ndarray:
    """(T, 18) actions of script ``name`` for wrists with these base-frame rotations."""
    if name not in SCRIPTS:
        close = difflib.get_close_matches(name, list(SCRIPTS), n=1)
        hint = f" (did you mean 'scripted:{close[0]}'?)" if close else ""
        raise ValueError(f"unknown script '{name}'{hint}; known: {', '.join(SCRIPTS)}")
    eye = np.eye(3)
    return SCRIPTS[name](
        Script(eye if rot_left is None else rot_left, eye if rot_right is None else rot_right)
    ).actions()


class ScriptedPolicy(SequencePolicy):
    """Builds its sequence on the first observation (it needs the wrists' orientations)."""

    def __init__(self, name: str):
        build_actions(name)  # validates the name now, not mid-run
        super().__init__(np.zeros((0, spec.ACTION_DIM), np.float32), name=f"scripted:{name}")
        self.script = name
        self._built = False

    def reset(self) -> None:
        super().reset()
        self._built = False

    def infer(self, observation: Observation) -> np.ndarray:
        if not self._built:
            if observation.ee_poses_base is None:
                # a frame with no robot state fresh enough to pair with it (wall-clock runs on a busy
                # machine): no chunk for it, the next frame is asked again
                raise PolicyUnavailable(f"{self.name} needs the wrist poses in the observation (ee_poses_base)")
            ee = np.asarray(observation.ee_poses_base)
            self.actions = spec.validate_actions(build_actions(self.script, ee[0][:3, :3], ee[1][:3, :3]))
            self._built = True
        return super().infer(observation)
