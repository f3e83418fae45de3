"""Camera maths of view alignment: resized intrinsics, level camera poses, relative transforms.

The conventions themselves (OpenCV camera frames, pixel centres at integer coordinates, MuJoCo's
intrinsics and its axis flip) are the project's, defined once in :mod:`egohumanoid.model.camera`
and re-exported here. A camera pose is ``T_world_cam`` (4x4, camera-to-world, OpenCV axes), and
the transform taking a point from a source camera frame to a destination camera frame is
``T_src_to_dst = inv(T_world_dst) @ T_world_src``.
"""

from __future__ import annotations

import math

import numpy as np

from egohumanoid.model.camera import (
    R_MJ_FROM_CV,
    intrinsics_from_fovy,
    mujoco_to_opencv_rotation,
    opencv_to_mujoco_rotation,
    project,
)

#: Rotation taking MuJoCo camera-frame coordinates (x right, y up, z back) to OpenCV ones (and back).
R_CV_FROM_MJ = R_MJ_FROM_CV

__all__ = [
    "R_CV_FROM_MJ",
    "down_in_camera",
    "intrinsics_from_fovy",
    "look_rotation",
    "lowered_camera_transform",
    "mujoco_to_opencv_rotation",
    "opencv_to_mujoco_rotation",
    "pose",
    "project",
    "relative_transform",
    "scale_intrinsics",
]


def scale_intrinsics(K: np.ndarray, src_hw: tuple[int, int], dst_hw: tuple[int, int]) -> np.ndarray:
    """K of the same camera after resizing its image from ``src_hw`` to ``dst_hw`` (H, W).

    Resizing (possibly anisotropically, e.g. 640x360 -> 224x224 as the policy input does) maps
    pixel edges to pixel edges: u' + 0.5 = (u + 0.5) * sx.
    """
    sy = dst_hw[0] / src_hw[0]
    sx = dst_hw[1] / src_hw[1]
    K = np.asarray(K, dtype=np.float64)
    out = K.copy()
    out[0, 0] *= sx
    out[0, 1] *= sx
    out[0, 2] = (K[0, 2] + 0.5) * sx - 0.5
    out[1, 1] *= sy
    out[1, 2] = (K[1, 2] + 0.5) * sy - 0.5
    return out


def look_rotation(yaw_rad: float, pitch_down_rad: float) -> np.ndarray:
    """``R_world_cam`` (OpenCV axes) of a level camera at ``yaw`` about world z, pitched down.

    World frame: z up. Columns are the camera's x (right), y (down), z (forward) in world.
    """
    cp, sp = math.cos(pitch_down_rad), math.sin(pitch_down_rad)
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    forward = np.array([cp * cy, cp * sy, -sp])
    right = np.array([sy, -cy, 0.0])
    down = np.cross(forward, right)
    return np.stack([right, down, forward], axis=1)


def pose(R_world_cam: np.ndarray, position: np.ndarray) -> np.ndarray:
    """4x4 ``T_world_cam`` from a rotation and the camera centre in world [m]."""
    T = np.eye(4)
    T[:3, :3] = R_world_cam
    T[:3, 3] = position
    return T


def relative_transform(T_world_src: np.ndarray, T_world_dst: np.ndarray) -> np.ndarray:
    """``T_src_to_dst``: maps source-camera coordinates of a point to destination-camera ones."""
    return np.linalg.inv(T_world_dst) @ T_world_src


def down_in_camera(pitch_down_rad: float) -> np.ndarray:
    """World 'down' (gravity) direction in the camera frame of a level camera pitched down."""
    return np.array([0.0, math.cos(pitch_down_rad), math.sin(pitch_down_rad)])


def lowered_camera_transform(
    drop_m: float, pitch_down_rad: float | None = None, extra_pitch_down_rad: float = 0.0
) -> np.ndarray:
    """``T_src_to_dst`` for a destination camera ``drop_m`` [m] lower than the source.

    With ``pitch_down_rad`` known (the source camera's pitch below the horizon, e.g. from the
    headset IMU), the drop is along gravity; with None it is along the camera's own +y (down)
    axis, which is what a rigid "shift down in the image frame" means. ``extra_pitch_down_rad``
    tilts the destination camera further down about its x axis.
    """
    d = np.array([0.0, 1.0, 0.0]) if pitch_down_rad is None else down_in_camera(pitch_down_rad)
    c = drop_m * d  # destination centre in source coordinates
    a = extra_pitch_down_rad
    # R_src_dst: columns are the destination axes in the source frame; pitching down turns the
    # forward axis towards +y: z' = (0, sin a, cos a), y' = (0, cos a, -sin a).
    R_src_dst = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(a), math.sin(a)], [0.0, -math.sin(a), math.cos(a)]])
    T_src_dst = pose(R_src_dst, c)  # dst camera pose in the source frame
    return np.linalg.inv(T_src_dst)
