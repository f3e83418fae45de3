"""``egohumanoid bench align --json``: action-alignment throughput on one core.

A synthetic human recording (official HDF5 format, ~100 Hz) is read once and tiled in time into
a long recording; ``frames_per_s`` is recorded frames aligned per second of wall time on one
core (the process is pinned to one CPU). Target: >= 20,000 frames/s (an hour of 100 Hz data in
under 20 s). The baseline, measured in the same run, is the same algorithm written as a
per-frame Python loop (``naive_align``), on a prefix of the recording.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

TARGET_FRAMES_PER_S = 20_000


def add_arguments(p) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--minutes", type=float, default=10.0, help="length of the tiled recording [min]")
    p.add_argument("--repeats", type=int, default=3, help="timed repetitions (best is reported)")
    p.add_argument("--baseline-frames", type=int, default=1500, help="frames for the per-frame baseline")


def _pin_one_core() -> int:
    try:
        cpus = sorted(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpus[-1]})
        return 1
    except (AttributeError, OSError):
        return 0


def tile_recording(rec, frames: int):
    """Repeat a recording in time until it has ``frames`` samples (timestamps continue)."""
    n = len(rec.t_s)
    reps = int(np.ceil(frames / n))
    span = rec.t_s[-1] - rec.t_s[0] + np.median(np.diff(rec.t_s))
    t = np.concatenate([rec.t_s + r * span for r in range(reps)])[:frames]
    cat = lambda a: np.concatenate([a] * reps)[:frames]  # noqa: E731
    return replace(
        rec,
        t_s=t,
        body_pos=cat(rec.body_pos),
        body_quat=cat(rec.body_quat),
        hand_pos=cat(rec.hand_pos),
        hand_valid=cat(rec.hand_valid),
        controller_pose=cat(rec.controller_pose),
    )


def naive_align(rec, cfg, frames: int) -> int:
    """The same pipeline as a per-frame loop (what vectorisation replaced): per-frame frames,
    per-output-sample SO(3) windows with scipy, per-frame curvature and hysteresis."""
    from scipy.signal import savgol_coeffs
    from scipy.spatial.transform import Rotation

    from egohumanoid.align.frames import PALM_RIGID, palm_template
    from egohumanoid.align.gripper import finger_bend
    from egohumanoid.formats.human_hdf5 import BODY

    n = min(frames, len(rec.t_s))
    w, o = cfg.upper_body.sg_window, cfg.upper_body.sg_order
    h = w // 2
    c = savgol_coeffs(w, o, use="dot")
    heading = np.zeros(n)
    R_hand = np.zeros((n, 2, 3, 3))
    p_hand = np.zeros((n, 2, 3))
    bend = np.zeros((n, 2))
    last = [None, None]
    tmpl = [palm_template(rec.hand_pos[:n, k], side, rec.hand_valid[:n, k]) for k, side in enumerate(("left", "right"))]
    for i in range(n):
        y = rec.body_pos[i, BODY["left_hip"]] - rec.body_pos[i, BODY["right_hip"]]
        heading[i] = np.arctan2(-y[0], y[1])
        Rb = Rotation.from_euler("z", heading[i]).as_matrix()
        for k in range(2):
            hp = (rec.hand_pos[i, k] - rec.body_pos[i, BODY["pelvis"]]) @ Rb
            if np.all(np.isfinite(hp)) or last[k] is None:
                last[k] = hp
            hp = last[k]  # tracking loss: hold the last valid hand
            # wrist frame: least-squares fit of the palm template (Kabsch), as frames.rigid_hand_frames
            B = hp[list(PALM_RIGID)]
            a, b = tmpl[k] - tmpl[k].mean(0), B - B.mean(0)
            U, _, Vt = np.linalg.svd(a.T @ b)
            D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
            R_hand[i, k] = Vt.T @ D @ U.T
            p_hand[i, k] = B.mean(0) - R_hand[i, k] @ tmpl[k].mean(0)
            bend[i, k] = finger_bend(hp[None], cfg.gripper.fingers)[0]
    state = [0, 0]
    for i in range(h, n - h, cfg.resample.downsample):
        for k in range(2):
            ref = Rotation.from_matrix(R_hand[i, k])
            tang = np.zeros(3)
            for j in range(w):
                tang += c[j] * (ref.inv() * Rotation.from_matrix(R_hand[i - h + j, k])).as_rotvec()
            _ = (ref * Rotation.from_rotvec(tang)).as_matrix()
            _ = c @ p_hand[i - h : i + h + 1, k]
            if bend[i, k] > cfg.gripper.close_above:
                state[k] = 1
            elif bend[i, k] < cfg.gripper.open_below:
                state[k] = 0
    return n


def main(args) -> int:
    from egohumanoid.align.config import load_align_config
    from egohumanoid.align.human_actions import align_human_recording
    from egohumanoid.formats.human_hdf5 import read_human_hdf5
    from egohumanoid.formats.synthetic import SyntheticConfig, generate

    pinned = _pin_one_core()
    cfg = load_align_config()
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "bench.hdf5"
        print("bench align: generating a synthetic recording", file=sys.stderr)
        generate(path, SyntheticConfig(seed=7))
        t0 = time.perf_counter()
        rec = read_human_hdf5(path)
        read_s = time.perf_counter() - t0
    frames = int(args.minutes * 60 * 100)
    long = tile_recording(rec, frames)
    best = np.inf
    for r in range(args.repeats):
        print(f"bench align: aligning {frames} frames ({r + 1}/{args.repeats})", file=sys.stderr)
        t0 = time.perf_counter()
        ep = align_human_recording(long, cfg)
        best = min(best, time.perf_counter() - t0)
    cfg_pt = load_align_config(overrides={"locomotion": {"heading": "path_tangent"}})
    t0 = time.perf_counter()
    align_human_recording(long, cfg_pt)
    pt_s = time.perf_counter() - t0
    print(f"bench align: per-frame baseline on {args.baseline_frames} frames", file=sys.stderr)
    t0 = time.perf_counter()
    nb = naive_align(long, cfg, args.baseline_frames)
    base_s = time.perf_counter() - t0
    fps = frames / best
    result = {
        "benchmark": "align",
        "frames_per_s": round(fps, 1),
        "target_frames_per_s": TARGET_FRAMES_PER_S,
        "meets_target": bool(fps >= TARGET_FRAMES_PER_S),
        "recording_frames": frames,
        "recording_minutes_at_100hz": round(frames / 6000.0, 2),
        "align_s": round(best, 4),
        "steps_out": len(ep),
        "hour_of_data_s": round(360_000 / fps, 2),
        "baseline": {
            "name": "same algorithm as a per-frame Python loop",
            "frames": nb,
            "frames_per_s": round(nb / base_s, 1),
        },
        "speedup_vs_baseline": round(fps / (nb / base_s), 1),
        "path_tangent_heading_frames_per_s": round(frames / pt_s, 1),
        "read_hdf5_frames_per_s": round(len(rec.t_s) / read_s, 1),
        "end_to_end_frames_per_s": round(1.0 / (read_s / len(rec.t_s) + best / frames), 1),
        "single_core": bool(pinned),
        "repeats": args.repeats,
    }
    if args.json:
        print(json.dumps(result))
    else:
        for k, v in result.items():
            print(f"{k:36s} {v}")
    return 0
