"""Frames from joint positions, never from tracker axes (those differ between devices and SDKs).

Base frame (spec): origin at the pelvis, z up, y = left hip - right hip made horizontal,
x = y cross z, the facing direction. It is heading-only, so its rotation is Rz(heading).

End-effector frame (spec): origin at the palm centre, x toward the fingers (wrist -> middle
knuckle), z out of the back of the hand, y = z cross x. The across-hand direction is
index knuckle - little knuckle for the right hand and its negative for the left, so the same
formula gives the back-of-hand normal for both. Knuckles (OpenXR "proximal" joints) rather than
the metacarpal joints: those sit at the bases of the metacarpal bones, close together near the
wrist, and give a short, noisy across-hand baseline.
"""

from __future__ import annotations

import numpy as np

from egohumanoid.data.human_hdf5 import BODY, HAND


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 1e-12, n, 1.0)


def rot_z(heading: np.ndarray) -> np.ndarray:
    """(N,) yaw [rad] -> (N, 3, 3) rotations about z."""
    c, s = np.cos(heading), np.sin(heading)
    R = np.zeros(np.shape(heading) + (3, 3))
    R[..., 0, 0], R[..., 0, 1] = c, -s
    R[..., 1, 0], R[..., 1, 1] = s, c
    R[..., 2, 2] = 1.0
    return R


def facing_heading(body_pos: np.ndarray) -> np.ndarray:
    """(N, 24, 3) z-up body joints -> (N,) unwrapped facing heading [rad] from the hip line."""
    return hip_line_heading(body_pos[:, BODY["left_hip"]], body_pos[:, BODY["right_hip"]])


def hip_line_heading(left_hip: np.ndarray, right_hip: np.ndarray) -> np.ndarray:
    """(N, 3) hip positions -> (N,) unwrapped heading of x = y cross z, y = left - right made horizontal."""
    y = left_hip[:, :2] - right_hip[:, :2]
    # x = y cross z = (y_y, -y_x): heading = atan2(x_y, x_x).
    return np.unwrap(np.arctan2(-y[:, 0], y[:, 1]))


def path_tangent_heading(pos_xy: np.ndarray, dt: float, min_speed: float) -> np.ndarray:
    """The paper's heading: tangent of the (smoothed) path by centred differences, held where the
    speed is below ``min_speed``, with a continuity constraint: a jump over 90 deg between samples
    is taken as a reversal of the direction of travel, not a turn (so walking backwards keeps the
    heading). It cannot represent turning in place or side steps, which is why it is not the default.
    """
    v = np.gradient(pos_xy, dt, axis=0)
    speed = np.linalg.norm(v, axis=1)
    moving = speed > min_speed
    theta = np.arctan2(v[:, 1], v[:, 0])
    if not moving.any():
        return np.zeros(len(pos_xy))
    idx = np.arange(len(theta))
    src = np.maximum.accumulate(np.where(moving, idx, -1))
    src = np.where(src < 0, np.argmax(moving), src)
    theta = theta[src]
    d = np.angle(np.exp(1j * np.diff(theta)))
    flip = np.abs(d) > np.pi / 2
    d = np.angle(np.exp(1j * (d - np.pi * flip)))
    return theta[0] + np.concatenate([[0.0], np.cumsum(d)])


def hand_frames(hand_pos: np.ndarray, side: str) -> tuple[np.ndarray, np.ndarray]:
    """(N, 26, 3) hand joints -> rotations (N, 3, 3) and palm positions (N, 3) of the EE frame."""
    sign = 1.0 if side == "right" else -1.0
    x = _unit(hand_pos[:, HAND["middle_proximal"]] - hand_pos[:, HAND["wrist"]])
    across = sign * (hand_pos[:, HAND["index_proximal"]] - hand_pos[:, HAND["little_proximal"]])
    z = _unit(np.cross(x, across))
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1), hand_pos[:, HAND["palm"]].copy()
