"""Grippers from hand joints: low-pass, Savitzky-Golay, finger bend, hysteresis. No prior on the
number of grasps.

Finger bend = curvature at the midpoint of a quadratic fitted (least squares) to the finger's
joint polyline, times the polyline's length: dimensionless, so it does not depend on hand size;
0 for a straight finger, about the arc's angle [rad] for a circular arc up to ~1 rad (within 5%),
monotonic (over-estimating) beyond. The hand's signal is
the mean over the configured fingers. Tracking loss holds the last state.

:func:`grasp_states` is the offline (zero-phase) version; :class:`CausalGripper` the streaming one,
with :func:`grasp_states_causal` its batch equivalent (same numbers, tested).
"""

from __future__ import annotations

from collections import deque

import numpy as np
from scipy.signal import butter, savgol_coeffs, sosfilt, sosfilt_zi

from egohumanoid.align.config import GripperConfig
from egohumanoid.align.locomotion import lowpass
from egohumanoid.formats.human_hdf5 import FINGERS
from egohumanoid.geometry.so3 import savgol


def _fit_matrix(k: int) -> np.ndarray:
    t = np.linspace(-1.0, 1.0, k)
    return np.linalg.pinv(np.stack([np.ones(k), t, t * t], axis=1))  # (3, k): a, b, c


def finger_bend(hand_pos: np.ndarray, fingers: tuple[str, ...]) -> np.ndarray:
    """(N, 26, 3) hand joints -> (N,) mean bend over ``fingers`` (dimensionless, ~ total bend [rad])."""
    out = np.zeros(hand_pos.shape[0])
    for name in fingers:
        if name not in FINGERS:
            raise ValueError(f"unknown finger '{name}' (known: {list(FINGERS)})")
        idx = FINGERS[name]
        P = hand_pos[:, idx]  # (N, k, 3)
        coef = np.einsum("ck,nkd->ncd", _fit_matrix(len(idx)), P)  # (N, 3, 3)
        d1, d2 = coef[:, 1], 2.0 * coef[:, 2]  # p'(0), p''(0)
        speed = np.linalg.norm(d1, axis=1)
        kappa = np.linalg.norm(np.cross(d1, d2), axis=1) / np.maximum(speed, 1e-9) ** 3
        length = np.linalg.norm(np.diff(P, axis=1), axis=2).sum(axis=1)
        out += kappa * length
    return out / max(len(fingers), 1)


def hysteresis(
    x: np.ndarray, close_above: float, open_below: float, valid: np.ndarray | None = None, initial: int = 0
) -> np.ndarray:
    """Binary state with hysteresis, vectorised; invalid samples hold the last state."""
    ev = np.zeros(len(x), dtype=np.int8)
    ev[x > close_above] = 1
    ev[x < open_below] = -1
    if valid is not None:
        ev[~valid] = 0
    last = np.maximum.accumulate(np.where(ev != 0, np.arange(len(x)), -1))
    return np.where(last >= 0, ev[np.maximum(last, 0)] == 1, bool(initial)).astype(np.uint8)


def grasp_signal(hand_pos: np.ndarray, cfg: GripperConfig, rate_hz: float) -> np.ndarray:
    """Offline smoothing (zero-phase low-pass, then Savitzky-Golay) -> (N,) mean bend."""
    n = hand_pos.shape[0]
    flat = hand_pos.reshape(n, -1)
    flat = lowpass(flat, cfg.lowpass_hz, rate_hz)
    flat = savgol(flat, cfg.sg_window, cfg.sg_order)
    return finger_bend(flat.reshape(hand_pos.shape), cfg.fingers)


def grasp_states(
    hand_pos: np.ndarray, valid: np.ndarray, cfg: GripperConfig, rate_hz: float
) -> tuple[np.ndarray, np.ndarray]:
    """(N, 26, 3) gap-filled joints and (N,) validity -> (N,) states {0, 1} and the (N,) signal."""
    sig = grasp_signal(hand_pos, cfg, rate_hz)
    return hysteresis(sig, cfg.close_above, cfg.open_below, valid), sig


class CausalGripper:
    """Streaming gripper state: causal Butterworth, causal Savitzky-Golay (fit evaluated at the
    newest sample), bend, hysteresis. ``update(joints)`` per sample at ``rate_hz``; pass ``None``
    (or NaN joints) on tracking loss to hold the state."""

    def __init__(self, cfg: GripperConfig, rate_hz: float):
        self.cfg = cfg
        self._sos = butter(2, cfg.lowpass_hz, fs=rate_hz, output="sos") if 0 < cfg.lowpass_hz < rate_hz / 2 else None
        self._coeffs = savgol_coeffs(cfg.sg_window, cfg.sg_order, pos=cfg.sg_window - 1, use="dot")
        self._zi = None
        self._buf: deque = deque(maxlen=cfg.sg_window)
        self.state = 0
        self.signal = float("nan")

    def update(self, joints: np.ndarray | None) -> int:
        if joints is None or not np.all(np.isfinite(joints)):
            return self.state
        x = np.asarray(joints, dtype=np.float64).reshape(1, -1)
        if self._sos is not None:
            if self._zi is None:
                self._zi = sosfilt_zi(self._sos)[:, :, None] * x[0][None, None, :]
            x, self._zi = sosfilt(self._sos, x, axis=0, zi=self._zi)
        self._buf.append(x[0])
        if len(self._buf) < self.cfg.sg_window:
            y = x[0]
        else:
            y = self._coeffs @ np.asarray(self._buf)
        self.signal = float(finger_bend(y.reshape(1, 26, 3), self.cfg.fingers)[0])
        if self.signal > self.cfg.close_above:
            self.state = 1
        elif self.signal < self.cfg.open_below:
            self.state = 0
        return self.state


def grasp_states_causal(hand_pos: np.ndarray, valid: np.ndarray, cfg: GripperConfig, rate_hz: float) -> np.ndarray:
    """Batch form of :class:`CausalGripper` over (N, 26, 3) joints; (N,) states."""
    n = hand_pos.shape[0]
    ok = valid & np.all(np.isfinite(hand_pos.reshape(n, -1)), axis=1)
    x = hand_pos[ok].reshape(int(ok.sum()), -1)
    if len(x) == 0:
        return np.zeros(n, dtype=np.uint8)
    if 0 < cfg.lowpass_hz < rate_hz / 2:
        sos = butter(2, cfg.lowpass_hz, fs=rate_hz, output="sos")
        x, _ = sosfilt(sos, x, axis=0, zi=sosfilt_zi(sos)[:, :, None] * x[0][None, None, :])
    w = cfg.sg_window
    y = x.copy()
    if len(x) >= w:
        c = savgol_coeffs(w, cfg.sg_order, pos=w - 1, use="dot")
        win = np.lib.stride_tricks.sliding_window_view(x, w, axis=0)  # (M, D, w)
        y[w - 1 :] = np.einsum("mdw,w->md", win, c)
    sig = finger_bend(y.reshape(-1, 26, 3), cfg.fingers)
    states_ok = hysteresis(sig, cfg.close_above, cfg.open_below)
    full = np.zeros(n, dtype=np.int64) - 1
    full[ok] = states_ok
    last = np.maximum.accumulate(np.where(full >= 0, np.arange(n), -1))
    return np.where(last >= 0, full[np.maximum(last, 0)], 0).astype(np.uint8)
