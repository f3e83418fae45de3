"""Rigid transforms and the body-tree forward kinematics of the spec, for the generator.

The model generator needs poses of every body (the feet, for the standing pelvis height of the
MJCF keyframe) before the URDF exists, so it composes the spec's body tree here. This is not the
project's run-time FK: wrists and head camera come from KDL through the C ABI
(:class:`egohumanoid.native.kinematics.RobotModel`); tests cross-check both against MuJoCo.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from egohumanoid.model.schema import Geom, RobotSpec


def quat_to_matrix(q) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z) (plain float arithmetic: the same bits everywhere)."""
    w, x, y, z = (float(c) for c in q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def axis_angle_matrix(axis, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` [rad] about the unit ``axis`` (Rodrigues)."""
    a = np.asarray(axis, dtype=float)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def transform(pos, rot: np.ndarray) -> np.ndarray:
    """4x4 homogeneous transform from a position and a 3x3 rotation."""
    t = np.eye(4)
    t[:3, :3] = rot
    t[:3, 3] = pos
    return t


def body_poses(spec: RobotSpec, q: Mapping[str, float] | None = None) -> dict[str, np.ndarray]:
    """Pose (4x4) of every body frame in the root (pelvis) frame for joint angles ``q`` [rad]."""
    q = q or {}
    poses: dict[str, np.ndarray] = {}
    for b in spec.bodies:
        local = transform(b.pos, quat_to_matrix(b.quat))
        if b.joint is not None:
            local = local @ transform((0, 0, 0), axis_angle_matrix(b.joint.axis, float(q.get(b.joint.name, 0.0))))
        poses[b.name] = local if b.parent is None else poses[b.parent] @ local
    poses[spec.root.name] = np.eye(4)  # the root's own placement is the floating base's business
    return poses


def standing_pelvis_height(spec: RobotSpec) -> float:
    """Pelvis height [m] at which the lowest collision geom touches z = 0 in the default pose."""
    poses = body_poses(spec, spec.default_q())
    lowest = math.inf
    for b in spec.bodies:
        for g in b.geoms:
            if g.role == "collision":
                lowest = min(lowest, _lowest_point(poses[b.name], g))
    return -lowest


def _lowest_point(T: np.ndarray, g: Geom) -> float:
    R, p = T[:3, :3], T[:3, 3]
    if g.type == "sphere":
        return float((R @ np.asarray(g.pos) + p)[2] - g.radius)
    if g.type in ("capsule", "cylinder"):
        a = R @ np.asarray(g.fromto[:3]) + p
        b = R @ np.asarray(g.fromto[3:]) + p
        return float(min(a[2], b[2]) - g.radius)  # exact for capsules, conservative for cylinders
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * np.asarray(g.half_size)
    return float(((R @ (corners + np.asarray(g.pos)).T).T + p)[:, 2].min())
