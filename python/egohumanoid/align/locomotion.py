"""Lower body: pelvis trajectory -> discrete (vx, vy, yaw) bins and delta height at 20 Hz.

Signs follow the base frame: +vx forward, +vy left, +yaw counter-clockwise seen from above.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, filtfilt, sosfiltfilt

from egohumanoid.align.config import LocomotionConfig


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
    return (np.sign(vel) * (np.abs(vel) > th) + 0.0).astype(np.float32)  # + 0.0: no -0.0 in the data


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(N,) bool -> [(start, stop), ...] of its True runs."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def hysteresis(score: np.ndarray, on: float, off: float) -> np.ndarray:
    """(N,) -> bool: switches on above ``on``, off below ``off`` (off <= on)."""
    decided = (score > on) | (score <= off)  # samples that set the state; others keep it
    last = np.maximum.accumulate(np.where(decided, np.arange(len(score)), -1))
    return np.where(last >= 0, score[np.maximum(last, 0)] > on, False)


def clean_runs(mask: np.ndarray, min_gap: int, min_run: int) -> np.ndarray:
    """Close False gaps shorter than ``min_gap`` samples between True runs, then drop True runs
    shorter than ``min_run``."""
    m = mask.copy()
    r = runs(m)
    for (_, e0), (s1, _) in zip(r, r[1:]):
        if s1 - e0 < min_gap:
            m[e0:s1] = True
    for s0, e0 in runs(m):
        if e0 - s0 < min_run:
            m[s0:e0] = False
    return m


def segment_lowpass(x: np.ndarray, segments: list[tuple[int, int]], cutoff_hz: float, rate_hz: float) -> np.ndarray:
    """Zero-phase low-pass of x (N, C) within each segment on its own (Gustafsson's initial
    conditions at both ends), so that no segment's values leak into its neighbours; a segment too
    short for the filter gets its mean. Samples outside every segment are 0."""
    out = np.zeros_like(x)
    if cutoff_hz <= 0 or cutoff_hz >= rate_hz / 2:
        for s, e in segments:
            out[s:e] = x[s:e]
        return out
    b, a = butter(2, cutoff_hz, fs=rate_hz)
    min_len = int(round(rate_hz / cutoff_hz / 4))  # a quarter of the filter's period
    for s, e in segments:
        if e - s < max(min_len, 8):
            out[s:e] = x[s:e].mean(axis=0)
        else:
            # Pad both ends with the mean of the segment's nearest 1 / cutoff seconds (the gait's sway,
            # at or above the cutoff, averages out over it), long enough for the filter to settle on it.
            seg = x[s:e]
            k = min(len(seg), int(round(rate_hz / cutoff_hz)))
            pad = int(round(2 * rate_hz / cutoff_hz))
            ext = np.concatenate(
                [
                    np.repeat(seg[:k].mean(axis=0, keepdims=True), pad, 0),
                    seg,
                    np.repeat(seg[-k:].mean(axis=0, keepdims=True), pad, 0),
                ]
            )
            out[s:e] = filtfilt(b, a, ext, axis=0, padlen=0)[pad:-pad]
    return out


def gait_filtered_velocities(
    pos_xy: np.ndarray, heading: np.ndarray, rate_hz: float, cfg: LocomotionConfig
) -> np.ndarray:
    """Body-frame velocities (N, 3) = (vx, vy, yaw rate) from the pelvis path and heading, with the
    gait's sway removed and stops kept sharp.

    1. The world displacement is projected on the heading sample by sample, before any filtering
       (a world-frame filter put a turn's heading on the walk that followed it: a false lateral
       velocity).
    2. Forward speed does not swing through zero with the gait, so vx takes only a light low-pass
       (``motion_lowpass_hz``): a walk's bin starts and ends with the walk (to a fraction of a
       second), also when a stand, a side step or a turn follows. Lateral and yaw velocity do swing
       with the stride (sway), so sideways motion and turning are found on the strong low-pass.
       A sample moves when the forward state is on or either of those exceeds its threshold
       (hysteresis down to ``motion_off_fraction`` of it; pauses and bursts shorter than
       ``min_stand_s`` / ``min_motion_s`` are closed / dropped). Outside motion every velocity is 0.
    3. Lateral and yaw velocities swing through zero at the stride frequency (sway): they take the
       strong low-pass (``gait_lowpass_hz``), run within each piece of motion on its own (the
       pieces split where the forward state changes), so a stand, a walk or a side step is never
       averaged with its neighbours.
    """
    dt = 1.0 / rate_hz
    raw = local_velocities(pos_xy, heading, dt)
    light = lowpass(raw, cfg.motion_lowpass_hz, rate_hz)
    heavy = segment_lowpass(raw, [(0, len(raw))], cfg.gait_lowpass_hz, rate_hz)  # no end transients
    th = np.array([cfg.vx_threshold_m_s, cfg.vy_threshold_m_s, cfg.yaw_threshold_rad_s])
    off = cfg.motion_off_fraction
    fwd = hysteresis(light[:, 0] / th[0], 1.0, off).astype(np.int8) - hysteresis(-light[:, 0] / th[0], 1.0, off)
    sideways_or_turning = hysteresis(np.max(np.abs(heavy[:, 1:]) / th[1:], axis=1), 1.0, off)
    moving = clean_runs(
        (fwd != 0) | sideways_or_turning, int(round(cfg.min_stand_s * rate_hz)), int(round(cfg.min_motion_s * rate_hz))
    )
    fwd[~moving] = 0
    pieces = []
    for s, e in runs(moving):
        cut = s + 1 + np.flatnonzero(np.diff(fwd[s:e]) != 0)
        edges = [s, *cut.tolist(), e]
        pieces += list(zip(edges[:-1], edges[1:]))
    out = segment_lowpass(raw, pieces, cfg.gait_lowpass_hz, rate_hz)
    out[:, 0] = np.where(moving, light[:, 0], 0.0)
    return out


def bins_from_velocity(
    vel_grid: np.ndarray, step: int, cfg: LocomotionConfig, threshold_scale: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) velocities on the grid -> (T, 3) window means and bins (T = ceil(N / step))."""
    starts = np.arange(0, len(vel_grid), step)
    mean = window_mean(vel_grid, starts, step)
    th = (
        cfg.vx_threshold_m_s * threshold_scale,
        cfg.vy_threshold_m_s * threshold_scale,
        cfg.yaw_threshold_rad_s * threshold_scale,
    )
    return mean, quantise(mean, th)


