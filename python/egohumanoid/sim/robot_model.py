"""The project's G1 model as the fake robot sees it: joint names in SDK order, index maps, the pose.

Joint order everywhere is the Unitree SDK order: 29 body joints (legs 0-11, waist 12-14, left arm
15-21, right arm 22-28), then the Dex3 hands, left 7 then right 7, each thumb_0, thumb_1, thumb_2,
index_0, index_1, middle_0, middle_1.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import yaml

from egohumanoid.paths import CONFIG_DIR, REPO_ROOT

log = logging.getLogger(__name__)

_LEG = ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll")
_ARM = ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow", "wrist_roll", "wrist_pitch", "wrist_yaw")
_HAND = ("thumb_0", "thumb_1", "thumb_2", "index_0", "index_1", "middle_0", "middle_1")

#: The 29 body joints in SDK order (Unitree's MJCF joint names).
BODY_JOINTS: tuple[str, ...] = (
    tuple(f"left_{j}_joint" for j in _LEG) + tuple(f"right_{j}_joint" for j in _LEG)
    + ("waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint")
    + tuple(f"left_{j}_joint" for j in _ARM) + tuple(f"right_{j}_joint" for j in _ARM))
#: The 14 hand joints, left 7 then right 7, Dex3 SDK order.
HAND_JOINTS: tuple[str, ...] = tuple(f"left_hand_{j}_joint" for j in _HAND) + tuple(
    f"right_hand_{j}_joint" for j in _HAND)
NUM_BODY = 29
NUM_HAND = 14
LEG_IDX = np.arange(0, 12)
WAIST_IDX = np.arange(12, 15)
ARM_IDX = np.arange(15, 29)
#: Hand joints that curl (index and middle fingers): used for the grasp closure.
HAND_CURL = (3, 4, 5, 6)


def resolve_path(p: str | Path) -> Path:
    p = Path(p)
    return p if p.is_absolute() else REPO_ROOT / p


@dataclass(frozen=True)
class JointMap:
    """Indices into a compiled model for the 29 body and 14 hand joints (SDK order)."""

    body_jnt: np.ndarray      # (29,) joint ids
    hand_jnt: np.ndarray      # (14,)
    body_qpos: np.ndarray     # (29,) qpos addresses
    body_dof: np.ndarray      # (29,) dof addresses
    hand_qpos: np.ndarray
    hand_dof: np.ndarray
    body_range: np.ndarray    # (29, 2) [rad]
    hand_range: np.ndarray    # (14, 2)
    body_force: np.ndarray    # (29,) torque limit [N m], inf where none
    hand_force: np.ndarray

    @staticmethod
    def build(model: mujoco.MjModel, force_limits: dict[str, float]) -> "JointMap":
        names = [model.joint(i).name for i in range(model.njnt)]
        hinges = [i for i in range(model.njnt) if model.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE]

        def ids(wanted: tuple[str, ...], what: str, fallback: list[int]) -> np.ndarray:
            missing = [n for n in wanted if n not in names]
            if not missing:
                return np.array([names.index(n) for n in wanted])
            if len(fallback) == len(wanted):
                log.warning("model lacks %s joint names (%s ...): using its hinge joints in file order "
                            "as the SDK order", what, missing[0])
                return np.array(fallback)
            raise ValueError(f"the robot model has no joint '{missing[0]}' ({len(missing)} of the {len(wanted)} "
                             f"{what} joints missing); it must name its joints in Unitree's convention")

        body = ids(BODY_JOINTS, "body", hinges[:NUM_BODY] if len(hinges) == NUM_BODY + NUM_HAND else [])
        hand = ids(HAND_JOINTS, "hand", hinges[NUM_BODY:] if len(hinges) == NUM_BODY + NUM_HAND else [])

        def force(j: np.ndarray) -> np.ndarray:
            return np.array([force_limits.get(names[i], np.inf) for i in j])

        return JointMap(body, hand, model.jnt_qposadr[body].copy(), model.jnt_dofadr[body].copy(),
                        model.jnt_qposadr[hand].copy(), model.jnt_dofadr[hand].copy(),
                        model.jnt_range[body].copy(), model.jnt_range[hand].copy(), force(body), force(hand))


def _robot_config() -> dict:
    """Merged YAML under config/robot/ (the model engineer's spec), or {} when absent."""
    d = CONFIG_DIR / "robot"
    out: dict = {}
    if d.is_dir():
        for f in sorted(d.glob("*.yaml")):
            with open(f) as fh:
                data = yaml.safe_load(fh) or {}
            if isinstance(data, dict):
                out.update(data)
    return out


def _find(d, keys: tuple[str, ...]):
    """Depth-first search of a nested mapping for the first key in ``keys``."""
    if isinstance(d, dict):
        for k in keys:
            if k in d:
                return d[k]
        for v in d.values():
            r = _find(v, keys)
            if r is not None:
                return r
    return None


def _as_joint_vector(value, names: tuple[str, ...], default: np.ndarray) -> np.ndarray:
    out = default.copy()
    if isinstance(value, dict):
        for i, n in enumerate(names):
            for key in (n, n.removesuffix("_joint")):
                if key in value:
                    out[i] = float(value[key])
    elif isinstance(value, (list, tuple)) and len(value) == len(names):
        out[:] = np.asarray(value, dtype=float)
    return out


def default_standing_pose() -> tuple[np.ndarray, np.ndarray]:
    """(29,), (14,) standing joint positions [rad]: config/robot's standing pose where it gives one,
    else arms relaxed forward with the elbows bent and the hands open."""
    q = np.zeros(NUM_BODY)
    for side, s in (("left", 1.0), ("right", -1.0)):
        base = 15 if side == "left" else 22
        q[base + 0] = 0.2      # shoulder pitch
        q[base + 1] = 0.25 * s  # shoulder roll, away from the body
        q[base + 3] = 1.0      # elbow
    hand = np.zeros(NUM_HAND)
    cfg = _robot_config()
    pose = _find(cfg, ("standing_pose", "stand_pose", "standing", "default_pose"))
    if pose is not None:
        body_part = pose.get("body", pose.get("q", pose)) if isinstance(pose, dict) else pose
        q = _as_joint_vector(body_part, BODY_JOINTS, q)
        if isinstance(pose, dict) and ("hand" in pose or "hands" in pose):
            hand = _as_joint_vector(pose.get("hand", pose.get("hands")), HAND_JOINTS, hand)
    return q, hand


def standing_height(default: float) -> float:
    """The pelvis height standing, from config/robot when it gives one [m]."""
    v = _find(_robot_config(), ("standing_height_m", "pelvis_height_m", "base_height_m"))
    try:
        return float(v) if v is not None else default
    except (TypeError, ValueError):
        return default
