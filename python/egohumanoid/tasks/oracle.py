"""Privileged scripted policies (oracles) for Pillow Placement and Trash Disposal, through the
ordinary policy interface.

Privileged channel: the oracle reads the trial's scene file (``EGOHUMANOID_TASK_SCENE`` = its
path, or the ``scene_path`` argument) and so knows the bed's face and the head region in the sim's
world (the robot starts at the origin facing +x, see sim/scenes.py ``build_from_file``); from the
observations it uses only what any policy gets (pelvis pose, wrist poses in the base frame). It
outputs the same 18-D chunks as any policy and runs through the real controller: ``Walk`` steps
(closed loop on the observed pelvis pose, locomotion bins) to stop poses planned from the scene,
and ``ScriptStep`` open-loop arm/height/gripper motions (policy/scripted.py ``Script``).

Use: ``EGOHUMANOID_TASK_SCENE=PATH egohumanoid run --scene file:PATH --lockstep
--policy python:egohumanoid.tasks.oracle:from_env``.
"""

from __future__ import annotations

import math
import os

import numpy as np

from egohumanoid import spec
from egohumanoid.policy.base import Observation
from egohumanoid.tasks.oracle_cart import CartOracle
from egohumanoid.tasks.oracle_steps import SCENE_ENV, ScriptStep, TaskOracle, Walk, palm_z, scene_sites_world, script
from egohumanoid.tasks.oracle_toy import ToyOracle

__all__ = [
    "SCENE_ENV",
    "ORACLES",
    "CartOracle",
    "PillowOracle",
    "ToyOracle",
    "TrashOracle",
    "ZeroPolicy",
    "from_env",
    "scene_sites_world",
]


class PillowOracle(TaskOracle):
    """Walk to 33 cm in front of the bed facing it, at the head region; squat, reach 24 cm over the
    mattress, open both hands, lift them clear and stand up. The stand-off keeps an operator's stops
    (0.22-0.30 m: it coasts past by ~7 cm) 17-25 cm inside the carry stage's band (0.05-0.60 m)
    while the placement stays in reach: 20 / 20 oracle trials (eval seed 777) and 100 / 100
    teleoperated episodes placed (at 0.17 m the stops sat 5 cm inside the band's edge)."""

    task = "pillow_placement"
    stand_off_m = 0.33
    reach_fwd_m = 0.24  # the palms' forward reach over the mattress while lowering

    def steps(self) -> list:
        face_p, n = self.face("bed")
        region_p, _ = self.sites[self.meta["regions"]["target"]]
        along = region_p - face_p
        along -= np.dot(along, n) * n  # the head region centre's spot along the face
        self.stop_xy = (face_p + along + self.stand_off_m * n)[:2]
        self.stop_yaw = math.atan2(-n[1], -n[0])
        top = float(face_p[2])  # mattress top [m]

        def place(obs: Observation) -> np.ndarray:
            # lower the pillow (its half height 6.5 cm below the palms) to 2 cm above the mattress
            drop = palm_z(obs, 0) - (top + 0.065 + 0.02)
            squat = min(drop, 0.30)
            arms = drop - squat
            sc = script(obs, (1, 1))
            fw = self.reach_fwd_m
            sc.hold(0.3).height(3.0, -squat).move(2.0, (fw, 0, -arms), (fw, 0, -arms)).hold(0.5)
            sc.gripper(left=0, right=0, seconds=1.0)
            return sc.move(2.0, (-0.05, 0.06, 0.15), (-0.05, -0.06, 0.15)).height(3.0, squat).hold(2.0).actions()

        return [Walk(self.stop_xy, self.stop_yaw, grip=(1, 1)), ScriptStep(place)]


class TrashOracle(TaskOracle):
    """Stop 0.45 m out (walks overshoot by up to ~7 cm) with the right palm lined up with the bin's opening (the disposal pose), squat
    to the opening's height, walk in to 0.24 m (the palm ~4 cm past the front wall; sideways only
    beyond 6 cm, since 0.2 m/s sideways bins hunt around a tighter band: the opening leaves ~9 cm),
    reach 7 cm further through the opening (horizontally), open the hand, pull it back."""

    task = "trash_disposal"
    pre_m, stand_off_m = 0.45, 0.24  # pelvis to the front face; the palm is ~0.28 m ahead of the pelvis

    def steps(self) -> list:
        face_p, n = self.face("bin")
        opening, _ = self.sites[self.meta["regions"]["opening"]]
        left = np.array([n[1], -n[0], 0.0])  # the robot's left when it faces the bin (-n)
        palm_y = 0.179  # the right palm's offset to the right of the pelvis
        yaw = math.atan2(-n[1], -n[0])
        pre = opening + self.pre_m * n + palm_y * left
        stop = opening + self.stand_off_m * n + palm_y * left
        z_open = float(opening[2])

        def squat(obs: Observation) -> np.ndarray:
            dz = palm_z(obs, 1) - z_open
            sc = script(obs, (0, 1)).hold(0.2)
            if dz > 0:
                sc.height(max(1.0, dz / 0.1), -min(dz, 0.3))
            else:
                sc.move(1.5, right_m=(0, 0, -dz))
            return sc.hold(0.5).actions()

        def release(obs: Observation) -> np.ndarray:
            sc = script(obs, (0, 1)).hold(0.3).move(1.5, right_m=(0.07, 0, 0)).hold(0.3)
            sc.gripper(right=0, seconds=1.5)
            return sc.move(1.5, right_m=(-0.10, 0, 0)).hold(2.0).actions()

        return [
            Walk(pre[:2], yaw, grip=(0, 1), settle_frames=15),
            ScriptStep(squat),
            Walk(stop[:2], yaw, grip=(0, 1), tol_m=0.02, lead_m=0.03, tol_y_m=0.06, max_frames=200),
            ScriptStep(release),
        ]


ORACLES = {
    "pillow_placement": PillowOracle,
    "trash_disposal": TrashOracle,
    "toy_transfer": ToyOracle,
    "cart_stowing": CartOracle,
}


def from_env() -> TaskOracle:
    """The oracle for the scene file named by ``EGOHUMANOID_TASK_SCENE`` (its task picks the oracle)."""
    path = os.environ.get(SCENE_ENV)
    if not path:
        raise ValueError(f"the task oracle reads the scene file named by {SCENE_ENV}; set it to the file the sim loads")
    task = scene_sites_world(path)[0].get("task")
    if task not in ORACLES:
        raise ValueError(f"no oracle for task '{task}' yet (oracles: {', '.join(ORACLES)})")
    return ORACLES[task](path)


class ZeroPolicy:
    """The floor: all-zero actions (no motion, grippers open)."""

    name = "zero"
    uses_image = False

    def reset(self) -> None:
        pass

    def infer(self, observation: Observation) -> np.ndarray:
        return np.zeros((spec.CHUNK_LENGTH, spec.ACTION_DIM), np.float32)
