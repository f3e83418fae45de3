"""Locomotion bins that follow the human's displacement: how many steps each bin is on.

A bin commands a fixed speed (``spec.LocomotionVelocity``: vx +0.2 / -0.1 m/s, vy 0.2 m/s, yaw
0.3 rad/s), so a bin that is on for L steps moves the robot by L times one step's displacement,
whatever speed the human had. Thresholding a low-passed velocity (the paper's rule) decides *where*
the body moves, but not *how far*: any speed above the threshold (0.04 m/s) became 0.2 m/s, and the
0.5 Hz low-pass spread a 0.2-0.3 m side step, and the stand after it, over its whole piece of
motion, so its lateral bins lasted 2.3 s for 1.4-1.75 s of stepping and the robot side-stepped
0.45 m for the human's 0.2-0.3 m. And a short turn in place (< ~0.3 rad) often got no yaw bin.

Here the thresholded bins keep their say on where motion happens and which way; each run of one
sign on one axis is then given the steps the human's displacement along that axis needs, measured
around the run on the stride-averaged body-frame velocity (the sway cancels; the filter's spread
does not count), at the displacement's centroid, clear of its neighbours (``match_displacement``).
Two limits keep the labels on the human's motion in time, as a policy trained on them needs: a
human faster than the bins is followed in time, not in distance (``max_stretch``), and one that
moves at half the bin's pace or more keeps its bins while it moves (``core_speed_fraction``).
Turns in place too short for the yaw low-pass are found on the light low-pass of the yaw rate
while the body does not translate (``turns_in_place``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import uniform_filter1d

from egohumanoid import spec
from egohumanoid.align.config import LocomotionConfig
from egohumanoid.align.locomotion import (
    bins_from_velocity,
    clean_runs,
    gait_filtered_velocities,
    local_velocities,
    lowpass,
    runs,
)


def signed_runs(col: np.ndarray) -> list[tuple[int, int, int]]:
    """(T,) values in {-1, 0, 1} -> [(start, stop, sign), ...] of its runs of one nonzero sign."""
    c = np.asarray(col)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], c, [0]])) != 0)
    return [(int(s), int(e), int(c[s])) for s, e in zip(edges[:-1], edges[1:]) if c[s] != 0]


def step_sizes(v: spec.LocomotionVelocity, step_s: float) -> np.ndarray:
    """(3, 2) displacement of one step of each bin [m, m, rad]: axis (vx, vy, yaw) x sign (+1, -1)."""
    return np.array([[v.vx_forward_m_s, v.vx_backward_m_s], [v.vy_m_s, v.vy_m_s], [v.yaw_rad_s, v.yaw_rad_s]]) * step_s


def _around_peak(d: np.ndarray, level: float) -> tuple[int, int]:
    """(start, stop) of the run of ``d >= level`` that holds the maximum of ``d``; (0, 0) if none."""
    if not len(d) or d.max() < level:
        return 0, 0
    p = int(np.argmax(d))
    below = np.flatnonzero(d < level)
    return int(below[below < p].max() + 1) if np.any(below < p) else 0, int(below[below > p].min()) if np.any(
        below > p
    ) else len(d)


def match_displacement(
    bins: np.ndarray,
    pace: np.ndarray,
    sizes: np.ndarray,
    margin: int,
    max_stretch: float,
    core_fraction: float,
    timed_runs=(True, False, False),
    core_axes=(True, True, False),
) -> np.ndarray:
    """Give each run of ``bins`` (T, 3) the number of steps its displacement needs.

    ``pace`` (T, 3) is the human's body-frame displacement per step [m, m, rad] averaged over a stride
    (its sum over a window is the displacement between the stride-averaged poses at the window's
    ends: the gait's sway cancels), ``sizes`` (3, 2) one bin step's displacement per axis and sign.
    A run's displacement is summed over the run and up to ``margin`` steps on each side (never past
    the midpoint of the gap to its neighbour on the same axis) and rounded to whole steps (0 removes
    the run), centred on the displacement's centroid. Where the human's pace reaches ``core_fraction``
    of the bin's, the bin stays on while it does (around the peak pace; the bins say which way the
    human moves while it moves: a walk at 0.6x the bin speed keeps its bins, and the robot goes
    further than the human; only on ``core_axes``: while turning, heading sway leaks through the
    stride average). A human faster than the bins is followed in time: the run lasts as long as the
    human's motion, at most ``max_stretch`` times. The motion's extent is the run itself on the axes
    whose thresholded runs start and stop with the motion (``timed_runs``: vx, from the light
    low-pass); on the others (vy and yaw, from the 0.5 Hz low-pass, whose runs can be shorter than a
    1 s turn) it also takes the steps where the pace is at least half its peak. Runs stay clear of
    their neighbours on their axis."""
    T = len(bins)
    out = np.zeros_like(bins)
    for k in range(bins.shape[1]):
        rs = signed_runs(bins[:, k])
        placed_end = 0
        for i, (s, e, sg) in enumerate(rs):
            next_s = rs[i + 1][0] if i + 1 < len(rs) else T
            lo = max(s - margin, (rs[i - 1][1] + s) // 2 if i else 0)
            hi = min(e + margin, (e + next_s + 1) // 2)
            d = sg * pace[lo:hi, k]
            size = sizes[k, 0 if sg > 0 else 1]
            total = float(d.sum())
            n = int(round(total / size)) if total > 0 else 0
            if n <= 0:
                continue
            core = _around_peak(d, core_fraction * size) if core_axes[k] else (0, 0)
            w = np.clip(d, 0.0, None)
            centroid = lo + float(np.sum(w * (np.arange(len(w)) + 0.5)) / w.sum())
            ms, me = s, e
            if not timed_runs[k]:
                half = np.flatnonzero(d >= 0.5 * d.max())
                ms, me = min(s, lo + int(half[0])), max(e, lo + int(half[-1]) + 1)
            if n >= me - ms:  # as fast as the bins or faster: the human's motion
                n = min(n, int(math.ceil(max_stretch * (me - ms) - 1e-9)))
                start = ms - (n - (me - ms)) // 2 if timed_runs[k] else int(round(centroid - n / 2))
            elif core[1] - core[0] >= n:  # at a bin's pace: on while it moves
                start, n = lo + core[0], core[1] - core[0]
            else:  # slower: the steps its displacement needs, at its centroid
                start = int(round(centroid - n / 2))
            n = min(n, next_s - placed_end)
            if n <= 0:
                continue
            start = int(np.clip(start, placed_end, next_s - n))
            out[start : start + n, k] = sg
            placed_end = start + n
    return out


def turns_in_place(
    bins: np.ndarray,
    light_yaw: np.ndarray,
    pace_yaw: np.ndarray,
    threshold: float,
    off_fraction: float,
    min_steps: int,
    max_gap: int,
    margin: int,
    min_turn_rad: float,
) -> np.ndarray:
    """Add yaw runs to ``bins`` (T, 3) for turns too short for the gait low-pass: where the light
    low-pass of the yaw rate ``light_yaw`` (T,) [rad/s] crosses ``threshold`` while no bin is on (the
    turn: the run of steps above ``off_fraction`` of it around the crossing, at least ``min_steps``
    long; bursts less than ``max_gap`` steps apart joined: heading sway dips the rate mid-turn), and
    the heading turns by at least ``min_turn_rad`` (``pace_yaw`` (T,) [rad per step] summed over the
    burst and ``margin`` steps around it). While the body translates, heading sway crosses the
    threshold: those steps are skipped. How long each run lasts is left to ``match_displacement``."""
    out = bins.copy()
    still = ~np.any(bins != 0, axis=1)
    rate = np.abs(light_yaw) / threshold
    above = clean_runs((rate > off_fraction) & still, max_gap, 0)
    for s, e in runs(above):
        turn = float(pace_yaw[max(s - margin, 0) : e + margin].sum())
        if rate[s:e].max() > 1.0 and e - s >= min_steps and abs(turn) >= min_turn_rad:
            out[s:e, 2] = np.sign(turn)
    return out


def locomotion_bins(
    pos_xy: np.ndarray,
    heading: np.ndarray,
    rate_hz: float,
    step: int,
    cfg: LocomotionConfig,
    speeds: spec.LocomotionVelocity | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Pelvis path (N, 2) and heading (N,) on the grid -> (T, 3) window-mean velocities (the gait
    filter's) and bins (T = ceil(N / step)): thresholded (``cfg.discretisation`` "threshold", the
    paper's rule) or with each run's length matched to the human's displacement ("displacement", at
    ``speeds``, default the action space's bin velocities)."""
    vel = gait_filtered_velocities(pos_xy, heading, rate_hz, cfg)
    vel_mean, bins = bins_from_velocity(vel, step, cfg)
    if cfg.discretisation == "threshold":
        return vel_mean, bins
    raw = local_velocities(pos_xy, heading, 1.0 / rate_hz)
    starts = np.arange(0, len(raw), step)
    counts = np.diff(np.append(starts, len(raw)))
    light_yaw = np.add.reduceat(lowpass(raw[:, 2], cfg.motion_lowpass_hz, rate_hz), starts) / counts
    stride = max(int(round(cfg.pace_window_s * rate_hz)), 1)
    pace = np.add.reduceat(uniform_filter1d(raw, stride, axis=0, mode="constant"), starts, axis=0) / rate_hz
    step_s = step / rate_hz
    margin = int(round(cfg.bin_margin_s / step_s))
    bins = turns_in_place(
        bins,
        light_yaw,
        pace[:, 2],
        cfg.yaw_threshold_rad_s,
        cfg.motion_off_fraction,
        max(int(round(cfg.min_motion_s / step_s)), 1),
        int(round(cfg.pace_window_s / step_s)),
        margin,
        cfg.min_turn_rad,
    )
    sizes = step_sizes(speeds or spec.LocomotionVelocity(), step_s)
    return vel_mean, match_displacement(bins, pace, sizes, margin, cfg.max_stretch, cfg.core_speed_fraction)


def integrate_bins(bins: np.ndarray, v: spec.LocomotionVelocity, step_s: float, start=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The planar path (T + 1, 3) = (x, y, yaw) that bins (T, 3) command from ``start``, each step's
    body-frame velocity held for ``step_s`` (heading at the step's midpoint): what the robot's base
    does with ideal tracking, to compare with the human's path."""
    vel = v.to_velocity(np.asarray(bins))
    out = np.zeros((len(vel) + 1, 3))
    out[0] = start
    for i, (vx, vy, w) in enumerate(vel):
        x, y, th = out[i]
        mid = th + 0.5 * w * step_s
        c, s = math.cos(mid), math.sin(mid)
        out[i + 1] = (x + (c * vx - s * vy) * step_s, y + (s * vx + c * vy) * step_s, th + w * step_s)
    return out
