"""Two-hand grasps by attachment (the toy of Toy Transfer), used by sim/grasp.py.

An object that the scene metadata lists under ``two_handed`` (with its grip box under
``objects.NAME.box_center`` / ``box_half``, in the body frame) attaches only when both hands are
closed and the palms hold it from opposite sides: each palm lies inside the grip box grown by
``two_hand_margin_m``, the palms lie on opposite sides of the box's centre along its grip axis (the
box axis most aligned with the palm-to-palm line) and each is within ``two_hand_face_depth_m`` of its
own face (a hand inside the middle of the box does not grip it). The object then follows the
mid-pose of the palms (midpoint, mean rotation) and detaches when either hand opens or the palms
move more than ``two_hand_release_m`` further apart than they were at the attach. One hand alone
never attaches it.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from egohumanoid.sim.config import GraspConfig


@dataclass(frozen=True)
class GripBox:
    """An object's grip box in its body frame [m]."""

    center: np.ndarray  # (3,)
    half: np.ndarray  # (3,) half sizes


def two_hand_boxes(meta: dict) -> dict[str, GripBox]:
    """The grip boxes of the objects a scene's metadata marks two-handed (``two_handed: [names]``)."""
    names = meta.get("two_handed", [])
    out = {}
    for name in names:
        if name not in meta.get("graspable", []):
            raise ValueError(f"scene metadata: two_handed object '{name}' is not in 'graspable'")
        box = meta.get("objects", {}).get(name, {})
        if "box_center" not in box or "box_half" not in box:
            raise ValueError(
                f"scene metadata: two_handed object '{name}' needs objects.{name}.box_center and "
                "box_half (its grip box in the body frame)"
            )
        half = np.asarray(box["box_half"], float)
        if half.shape != (3,) or np.any(half <= 0):
            raise ValueError(
                f"scene metadata: objects.{name}.box_half must be 3 positive half sizes, got {box['box_half']}"
            )
        out[name] = GripBox(np.asarray(box["box_center"], float), half)
    return out


def palms_grip(
    cfg: GraspConfig, box: GripBox, obj_pos: np.ndarray, obj_mat: np.ndarray, palm_l: np.ndarray, palm_r: np.ndarray
) -> bool:
    """Whether the two palms (world positions) hold the box from opposite sides (see the module doc)."""
    centre = obj_pos + obj_mat @ box.center
    pl, pr = obj_mat.T @ (palm_l - centre), obj_mat.T @ (palm_r - centre)
    grown = box.half + cfg.two_hand_margin_m
    if np.any(np.abs(pl) > grown) or np.any(np.abs(pr) > grown):
        return False
    k = int(np.argmax(np.abs(pl - pr)))
    if pl[k] * pr[k] >= 0:
        return False
    inner = box.half[k] - cfg.two_hand_face_depth_m
    return bool(abs(pl[k]) >= inner and abs(pr[k]) >= inner)


def mid_frame(p_l: np.ndarray, r_l: np.ndarray, p_r: np.ndarray, r_r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The palms' mid-pose: (midpoint, mean rotation) in the world."""
    ql, qr = np.empty(4), np.empty(4)
    mujoco.mju_mat2Quat(ql, r_l.reshape(-1))
    mujoco.mju_mat2Quat(qr, r_r.reshape(-1))
    if np.dot(ql, qr) < 0:
        qr = -qr
    q = ql + qr
    q /= np.linalg.norm(q)
    m = np.empty(9)
    mujoco.mju_quat2Mat(m, q)
    return (p_l + p_r) / 2, m.reshape(3, 3)
