"""What the PICO headset and the head camera record of the human: the official HDF5 episode (24 body
joints, 2 x 26 hand joints, controller poses, hand-active flags, nanosecond timestamps at about
100 Hz, y-up headset world, ``x y z qx qy qz qw``) with tracking noise, jitter of the sample times
and short hand-tracking losses, and the head camera's mp4 with its frame timestamps.

Noise model (``TrackerNoise``): sample intervals 10 ms with a 1 ms jitter; each body joint has its
own noise level drawn from 3-8 mm (PICO body tracking's per-joint jitter); hand joints 1.5 mm;
per hand 0-2 tracking losses of 0.15-0.5 s (flag cleared, rows NaN or zero, as real files have
both), never in the first or last second.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from egohumanoid.formats.human_hdf5 import BODY, Y_UP_TO_Z_UP, write_human_hdf5
from egohumanoid.formats.video import write_mp4


@dataclass(frozen=True)
class TrackerNoise:
    rate_hz: float = 100.0
    jitter_s: float = 0.001
    body_noise_range_m: tuple[float, float] = (0.003, 0.008)
    hand_noise_m: float = 0.0015
    dropouts_per_hand: tuple[int, int] = (0, 2)
    dropout_s: tuple[float, float] = (0.15, 0.5)


def sample_times(duration_s: float, noise: TrackerNoise, rng: np.random.Generator) -> np.ndarray:
    """Tracker sample times [s] from 0 to ``duration_s``: ~rate_hz with jittered intervals."""
    n = int(duration_s * noise.rate_hz) + 1
    steps = np.clip(1.0 / noise.rate_hz + rng.normal(0.0, noise.jitter_s, n - 1), 0.004, 0.016)
    t = np.concatenate([[0.0], np.cumsum(steps)])
    return t[t <= duration_s]


def tracking_losses(t: np.ndarray, noise: TrackerNoise, rng: np.random.Generator) -> np.ndarray:
    """(N, 2) True where each hand is tracked."""
    active = np.ones((len(t), 2), dtype=bool)
    dur = float(t[-1])
    for k in range(2):
        for _ in range(int(rng.integers(noise.dropouts_per_hand[0], noise.dropouts_per_hand[1] + 1))):
            length = rng.uniform(*noise.dropout_s)
            if dur - 2.0 - length <= 0:
                continue
            start = rng.uniform(1.0, dur - 1.0 - length)
            active[(t >= start) & (t < start + length), k] = False
    return active


def write_episode_hdf5(
    path: str | Path,
    t_s: np.ndarray,
    t0_ns: int,
    body: np.ndarray,
    hands: np.ndarray,
    heading: np.ndarray,
    ee_world: np.ndarray,
    noise: TrackerNoise,
    rng: np.random.Generator,
) -> dict:
    """Write the noisy tracker streams of noise-free joints ``body`` (N, 24, 3) and ``hands``
    (N, 2, 26, 3) (z-up world) as the official HDF5. Returns what was simulated (losses, noise)."""
    n = len(t_s)
    sigma = rng.uniform(*noise.body_noise_range_m, size=(1, 24, 1))
    body_n = body + rng.normal(0.0, 1.0, body.shape) * sigma
    hands_n = hands + rng.normal(0.0, noise.hand_noise_m, hands.shape)
    active = tracking_losses(t_s, noise, rng)
    to_file = Y_UP_TO_Z_UP.T  # z-up world -> PICO's y-up world
    R_file = Rotation.from_matrix(to_file)
    # body trackers: the heading's rotation and a fixed per-joint axis offset (device-specific axes)
    offset = Rotation.from_rotvec(rng.normal(0.0, 1.0, (24, 3)))
    rb = Rotation.from_rotvec(np.repeat(np.stack([np.zeros(n), np.zeros(n), heading], axis=1), 24, axis=0))
    body_rows = np.zeros((n, 24, 7))
    body_rows[..., :3] = body_n @ to_file.T
    body_rows[..., 3:] = (R_file * rb * Rotation.concatenate([offset] * n)).as_quat().reshape(n, 24, 4)
    hand_rows, ctrl_rows = np.zeros((2, n, 26, 7)), np.zeros((2, n, 7))
    for k in range(2):
        q = (R_file * Rotation.from_matrix(ee_world[:, k, :3, :3])).as_quat()
        hand_rows[k, ..., :3] = hands_n[:, k] @ to_file.T
        hand_rows[k, ..., 3:] = q[:, None, :]
        lost = ~active[:, k]
        # a loss is stored as NaN rows or as zero rows (both occur in real files)
        hand_rows[k, lost] = np.nan if rng.uniform() < 0.5 else 0.0
        ctrl_rows[k, :, :3] = body_n[:, BODY["left_hand" if k == 0 else "right_hand"]] @ to_file.T
        ctrl_rows[k, :, 3:] = q
    ts_ns = int(t0_ns) + np.round(t_s * 1e9).astype(np.int64)
    write_human_hdf5(
        path, ts_ns, body_rows, hand_rows[0], hand_rows[1], ctrl_rows[0], ctrl_rows[1], active[:, 0], active[:, 1]
    )
    return {
        "samples": int(n),
        "hand_tracked_share": active.mean(axis=0).tolist(),
        "body_noise_m": sigma[0, :, 0].tolist(),
    }


def write_video(path: str | Path, frames, fps: float, t0_ns: int, frame_t: np.ndarray) -> int:
    """The head camera's mp4 and its frame timestamps (``PATH.timestamps.txt``, ns, the HDF5's clock)."""
    path = Path(path)
    count = write_mp4(path, frames, fps)
    np.savetxt(path.with_name(path.name + ".timestamps.txt"), frame_timestamps_ns(t0_ns, frame_t), fmt="%d")
    return count


def frame_timestamps_ns(t0_ns: int, frame_t: np.ndarray) -> np.ndarray:
    """The head camera's frame timestamps on the HDF5's clock [ns], as its ``.timestamps.txt`` holds them."""
    return int(t0_ns) + np.round(np.asarray(frame_t) * 1e9).astype(np.int64)
