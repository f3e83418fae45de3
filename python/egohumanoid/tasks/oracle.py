"""A privileged scripted policy (oracle) for Pillow Placement, through the ordinary policy interface.

Privileged channel: the oracle reads the trial's scene file (``EGOHUMANOID_TASK_SCENE`` = its
path, or the ``scene_path`` argument) and so knows the bed's face and the head region in the sim's
world (the robot starts at the origin facing +x, see sim/scenes.py ``build_from_file``); from the
observations it uses only what any policy gets (pelvis pose, wrist poses in the base frame). It
outputs the same 18-D chunks as any policy and runs through the real controller:

1. walk (closed loop on the observed pelvis pose, locomotion bins) to the stop pose in front of the
   bed facing it, holding both grippers closed;
2. then an open-loop script: squat, move both palms forward over the mattress, open the grippers,
   lift the hands clear, stand up.

Use: ``EGOHUMANOID_TASK_SCENE=PATH egohumanoid run --scene file:PATH --lockstep
--policy python:egohumanoid.tasks.oracle:from_env``.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import mujoco
import numpy as np

from egohumanoid import spec
from egohumanoid.policy.base import Observation
from egohumanoid.policy.scripted import Script

SCENE_ENV = "EGOHUMANOID_TASK_SCENE"


def scene_sites_world(path: str | Path) -> tuple[dict, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """The scene file's metadata and every site's (position, rotation) in the sim's world."""
    props = mujoco.MjSpec.from_file(str(path))
    meta = json.loads(next(t for t in props.texts if t.name == "ego_scene").data)
    m = props.compile()
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    x, y, yaw = meta["robot_start"]
    c, s = math.cos(yaw), math.sin(yaw)
    r_inv = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])
    sites = {}
    for i in range(m.nsite):
        p = r_inv @ (d.site_xpos[i] - [x, y, 0])
        sites[m.site(i).name] = (p, r_inv @ d.site_xmat[i].reshape(3, 3))
    return meta, sites


def _yaw(q_wxyz) -> float:
    w, x, y, z = q_wxyz
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class PillowOracle:
    """Oracle for ``pillow_placement`` scenes."""

    def __init__(self, scene_path: str | Path, stand_off_m: float = 0.17, tol_m: float = 0.05,
                 tol_yaw_rad: float = math.radians(5.0)):
        self.meta, sites = scene_sites_world(scene_path)
        if self.meta.get("task") != "pillow_placement":
            raise ValueError(f"{scene_path}: the pillow oracle needs a pillow_placement scene, got {self.meta.get('task')}")
        face_p, face_r = sites[self.meta["faces"]["bed"]]
        region_p, _ = sites[self.meta["regions"]["target"]]
        n = face_r[:, 0].copy()
        n[2] = 0
        n /= np.linalg.norm(n)
        along = region_p - face_p
        along -= np.dot(along, n) * n                       # the head region centre's spot along the face
        self.stop_xy = (face_p + along + stand_off_m * n)[:2]
        self.stop_yaw = math.atan2(-n[1], -n[0])
        self.top_z = float(face_p[2])                       # mattress top [m]
        self.tol_m, self.tol_yaw = tol_m, tol_yaw_rad
        self.name = "oracle:pillow_placement"
        self.reset()

    def reset(self) -> None:
        self.phase = "walk"
        self.aligned = False
        self.t0_us: int | None = None
        self.script: np.ndarray | None = None
        self.settle = 0

    def _walk_row(self, obs: Observation) -> np.ndarray | None:
        pos, yaw = np.asarray(obs.base_pos), _yaw(obs.base_quat)
        c, s = math.cos(yaw), math.sin(yaw)
        d = self.stop_xy - pos[:2]
        ex, ey = c * d[0] + s * d[1], -s * d[0] + c * d[1]
        eyaw = _wrap(self.stop_yaw - yaw)
        row = np.zeros(spec.ACTION_DIM, np.float32)
        row[spec.GRIPPER] = 1.0
        # Bang-bang on three-valued bins behind the base's lag: turn first, then translate; a wider
        # band once inside (hysteresis) so the base does not hunt around the stop pose.
        bins = [0.0, 0.0, 0.0]
        band = 2.0 if self.aligned else 1.0
        if abs(eyaw) > band * self.tol_yaw:
            bins[2] = math.copysign(1.0, eyaw)
            self.aligned = False
        else:
            self.aligned = True
            if abs(ex) > self.tol_m:
                bins[0] = math.copysign(1.0, ex)
            if abs(ey) > self.tol_m:
                bins[1] = math.copysign(1.0, ey)
        row[spec.LOCOMOTION] = bins
        return None if bins == [0.0, 0.0, 0.0] else row

    def _place_script(self, obs: Observation) -> np.ndarray:
        ee = np.asarray(obs.ee_poses_base)
        palm_z_world = float(obs.base_pos[2] + ee[0][2, 3])
        # lower the pillow (its half height 6.5 cm below the palms) to 2 cm above the mattress
        drop = palm_z_world - (self.top_z + 0.065 + 0.02)
        squat = min(drop, 0.30)
        sc = Script(ee[0][:3, :3], ee[1][:3, :3])
        sc.grip[:] = 1
        sc.hold(0.3).height(3.0, -squat).move(2.0, (0.08, 0, -(drop - squat)), (0.08, 0, -(drop - squat))).hold(0.5)
        sc.gripper(left=0, right=0, seconds=1.0)
        sc.move(2.0, (-0.05, 0.06, 0.15), (-0.05, -0.06, 0.15)).height(3.0, squat).hold(2.0)
        return spec.validate_actions(sc.actions())

    def infer(self, observation: Observation) -> np.ndarray:
        if observation.base_pos is None or observation.base_quat is None or observation.ee_poses_base is None:
            raise ValueError(f"{self.name} needs base_pos, base_quat and ee_poses_base in the observation")
        n = spec.CHUNK_LENGTH
        if self.phase == "walk":
            row = self._walk_row(observation)
            if row is not None:
                self.settle = 0
                chunk = np.repeat(row[None], n, axis=0)
                return chunk
            self.settle += 1
            hold = np.zeros((n, spec.ACTION_DIM), np.float32)
            hold[:, spec.GRIPPER] = 1.0
            if self.settle < 10:                     # 0.5 s standing still before the placement
                return hold
            self.phase, self.t0_us = "place", int(observation.timestamp_us)
            self.script = self._place_script(observation)
        i = int(round((observation.timestamp_us - self.t0_us) / (spec.STEP_PERIOD_S * 1e6)))
        chunk = self.script[i:i + n]
        if len(chunk) < n:
            pad = np.zeros((n - len(chunk), spec.ACTION_DIM), np.float32)
            chunk = np.concatenate([chunk, pad]) if len(chunk) else pad
        return np.ascontiguousarray(chunk, dtype=np.float32)


def from_env() -> PillowOracle:
    """The oracle for the scene file named by ``EGOHUMANOID_TASK_SCENE``."""
    path = os.environ.get(SCENE_ENV)
    if not path:
        raise ValueError(f"the task oracle reads the scene file named by {SCENE_ENV}; set it to the file the sim loads")
    return PillowOracle(path)


class ZeroPolicy:
    """The floor: all-zero actions (no motion, grippers open)."""

    name = "zero"

    def reset(self) -> None:
        pass

    def infer(self, observation: Observation) -> np.ndarray:
        return np.zeros((spec.CHUNK_LENGTH, spec.ACTION_DIM), np.float32)
