"""The project's G1 model as the fake robot sees it: joint names in SDK order, index maps, the pose.

Everything comes from the model spec (:func:`egohumanoid.model.load_robot_spec`, the one reader of
config/robot/g1.yaml): the 29 body joints in Unitree SDK order (legs 0-11, waist 12-14, left arm
15-21, right arm 22-28), then the Dex3 hands, left 7 then right 7, each thumb_0, thumb_1, thumb_2,
index_0, index_1, middle_0, middle_1.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from egohumanoid.model import load_robot_spec
from egohumanoid.paths import REPO_ROOT

log = logging.getLogger(__name__)

_SPEC = load_robot_spec()

#: The 29 body joints in SDK order.
BODY_JOINTS: tuple[str, ...] = _SPEC.body_joint_names
#: The 14 hand joints, left 7 then right 7, Dex3 SDK order.
HAND_JOINTS: tuple[str, ...] = _SPEC.all_hand_joint_names
NUM_BODY = len(BODY_JOINTS)
NUM_HAND = len(HAND_JOINTS)
LEG_IDX = np.arange(*_SPEC.joint_groups["legs"])
WAIST_IDX = np.arange(*_SPEC.joint_groups["waist"])
ARM_IDX = np.arange(_SPEC.joint_groups["left_arm"][0], _SPEC.joint_groups["right_arm"][1])
#: Hand joints that curl (index and middle fingers, indices within one hand): used for the grasp closure.
HAND_CURL = tuple(i for i, n in enumerate(_SPEC.group("left_hand")) if "_index_" in n or "_middle_" in n)


def resolve_path(p: str | Path) -> Path:
    p = Path(p)
    return p if p.is_absolute() else REPO_ROOT / p


@dataclass(frozen=True)
class JointMap:
    """Indices into a compiled model for the 29 body and 14 hand joints (SDK order)."""

    body_jnt: np.ndarray  # (29,) joint ids
    hand_jnt: np.ndarray  # (14,)
    body_qpos: np.ndarray  # (29,) qpos addresses
    body_dof: np.ndarray  # (29,) dof addresses
    hand_qpos: np.ndarray
    hand_dof: np.ndarray
    body_range: np.ndarray  # (29, 2) [rad]
    hand_range: np.ndarray  # (14, 2)
    body_force: np.ndarray  # (29,) torque limit [N m], inf where none
    hand_force: np.ndarray

    @staticmethod
    def build(model: mujoco.MjModel, force_limits: dict[str, float]) -> JointMap:
        names = [model.joint(i).name for i in range(model.njnt)]
        hinges = [i for i in range(model.njnt) if model.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE]

        def ids(wanted: tuple[str, ...], what: str, fallback: list[int]) -> np.ndarray:
            missing = [n for n in wanted if n not in names]
            if not missing:
                return np.array([names.index(n) for n in wanted])
            if len(fallback) == len(wanted):
                log.warning(
                    "model lacks %s joint names (%s ...): using its hinge joints in file order as the SDK order",
                    what,
                    missing[0],
                )
                return np.array(fallback)
            raise ValueError(
                f"the robot model has no joint '{missing[0]}' ({len(missing)} of the {len(wanted)} "
                f"{what} joints missing); it must name its joints in Unitree's convention"
            )

        body = ids(BODY_JOINTS, "body", hinges[:NUM_BODY] if len(hinges) == NUM_BODY + NUM_HAND else [])
        hand = ids(HAND_JOINTS, "hand", hinges[NUM_BODY:] if len(hinges) == NUM_BODY + NUM_HAND else [])

        def force(j: np.ndarray) -> np.ndarray:
            return np.array([force_limits.get(names[i], np.inf) for i in j])

        return JointMap(
            body,
            hand,
            model.jnt_qposadr[body].copy(),
            model.jnt_dofadr[body].copy(),
            model.jnt_qposadr[hand].copy(),
            model.jnt_dofadr[hand].copy(),
            model.jnt_range[body].copy(),
            model.jnt_range[hand].copy(),
            force(body),
            force(hand),
        )


def default_standing_pose() -> tuple[np.ndarray, np.ndarray]:
    """(29,), (14,) standing joint positions [rad]: the spec's default pose (a model's own keyframe
    takes precedence, see scenes.py)."""
    q = _SPEC.default_q()
    return np.array([q[n] for n in BODY_JOINTS]), np.array([q[n] for n in HAND_JOINTS])
