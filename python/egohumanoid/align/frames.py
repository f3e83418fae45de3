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

from egohumanoid.formats.human_hdf5 import BODY, HAND
from egohumanoid.geometry.so3 import rot_z


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 1e-12, n, 1.0)


def base_R_pelvis(R_world_pelvis: np.ndarray) -> np.ndarray:
    """(..., 3, 3) pelvis link orientation in the world -> its orientation in the base frame.

    The action space's base frame (config/action_space.yaml ``base_frame``): origin at the pelvis,
    z up (against gravity), x the heading of the pelvis link's x axis (yaw = atan2(R[1, 0], R[0, 0])),
    y left. So ``B_R_P = Rz(yaw)^T W_R_P``: the pelvis's roll and pitch, which is all that separates
    the two frames. The C++ twin is ``egohumanoid::base_frame::base_R_pelvis`` (base_frame.hpp),
    compared through the C ABI by tests/python/native/test_base_frame.py.
    """
    R = np.asarray(R_world_pelvis, dtype=np.float64)
    yaw = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    return np.swapaxes(rot_z(yaw), -1, -2) @ R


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
    if side not in ("left", "right"):
        raise ValueError(f"side must be 'left' or 'right', got '{side}'")
    sign = 1.0 if side == "right" else -1.0
    x = _unit(hand_pos[..., HAND["middle_proximal"], :] - hand_pos[..., HAND["wrist"], :])
    across = sign * (hand_pos[..., HAND["index_proximal"], :] - hand_pos[..., HAND["little_proximal"], :])
    z = _unit(np.cross(x, across))
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1), hand_pos[..., HAND["palm"], :].copy()


#: Joints rigid with the palm (OpenXR metacarpal joints sit at the bases of the metacarpal bones,
#: proximal joints at the knuckles; the thumb's metacarpal moves, so it is left out).
PALM_RIGID: tuple[int, ...] = tuple(
    HAND[j]
    for j in (
        "palm",
        "wrist",
        "index_metacarpal",
        "middle_metacarpal",
        "ring_metacarpal",
        "little_metacarpal",
        "index_proximal",
        "middle_proximal",
        "ring_proximal",
        "little_proximal",
    )
)
_TEMPLATE_SAMPLES = 4000  # samples the palm template's median is taken over (evenly spaced)


def palm_template(hand_pos: np.ndarray, side: str, valid: np.ndarray | None = None) -> np.ndarray:
    """(N, 26, 3) hand joints -> (len(PALM_RIGID), 3) palm-rigid joints in the EE frame, the median
    over (up to _TEMPLATE_SAMPLES of) the valid samples, re-expressed in the frame that
    :func:`hand_frames` gives for the template itself (so the fitted frame keeps its definition)."""
    ok = np.all(np.isfinite(hand_pos.reshape(len(hand_pos), -1)), axis=1)
    if valid is not None:
        ok &= valid
    idx = np.flatnonzero(ok)
    if len(idx) == 0:
        raise ValueError("palm_template: no valid sample")
    idx = idx[np.linspace(0, len(idx) - 1, min(len(idx), _TEMPLATE_SAMPLES)).astype(np.int64)]
    R0, p0 = hand_frames(hand_pos[idx], side)
    local = np.einsum("nji,nkj->nki", R0, hand_pos[idx][:, PALM_RIGID] - p0[:, None])
    tmpl = np.median(local, axis=0)
    full = np.zeros((26, 3))
    full[list(PALM_RIGID)] = tmpl
    Rt, pt = hand_frames(full, side)
    return (tmpl - pt) @ Rt  # Rt^T (tmpl - pt), row-wise


def _det3(M: np.ndarray) -> np.ndarray:
    """Determinants of (N, 3, 3) matrices (triple product of the columns)."""
    return np.einsum("ni,ni->n", np.cross(M[..., 0], M[..., 1]), M[..., 2])


def rigid_hand_frames(
    hand_pos: np.ndarray, side: str, valid: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """EE frames of (N, 26, 3) hand joints by a least-squares fit of the episode's palm template
    (:func:`palm_template`) to the palm-rigid joints of each sample (Kabsch, proper rotations
    only). Same convention as :func:`hand_frames`, less noise. -> (N, 3, 3), (N, 3)."""
    tmpl = palm_template(hand_pos, side, valid)
    P = hand_pos[:, PALM_RIGID]  # (N, m, 3)
    a_mean = tmpl.mean(axis=0)
    b_mean = P.mean(axis=1)
    H = (tmpl - a_mean).T @ (P - b_mean[:, None])  # (N, 3, 3) = sum_k a_k b_k^T
    U, _, Vt = np.linalg.svd(H)
    V = np.swapaxes(Vt, -1, -2)
    Ut = np.swapaxes(U, -1, -2)
    # det(V U^T) = det(V) det(U): the sign of a reflection, fixed so that R is a proper rotation
    d = _det3(V) * _det3(U)
    V[..., 2] *= np.where(d < 0, -1.0, 1.0)[:, None]
    R = V @ Ut
    p = b_mean - R @ a_mean  # the template's palm is its origin
    return R, p
