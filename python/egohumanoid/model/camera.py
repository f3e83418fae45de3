"""Pinhole camera conventions of the project, in one place (MuJoCo renders, OpenCV maths).

- **Frames.** Every camera frame outside MuJoCo is OpenCV's optical frame: x right, y down,
  z forward (the viewing direction) [m]. MuJoCo cameras look along their own -z with y up and
  x right, so ``R_world_cv = R_world_mj @ R_MJ_FROM_CV`` with ``R_MJ_FROM_CV = diag(1, -1, -1)``
  (the matrix is its own inverse: the same product converts back).
- **Pixels.** Pixel (u, v) has its centre at integer coordinates (u = 0 is the centre of the
  first column, v = 0 of the top row), so a W-wide image spans u in [-0.5, W - 0.5].
- **Intrinsics of a MuJoCo render.** MuJoCo's ``fovy`` is the vertical field of view, pixels are
  square, and OpenGL's frustum spans the whole viewport edge to edge, whose centre lies between
  pixels: ``fx = fy = (H / 2) / tan(fovy / 2)``, ``cx = (W - 1) / 2``, ``cy = (H - 1) / 2``.
  ``tests/python/model/test_camera_convention.py`` checks this against rendered spheres (sub-pixel);
  ``W / 2`` would put every projection half a pixel off.
"""

from __future__ import annotations

import math

import numpy as np

#: MuJoCo camera axes (x right, y up, z back) <-> OpenCV optical axes (x right, y down, z forward):
#: flip y and z. Its own inverse.
R_MJ_FROM_CV = np.diag([1.0, -1.0, -1.0])


def intrinsics_from_fovy(fovy_deg: float, width: int, height: int) -> np.ndarray:
    """OpenCV 3x3 K of a ``width`` x ``height`` [px] MuJoCo render with vertical field of view ``fovy_deg``."""
    if not (0.0 < fovy_deg < 180.0):
        raise ValueError(f"fovy_deg must be in (0, 180), got {fovy_deg}")
    if width <= 0 or height <= 0:
        raise ValueError(f"image size must be positive, got {width}x{height}")
    f = 0.5 * height / math.tan(math.radians(fovy_deg) / 2.0)
    return np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])


def mujoco_to_opencv_rotation(R_mj: np.ndarray) -> np.ndarray:
    """OpenCV-axes rotation from a MuJoCo camera rotation (3x3, or the 9 values of ``data.cam_xmat``)."""
    return np.asarray(R_mj, dtype=np.float64).reshape(3, 3) @ R_MJ_FROM_CV


def opencv_to_mujoco_rotation(R_cv: np.ndarray) -> np.ndarray:
    """Inverse of :func:`mujoco_to_opencv_rotation`: MuJoCo camera axes from OpenCV ones."""
    return np.asarray(R_cv, dtype=np.float64).reshape(3, 3) @ R_MJ_FROM_CV


def pitched_mujoco_camera(pitch_down_deg: float) -> np.ndarray:
    """Rotation of a MuJoCo camera (x right, y up, looking along -z) in a parent frame with x
    forward, y left, z up, looking along the parent's +x pitched down by ``pitch_down_deg`` [deg]."""
    p = math.radians(pitch_down_deg)
    forward = np.array([math.cos(p), 0.0, -math.sin(p)])
    right = np.array([0.0, -1.0, 0.0])
    up = np.cross(right, forward)
    return np.column_stack([right, up, -forward])


def project(K: np.ndarray, points_cam: np.ndarray) -> np.ndarray:
    """Pixel coordinates (N, 2) of OpenCV camera-frame points (N, 3) with z > 0."""
    p = np.asarray(points_cam, dtype=np.float64) @ np.asarray(K).T
    return p[:, :2] / p[:, 2:3]
