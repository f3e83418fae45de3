"""Upper body: wrist poses in the base frame, smoothed (translations by Savitzky-Golay, rotations
in the SO(3) tangent space), downsampled, and turned into the spec's deltas."""

from __future__ import annotations

import numpy as np

from egohumanoid.geometry.so3 import make_poses, pose_deltas, savgol, smooth_rotations


def smooth_wrist_poses(R: np.ndarray, p: np.ndarray, window: int, order: int, at: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations and (N, 3) positions at the grid rate -> (len(at), 4, 4) smoothed poses."""
    p_s = savgol(p, window, order)[at]
    R_s = smooth_rotations(R, window, order, at=at)
    return make_poses(R_s, p_s)


def wrist_actions(wrist_poses: np.ndarray) -> np.ndarray:
    """(T, 2, 4, 4) poses -> (T, 12) deltas (left 6, right 6); the last step's delta is zero."""
    t = len(wrist_poses)
    out = np.zeros((t, 12))
    if t > 1:
        for k in range(2):
            out[:-1, 6 * k : 6 * k + 6] = pose_deltas(wrist_poses[:, k])
    return out
