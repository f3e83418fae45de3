"""Lower body: pelvis trajectory -> discrete (vx, vy, yaw) bins and delta height at 20 Hz.

Signs follow the base frame: +vx forward, +vy left, +yaw counter-clockwise seen from above.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, sosfiltfilt

from egohumanoid.align.config import LocomotionConfig


@dataclass
class LocomotionResult:
    velocities: np.ndarray   # (T, 3) window-averaged (vx, vy, yaw rate) [m/s, m/s, rad/s]
    bins: np.ndarray         # (T, 3) in {-1, 0, 1}
    delta_height: np.ndarray # (T,) [m]


def lowpass(x: np.ndarray, cutoff_hz: float, rate_hz: float, order: int = 2) -> np.ndarray:
    """Zero-phase Butterworth low-pass along axis 0 (returns x when cutoff is 0 or the series is short)."""
    if cutoff_hz <= 0 or cutoff_hz >= rate_hz / 2:
        return x
    sos = butter(order, cutoff_hz, fs=rate_hz, output="sos")
    padlen = 3 * (2 * len(sos) + 1)
    if len(x) <= padlen:
        return x
    return sosfiltfilt(sos, x, axis=0)


def local_velocities(pos_xy: np.ndarray, heading: np.ndarray, dt: float) -> np.ndarray:
    """World displacement by centred differences, projected on the local frame; yaw rate from the
    heading. (N, 2), (N,) -> (N, 3)."""
    v = np.gradient(pos_xy, dt, axis=0)
    c, s = np.cos(heading), np.sin(heading)
    return np.stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1], np.gradient(heading, dt)], axis=1)


def window_mean(x: np.ndarray, starts: np.ndarray, length: int) -> np.ndarray:
    """Mean of x[s : s + length] for each start (clipped at the end)."""
    csum = np.concatenate([np.zeros((1,) + x.shape[1:]), np.cumsum(x, axis=0)])
    stop = np.minimum(starts + length, len(x))
    cnt = (stop - starts).reshape((-1,) + (1,) * (x.ndim - 1))
    return (csum[stop] - csum[starts]) / np.maximum(cnt, 1)


def quantise(vel: np.ndarray, thresholds: tuple[float, float, float]) -> np.ndarray:
    """(T, 3) velocities -> bins in {-1, 0, 1} by sign where |v| exceeds the threshold."""
    th = np.asarray(thresholds)
    return (np.sign(vel) * (np.abs(vel) > th) + 0.0).astype(np.float32)   # + 0.0: no -0.0 in the data


def gait_filtered_velocities(pos_xy: np.ndarray, heading: np.ndarray, rate_hz: float, cutoff_hz: float) -> np.ndarray:
    """Velocities (N, 3) from the pelvis path and heading after a zero-phase low-pass that removes
    gait sway (pelvis yaw and lateral sway at stride frequency). The low-pass acts on positions and
    heading, before differentiation, so the noisy end samples are not amplified into a transient."""
    return local_velocities(lowpass(pos_xy, cutoff_hz, rate_hz), lowpass(heading, cutoff_hz, rate_hz), 1.0 / rate_hz)


def bins_from_velocity(vel_grid: np.ndarray, step: int, cfg: LocomotionConfig,
                       threshold_scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) velocities on the grid -> (T, 3) window means and bins (T = ceil(N / step))."""
    starts = np.arange(0, len(vel_grid), step)
    mean = window_mean(vel_grid, starts, step)
    th = (cfg.vx_threshold_m_s * threshold_scale, cfg.vy_threshold_m_s * threshold_scale,
          cfg.yaw_threshold_rad_s * threshold_scale)
    return mean, quantise(mean, th)


def delta_height(z_steps: np.ndarray) -> np.ndarray:
    """Step-to-step change of pelvis height at the action rate; 0 for the first step."""
    return np.concatenate([[0.0], np.diff(z_steps)]) if len(z_steps) else np.zeros(0)
