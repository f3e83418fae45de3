"""Synthetic human episodes in the official HDF5 format, with their ground truth.

A motion script (walk, side step, turn in place, squat, reach, grasp) drives a base trajectory
and wrist / finger motion; the generator adds gait sway (pelvis yaw and lateral sway at stride
frequency, vertical bob), tracker noise, timestamp jitter and hand-tracking dropouts (inactive
flag with NaN or zero rows), then writes y-up positions and x y z w quaternions with nanosecond
timestamps exactly as the official release does. The truth (base pose, wrist poses in the base
frame, locomotion bins, grippers) is returned at the 20 Hz step times of the aligned output.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from egohumanoid.formats.human_hdf5 import BODY, FINGERS, HAND, Y_UP_TO_Z_UP, write_human_hdf5
from egohumanoid.geometry.so3 import make_poses, rot_z


@dataclass(frozen=True)
class Segment:
    """One piece of the motion script; velocities in the base frame."""

    duration_s: float
    vx: float = 0.0  # [m/s], + forward
    vy: float = 0.0  # [m/s], + left
    yaw: float = 0.0  # [rad/s], + counter-clockwise
    height_rate: float = 0.0  # pelvis height change [m/s] (squat < 0)
    reach: float = 0.0  # 0..1 reach forward/up of both wrists
    grasp: tuple[float, float] = (0.0, 0.0)  # target finger closure (left, right), 0 open .. 1 closed
    name: str = ""


#: Default script, ~40 s: every primitive of the robot's teleoperation interface at least once.
DEFAULT_SCRIPT: tuple[Segment, ...] = (
    Segment(2.0, name="stand"),
    Segment(4.0, vx=0.35, name="walk"),
    Segment(1.5, name="stand"),
    Segment(3.0, vy=0.22, name="side_step_left"),
    Segment(1.5, name="stand"),
    Segment(3.5, yaw=0.6, name="turn_in_place_left"),
    Segment(1.5, reach=1.0, name="reach"),
    Segment(2.5, reach=1.0, grasp=(0.0, 1.0), name="grasp_right"),
    Segment(3.0, vx=-0.25, grasp=(0.0, 1.0), name="walk_back_holding"),
    Segment(1.5, grasp=(1.0, 1.0), name="grasp_both"),
    Segment(2.0, height_rate=-0.12, grasp=(1.0, 1.0), name="squat"),
    Segment(1.5, grasp=(1.0, 0.0), name="release_right"),
    Segment(2.0, height_rate=0.12, name="stand_up"),
    Segment(3.0, vy=-0.22, name="side_step_right"),
    Segment(3.5, yaw=-0.6, name="turn_in_place_right"),
    Segment(3.0, vx=0.35, yaw=0.35, name="walk_turning"),
    Segment(2.0, name="stand"),
)


@dataclass(frozen=True)
class SyntheticConfig:
    seed: int = 0
    rate_hz: float = 100.0  # nominal tracker rate [Hz]
    jitter_s: float = 0.001  # timestamp jitter (std) [s]
    body_noise_m: float = 0.0015  # tracker noise (std) on body joints [m]
    body_noise_range_m: tuple[float, float] | None = None  # if set: each body joint's own noise std, drawn
    # uniformly from this range (body tracking jitter of 3-8 mm) [m]
    hand_noise_m: float = 0.0015  # on hand joints [m]
    sway_yaw_rad: float = 0.08  # pelvis yaw sway amplitude while walking [rad]
    sway_lateral_m: float = 0.02  # lateral sway amplitude [m]
    bob_m: float = 0.01  # vertical bob amplitude [m]
    stride_hz: float = 0.9  # stride frequency [Hz]
    ramp_s: float = 0.3  # velocity ramps at segment boundaries [s]
    dropouts_per_hand: int = 2  # hand-tracking losses per hand
    dropout_s: tuple[float, float] = (0.2, 0.6)
    t0_ns: int = 1_700_000_000_000_000_000  # first timestamp [ns]
    script: tuple[Segment, ...] = DEFAULT_SCRIPT
    step_s: float = 0.05  # truth sampling (the action rate) [s]
    finger_open_rad: float = 0.12  # flexion of each finger joint with the hand open [rad]
    finger_closed_rad: float = 0.87  # ... and closed on an object; truth closed above the midpoint


@dataclass
class SyntheticTruth:
    t_s: np.ndarray  # (T,) step times relative to the first sample [s]
    base_poses: np.ndarray  # (T, 4, 4) base frame in the z-up world (with gait sway)
    wrist_poses: np.ndarray  # (T, 2, 4, 4) EE poses in the base frame, left first
    bins: np.ndarray  # (T, 3) locomotion bins from the script
    grippers: np.ndarray  # (T, 2) {0, 1}
    near_transition: np.ndarray  # (T,) within 0.75 s of a change of the commanded bins
    segment: np.ndarray  # (T,) index into the script
    hand_lost: np.ndarray  # (T, 2) tracking was lost at this step time
    script: tuple[Segment, ...] = field(default_factory=tuple)
    # Noise-free tracker samples (z-up world, the file's frame rotated to z up): what a camera sees.
    sample_t_s: np.ndarray | None = None  # (N,) sample times relative to the first sample [s]
    body_world: np.ndarray | None = None  # (N, 24, 3) body joints [m]
    hands_world: np.ndarray | None = None  # (N, 2, 26, 3) hand joints, left first [m]
    heading_world: np.ndarray | None = None  # (N,) pelvis heading (yaw, with gait sway) [rad]
    height: np.ndarray | None = None  # (T,) the script's pelvis height, without the gait's bob: what the
    #   stand/squat commands (delta height) follow [m]


# --- hand model in the EE frame (right hand; the left is mirrored in y) --------------------------
_LATERAL = {"index": 0.023, "middle": 0.0, "ring": -0.018, "little": -0.034}  # middle on the x axis
_SEGMENTS = (0.040, 0.025, 0.020)  # proximal, intermediate, distal phalanx [m]
_THUMB_SEGMENTS = (0.040, 0.032, 0.025)  # metacarpal->proximal, proximal->distal, distal->tip


def hand_joints_in_ee(curl: np.ndarray, side: str, open_rad: float = 0.12, closed_rad: float = 0.87) -> np.ndarray:
    """(N,) closure in [0, 1] -> (N, 26, 3) joint positions in the EE frame (palm at the origin,
    x toward the fingers, z out of the back of the hand). Each finger joint flexes by
    ``open_rad + curl * (closed_rad - open_rad)`` [rad]."""
    n = len(curl)
    theta = open_rad + np.asarray(curl) * (closed_rad - open_rad)  # per-joint flexion [rad]
    P = np.zeros((n, 26, 3))
    P[:, HAND["palm"]] = 0.0
    P[:, HAND["wrist"]] = (-0.045, 0.0, 0.0)  # wrist -> middle knuckle is the EE x axis exactly
    for name, y in _LATERAL.items():
        idx = FINGERS[name]
        P[:, idx[0]] = (-0.035, 0.5 * y, 0.0)
        P[:, idx[1]] = (0.045 - 0.2 * abs(y), y, 0.0)
        pt = P[:, idx[1]].copy()
        total = np.zeros(n)
        for j, length in enumerate(_SEGMENTS):
            total = total + theta
            d = np.stack([np.cos(total), np.zeros(n), -np.sin(total)], axis=1)
            pt = pt + length * d
            P[:, idx[2 + j]] = pt
    idx = FINGERS["thumb"]
    d0 = np.array([0.55, 0.83, 0.0])
    P[:, idx[0]] = (-0.030, 0.015, -0.010)
    pt = P[:, idx[0]].copy()
    total = np.zeros(n)
    for j, length in enumerate(_THUMB_SEGMENTS):
        if j > 0:
            total = total + theta
        d = np.cos(total)[:, None] * d0 + np.sin(total)[:, None] * np.array([0.3, 0.0, -0.95])
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        pt = pt + length * d
        P[:, idx[1 + j]] = pt
    if side == "left":
        P[..., 1] *= -1.0
    return P


def _ramp(values: np.ndarray, t: np.ndarray, ramp_s: float) -> np.ndarray:
    """Smooth a piecewise-constant series with a moving average of ``ramp_s``."""
    dt = t[1] - t[0]
    k = max(int(round(ramp_s / dt)), 1)
    kern = np.ones(k) / k
    pad = np.concatenate([np.repeat(values[:1], k, 0), values, np.repeat(values[-1:], k, 0)])
    out = np.stack([np.convolve(pad[:, c], kern, mode="same") for c in range(values.shape[1])], axis=1)
    return out[k:-k]


def _wrist_in_base(t: np.ndarray, reach: np.ndarray, side: str) -> np.ndarray:
    """EE pose in the base frame: a nominal pose, slow wobble, and the reach motion."""
    s = 1.0 if side == "left" else -1.0
    ph = 0.7 if side == "left" else 1.9
    p = np.stack(
        [
            0.30 + 0.03 * np.sin(0.8 * t + ph) + 0.18 * reach,
            s * (0.20 + 0.02 * np.sin(0.5 * t + ph)) - s * 0.06 * reach,
            0.10 + 0.03 * np.sin(0.6 * t + 2 * ph) + 0.12 * reach,
        ],
        axis=1,
    )
    rv = np.stack(
        [
            s * (0.4 + 0.25 * np.sin(0.7 * t + ph)) + s * 0.6 * reach,
            0.3 * np.sin(0.45 * t + ph) - 0.3 * reach,
            s * 0.3 * np.sin(0.35 * t + 2 * ph),
        ],
        axis=1,
    )
    return make_poses(Rotation.from_rotvec(rv).as_matrix(), p)


_SKELETON = {  # body joint offsets from the pelvis in the base frame [m] (legs / torso)
    "spine1": (0.0, 0.0, 0.10),
    "spine2": (0.0, 0.0, 0.22),
    "spine3": (0.0, 0.0, 0.34),
    "neck": (0.0, 0.0, 0.48),
    "head": (0.05, 0.0, 0.62),
    "left_collar": (0.0, 0.07, 0.42),
    "right_collar": (0.0, -0.07, 0.42),
    "left_shoulder": (0.0, 0.18, 0.42),
    "right_shoulder": (0.0, -0.18, 0.42),
    "left_elbow": (0.10, 0.24, 0.18),
    "right_elbow": (0.10, -0.24, 0.18),
    "left_knee": (0.03, 0.10, -0.45),
    "right_knee": (0.03, -0.10, -0.45),
    "left_ankle": (0.0, 0.10, -0.85),
    "right_ankle": (0.0, -0.10, -0.85),
    "left_foot": (0.12, 0.10, -0.90),
    "right_foot": (0.12, -0.10, -0.90),
}
HIP_OFFSET = 0.09  # half the hip width [m]


def generate(path: str | Path, cfg: SyntheticConfig = SyntheticConfig()) -> SyntheticTruth:
    """Write one episode to ``path`` (HDF5) and return its ground truth."""
    rng = np.random.default_rng(cfg.seed)
    script = cfg.script
    bounds = np.concatenate([[0.0], np.cumsum([s.duration_s for s in script])])
    dur = bounds[-1]
    fine_dt = 0.001
    tf = np.arange(0.0, dur + 0.2, fine_dt)
    seg_f = np.clip(np.searchsorted(bounds, tf, side="right") - 1, 0, len(script) - 1)
    cmd = np.array([[s.vx, s.vy, s.yaw, s.height_rate, s.reach, s.grasp[0], s.grasp[1]] for s in script])[seg_f]
    smooth = _ramp(cmd, tf, cfg.ramp_s)
    heading = np.cumsum(smooth[:, 2]) * fine_dt
    c, s_ = np.cos(heading), np.sin(heading)
    vw = np.stack([c * smooth[:, 0] - s_ * smooth[:, 1], s_ * smooth[:, 0] + c * smooth[:, 1]], axis=1)
    xy = np.cumsum(vw, axis=0) * fine_dt
    z = 0.95 + np.cumsum(smooth[:, 3]) * fine_dt
    moving = np.clip(np.abs(smooth[:, 0]) / 0.2 + np.abs(smooth[:, 1]) / 0.15 + np.abs(smooth[:, 2]) / 0.4, 0, 1)
    phase = 2 * np.pi * cfg.stride_hz * tf
    sway_yaw = cfg.sway_yaw_rad * moving * np.sin(phase)
    lat = cfg.sway_lateral_m * moving * np.sin(phase)
    bob = cfg.bob_m * moving * np.sin(2 * phase)

    def at(times: np.ndarray) -> dict:
        col = lambda a: np.interp(times, tf, a)  # noqa: E731
        h = col(heading) + col(sway_yaw)
        base_h = col(heading)
        pel = np.stack(
            [col(xy[:, 0]) - np.sin(base_h) * col(lat), col(xy[:, 1]) + np.cos(base_h) * col(lat), col(z) + col(bob)],
            axis=1,
        )
        seg = np.clip(np.searchsorted(bounds, times, side="right") - 1, 0, len(script) - 1)
        return {
            "heading": h,
            "pelvis": pel,
            "height": col(z),
            "reach": col(smooth[:, 4]),
            "grasp": np.stack([col(smooth[:, 5]), col(smooth[:, 6])], axis=1),
            "seg": seg,
        }

    # Raw timestamps: ~100 Hz with jitter; the first sample exactly at t = 0.
    n_raw = int(dur * cfg.rate_hz)
    steps = np.clip(1.0 / cfg.rate_hz + rng.normal(0.0, cfg.jitter_s, n_raw - 1), 0.004, 0.016)
    t_raw = np.concatenate([[0.0], np.cumsum(steps)])
    t_raw = t_raw[t_raw <= dur]
    n = len(t_raw)
    st = at(t_raw)
    R_base = rot_z(st["heading"])
    T_base = make_poses(R_base, st["pelvis"])

    body_w = np.zeros((n, 24, 3))
    body_w[:, BODY["pelvis"]] = st["pelvis"]
    for name, off in _SKELETON.items():
        body_w[:, BODY[name]] = st["pelvis"] + R_base @ np.asarray(off)
    body_w[:, BODY["left_hip"]] = st["pelvis"] + R_base @ np.array([0.0, HIP_OFFSET, -0.05])
    body_w[:, BODY["right_hip"]] = st["pelvis"] + R_base @ np.array([0.0, -HIP_OFFSET, -0.05])

    hands_w = np.zeros((n, 2, 26, 3))
    hand_R = np.zeros((n, 2, 3, 3))
    for k, side in enumerate(("left", "right")):
        T_ee = T_base @ _wrist_in_base(t_raw, st["reach"], side)
        P = hand_joints_in_ee(st["grasp"][:, k], side, cfg.finger_open_rad, cfg.finger_closed_rad)
        hands_w[:, k] = np.einsum("nij,nkj->nki", T_ee[:, :3, :3], P) + T_ee[:, None, :3, 3]
        hand_R[:, k] = T_ee[:, :3, :3]
        body_w[:, BODY[f"{side}_wrist"]] = hands_w[:, k, HAND["wrist"]]
        body_w[:, BODY[f"{side}_hand"]] = hands_w[:, k, HAND["palm"]]

    body_true, hands_true = body_w.copy(), hands_w.copy()
    if cfg.body_noise_range_m is not None:
        sigma = rng.uniform(*cfg.body_noise_range_m, size=(1, 24, 1))
    else:
        sigma = cfg.body_noise_m
    body_w += rng.normal(0.0, 1.0, body_w.shape) * sigma
    hands_w += rng.normal(0.0, cfg.hand_noise_m, hands_w.shape)

    # Dropouts: inactive flag, rows NaN (first) or zeros (second), never in the first/last second.
    active = np.ones((n, 2), dtype=bool)
    for k in range(2):
        for d in range(cfg.dropouts_per_hand):
            length = rng.uniform(*cfg.dropout_s)
            start = rng.uniform(1.0, max(dur - 1.0 - length, 1.5))
            m = (t_raw >= start) & (t_raw < start + length)
            active[m, k] = False
            hands_w[m, k] = np.nan if d % 2 == 0 else 0.0

    # To the file convention: y-up positions, x y z w quaternions; tracker axes with a fixed offset.
    to_file = Y_UP_TO_Z_UP.T
    tracker_offset = Rotation.from_rotvec(rng.normal(0, 1.0, (24, 3)))
    body_rows = np.zeros((n, 24, 7))
    body_rows[..., :3] = body_w @ to_file.T
    r_world = Rotation.from_matrix(np.repeat(R_base, 24, axis=0)) * Rotation.concatenate([tracker_offset] * n)
    body_rows[..., 3:] = (Rotation.from_matrix(to_file) * r_world).as_quat().reshape(n, 24, 4)
    hand_rows = np.zeros((2, n, 26, 7))
    ctrl_rows = np.zeros((2, n, 7))
    for k in range(2):
        hand_rows[k, ..., :3] = hands_w[:, k] @ to_file.T
        q = (Rotation.from_matrix(to_file) * Rotation.from_matrix(hand_R[:, k])).as_quat()
        hand_rows[k, ..., 3:] = np.repeat(q[:, None, :], 26, axis=1)
        hand_rows[k, ~active[:, k]] = np.nan if k == 0 else 0.0
        ctrl_rows[k, :, :3] = (body_w[:, BODY["left_hand" if k == 0 else "right_hand"]]) @ to_file.T
        ctrl_rows[k, :, 3:] = q
    ts_ns = cfg.t0_ns + np.round(t_raw * 1e9).astype(np.int64)
    write_human_hdf5(
        path, ts_ns, body_rows, hand_rows[0], hand_rows[1], ctrl_rows[0], ctrl_rows[1], active[:, 0], active[:, 1]
    )

    # Truth at the step times of the aligned grid.
    t_steps = np.arange(0.0, t_raw[-1] + 1e-9, cfg.step_s)
    tr = at(t_steps)
    T_base_s = make_poses(rot_z(tr["heading"]), tr["pelvis"])
    wrists = np.stack([_wrist_in_base(t_steps, tr["reach"], side) for side in ("left", "right")], axis=1)
    seg_cmd = np.array([[s.vx, s.vy, s.yaw] for s in script])[tr["seg"]]
    bins = np.sign(seg_cmd).astype(np.float32)
    change_times = [
        bounds[i]
        for i in range(1, len(script))
        if np.any(
            np.sign([script[i].vx, script[i].vy, script[i].yaw])
            != np.sign([script[i - 1].vx, script[i - 1].vy, script[i - 1].yaw])
        )
    ]
    near = np.zeros(len(t_steps), dtype=bool)
    for tc in change_times:
        near |= np.abs(t_steps - tc) < 0.75
    lost = np.stack([np.interp(t_steps, t_raw, (~active[:, k]).astype(float)) > 0 for k in range(2)], axis=1)
    return SyntheticTruth(
        t_s=t_steps,
        base_poses=T_base_s,
        wrist_poses=wrists,
        bins=bins,
        grippers=(tr["grasp"] > 0.5).astype(np.float32),
        near_transition=near,
        segment=tr["seg"],
        hand_lost=lost,
        script=script,
        sample_t_s=t_raw,
        body_world=body_true,
        hands_world=hands_true,
        heading_world=st["heading"],
        height=tr["height"],
    )


def main(argv: list[str] | None = None) -> int:
    """``python -m egohumanoid.formats.synthetic OUT.hdf5 [--seed N]``: a human episode in the official
    format (walk, side step, turn in place, squat, reach, grasp) to try the pipeline on, without
    video; ``python -m egohumanoid.demos.sample_episode`` writes it with its ego video."""
    p = argparse.ArgumentParser(prog="python -m egohumanoid.formats.synthetic", description=main.__doc__)
    p.add_argument("out", help="HDF5 file to write")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    truth = generate(out, SyntheticConfig(seed=args.seed))
    print(f"wrote {out}: {truth.t_s[-1]:.1f} s of motion ({len(truth.script)} segments)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