def delta_height(z_steps: np.ndarray) -> np.ndarray:
    """Step-to-step change of pelvis height at the action rate, forward: step k's action is the change
    from step k to step k + 1 (as the wrist deltas, align/upper_body.py: executing step k's action moves
    the robot to step k + 1's pose); 0 for the last step."""
    return np.concatenate([np.diff(z_steps), [0.0]]) if len(z_steps) else np.zeros(0)


def _mirrored_lowpass(x: np.ndarray, cutoff_hz: float, rate_hz: float) -> np.ndarray:
    """Zero-phase low-pass with mirrored ends 2 / cutoff long. A recording that starts or ends mid-walk
    keeps its gait bob's mean level there (an odd extension about a bob's crest, or a pad with the
    nearby mean, steps by up to the bob and makes a 2-3 cm/s height rate at the ends); one that starts
    mid-squat loses the squat's first moments."""
    sos = butter(2, cutoff_hz, fs=rate_hz, output="sos")
    return sosfiltfilt(sos, x, padtype="even", padlen=min(len(x) - 1, int(round(2 * rate_hz / cutoff_hz))))


def height_commands(z: np.ndarray, rate_hz: float, steps: np.ndarray, cfg: LocomotionConfig) -> np.ndarray:
    """The stand/squat primitive: (N,) pelvis height on the grid -> (T,) height change per step at
    ``steps``, 0 where the body neither squats nor stands up.

    The paper thresholds the inter-frame height changes (main text) of the differenced height
    (appendix). A walking human's pelvis bobs by 1-2.5 cm at the step frequency (near 2 Hz): as plain
    differences that is a +-4 mm height command every step of every walk, as large as a slow squat's,
    so no threshold on the differences tells them apart, and a robot trained on it bobs its base.
    Where the height moves is found instead on a zero-phase low-pass below the step frequency
    (``height_lowpass_hz``): its rate against ``height_rate_m_s`` with hysteresis
    (``motion_off_fraction``), pauses shorter than ``min_stand_s`` closed, bursts shorter than
    ``min_motion_s`` dropped. Inside those runs a step's command is its change of the height
    low-passed at ``height_smooth_hz`` (a squat keeps its timing and depth; a walk that begins while
    the low-passed rate still runs out adds little of its bob), outside it is 0."""
    if cfg.height_lowpass_hz <= 0 or len(z) < 8:
        return delta_height(z[steps])
    rate = np.gradient(_mirrored_lowpass(z, cfg.height_lowpass_hz, rate_hz), 1.0 / rate_hz)
    moving = hysteresis(np.abs(rate) / cfg.height_rate_m_s, 1.0, cfg.motion_off_fraction)
    moving = clean_runs(moving, int(round(cfg.min_stand_s * rate_hz)), int(round(cfg.min_motion_s * rate_hz)))
    smooth = _mirrored_lowpass(z, cfg.height_smooth_hz, rate_hz) if cfg.height_smooth_hz > 0 else z
    d = delta_height(smooth[steps])
    # step k's change spans the samples after step k up to step k + 1
    csum = np.concatenate([[0], np.cumsum(moving)])
    nxt = np.concatenate([steps[1:], [steps[-1]]])
    return np.where(csum[nxt + 1] - csum[steps + 1] > 0, d, 0.0)
