"""The building blocks of the task oracles (tasks/oracle.py and the per-task oracle modules).

``Walk``: a closed-loop base step with locomotion bins; ``ScriptStep``: an open-loop arm/height/
gripper motion (policy/scripted.py ``Script``); ``TaskOracle``: runs its steps in order through the
ordinary policy interface. ``scene_sites_world`` is the privileged channel: it reads the trial's
scene file (its sites in the sim's world, see sim/scenes.py ``build_from_file``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import mujoco
import numpy as np

from egohumanoid import spec
from egohumanoid.policy.base import Observation, PolicyUnavailable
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


class Walk:
    """A closed-loop step: reach a base pose (xy [m], yaw [rad]) with locomotion bins, then stand still
    ``settle_frames`` frames. Bang-bang on three-valued bins behind the base's lag: turn first, then
    translate; a wider band once aligned (hysteresis) so the base does not hunt around the pose."""

    def __init__(
        self,
        xy,
        yaw: float,
        grip=(1.0, 1.0),
        tol_m: float = 0.04,
        tol_yaw_rad: float = math.radians(5.0),
        settle_frames: int = 10,
        lead_m: float = 0.04,
        tol_y_m: float | None = None,
        max_frames: int | None = None,
        lead_yaw_rad: float = 0.0,
    ):
        self.xy, self.yaw, self.grip = np.asarray(xy, float), float(yaw), np.asarray(grip, np.float32)
        self.tol = (tol_m, tol_m if tol_y_m is None else tol_y_m)  # forward, sideways [m]
        self.tol_yaw, self.settle_frames, self.lead_m = tol_yaw_rad, settle_frames, lead_m
        self.max_frames = max_frames  # give up (hold where it is) after this many frames
        self.lead_yaw = lead_yaw_rad  # already turning towards the heading: stop this early (it coasts)
        self.aligned, self.settle, self.moving, self.frames = False, 0, [0.0, 0.0], 0
        self.turning = 0.0

    def goal(self, obs: Observation) -> tuple[np.ndarray, float]:
        """The base pose to reach (xy [m], yaw [rad]) as of this frame: subclasses may plan it late
        (cart oracle's ``LazyWalk``) or perturb it (the teleoperator's ``TeleopWalk``)."""
        return self.xy, self.yaw

    def row(self, obs: Observation) -> np.ndarray | None:
        """This frame's action, or None when the step is done."""
        pos, yaw = np.asarray(obs.base_pos), _yaw(obs.base_quat)
        goal_xy, goal_yaw = self.goal(obs)
        c, s = math.cos(yaw), math.sin(yaw)
        d = goal_xy - pos[:2]
        ex, ey = c * d[0] + s * d[1], -s * d[0] + c * d[1]
        eyaw = _wrap(goal_yaw - yaw)
        bins = [0.0, 0.0, 0.0]
        lead_yaw = self.lead_yaw if self.turning == math.copysign(1.0, eyaw) else 0.0
        if abs(eyaw) > (2.0 if self.aligned else 1.0) * self.tol_yaw + lead_yaw:
            bins[2] = math.copysign(1.0, eyaw)
            self.aligned = False
        else:
            self.aligned = True
            for i, e in ((0, ex), (1, ey)):
                # already moving towards the pose: stop `lead_m` early (the base coasts behind its lag
                # and the controller's chunk latency)
                lead = self.lead_m if self.moving[i] == math.copysign(1.0, e) else 0.0
                if abs(e) > self.tol[i] + lead:
                    bins[i] = math.copysign(1.0, e)
        self.frames += 1
        if self.max_frames is not None and self.frames > self.max_frames:
            bins = [0.0, 0.0, 0.0]
        self.moving, self.turning = bins[:2], bins[2]
        self.settle = 0 if any(bins) else self.settle + 1
        if self.settle > self.settle_frames:
            return None
        row = np.zeros(spec.ACTION_DIM, np.float32)
        row[spec.GRIPPER] = self.grip
        row[spec.LOCOMOTION] = bins
        return row


class ScriptStep:
    """An open-loop step: ``build(obs) -> (T, 18)`` actions, built on its first frame, played at 20 Hz."""

    def __init__(self, build):
        self.build, self.actions, self.t0_us = build, None, None

    def chunk(self, obs: Observation) -> np.ndarray | None:
        if self.actions is None:
            self.actions, self.t0_us = spec.validate_actions(self.build(obs)), int(obs.timestamp_us)
        i = int(round((obs.timestamp_us - self.t0_us) / (spec.STEP_PERIOD_S * 1e6)))
        if i >= len(self.actions):
            return None
        chunk = self.actions[i : i + spec.CHUNK_LENGTH]
        if len(chunk) < spec.CHUNK_LENGTH:
            pad = np.zeros((spec.CHUNK_LENGTH - len(chunk), spec.ACTION_DIM), np.float32)
            pad[:, spec.GRIPPER] = self.actions[-1, spec.GRIPPER]
            chunk = np.concatenate([chunk, pad])
        return np.ascontiguousarray(chunk, dtype=np.float32)


class TaskOracle:
    """Runs its steps in order; past the last one it holds still with the last grippers."""

    task = ""
    uses_image = False  # reads the scene file and the proprioception only (policy/base.py)

    def __init__(self, scene_path: str | Path):
        self.scene_path = scene_path
        self.meta, self.sites = scene_sites_world(scene_path)
        if self.meta.get("task") != self.task:
            raise ValueError(
                f"{scene_path}: the {self.task} oracle needs a {self.task} scene, got {self.meta.get('task')}"
            )
        self.name = f"oracle:{self.task}"
        self.reset()

    def steps(self) -> list:
        raise NotImplementedError

    def face(self, role: str) -> tuple[np.ndarray, np.ndarray]:
        """(point, outward horizontal unit normal) of a face in the sim's world."""
        p, r = self.sites[self.meta["faces"][role]]
        n = r[:, 0].copy()
        n[2] = 0
        return p, n / np.linalg.norm(n)

    def reset(self) -> None:
        self.queue = self.steps()
        self.grip = np.zeros(2, np.float32)

    def infer(self, observation: Observation) -> np.ndarray:
        if observation.base_pos is None or observation.base_quat is None or observation.ee_poses_base is None:
            # no robot state fresh enough to pair with this frame: no chunk for it, asked again next frame
            raise PolicyUnavailable(f"{self.name} needs base_pos, base_quat and ee_poses_base in the observation")
        while self.queue:
            step = self.queue[0]
            if isinstance(step, Walk):
                row = step.row(observation)
                if row is not None:
                    self.grip = step.grip
                    return np.repeat(row[None], spec.CHUNK_LENGTH, axis=0)
            else:
                chunk = step.chunk(observation)
                if chunk is not None:
                    self.grip = chunk[0, spec.GRIPPER]
                    return chunk
            self.queue.pop(0)
        hold = np.zeros((spec.CHUNK_LENGTH, spec.ACTION_DIM), np.float32)
        hold[:, spec.GRIPPER] = self.grip
        return hold


def script(obs: Observation, grip) -> Script:
    """A ``Script`` starting from the observed wrist orientations, with these grippers."""
    ee = np.asarray(obs.ee_poses_base)
    sc = Script(ee[0][:3, :3], ee[1][:3, :3])
    sc.grip[:] = grip
    return sc


def palm_z(obs: Observation, hand: int) -> float:
    """A palm's height above the floor [m] (hand 0 left, 1 right)."""
    return float(obs.base_pos[2] + np.asarray(obs.ee_poses_base)[hand][2, 3])
