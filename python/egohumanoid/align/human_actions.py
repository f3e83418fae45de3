"""Human recording (HDF5 arrays in project conventions) -> AlignedEpisode. Vectorised over frames."""

from __future__ import annotations

import numpy as np

from egohumanoid import spec
from egohumanoid.align.config import AlignConfig
from egohumanoid.align.episode import AlignedEpisode, Flag
from egohumanoid.align.frames import hand_frames, hip_line_heading, path_tangent_heading, rigid_hand_frames
from egohumanoid.align.gripper import grasp_states
from egohumanoid.align.loco_bins import locomotion_bins
from egohumanoid.align.locomotion import height_commands, lowpass, window_mean
from egohumanoid.align.resample import fill_gaps, interp_index, lerp, uniform_grid, valid_at
from egohumanoid.align.upper_body import smooth_wrist_poses, wrist_actions
from egohumanoid.formats.human_hdf5 import BODY, HumanRecording
from egohumanoid.geometry.so3 import make_poses, rot_z, savgol

SIDES = ("left", "right")


def dilate(mask: np.ndarray, half: int) -> np.ndarray:
    """(N,) bool -> True within ``half`` samples of a True sample."""
    if half <= 0 or not mask.any():
        return mask.copy()
    return np.convolve(mask.astype(np.int64), np.ones(2 * half + 1, dtype=np.int64), mode="same") > 0


def step_flags(sample_flags: np.ndarray, step: int) -> np.ndarray:
    """(N,) uint8 per-sample flags -> (T,) OR over each step's window."""
    n = len(sample_flags)
    starts = np.arange(0, n, step)
    out = np.zeros(len(starts), dtype=np.uint8)
    for b in range(8):
        m = (sample_flags & (1 << b)) != 0
        if m.any():
            out |= (window_mean(m.astype(np.float64), starts, step) > 0).astype(np.uint8) << b
    return out


def video_frame_index(
    step_times_s: np.ndarray, frame_times_s: np.ndarray | None, tolerance_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """Nearest video frame per step; (-1, flagged) when there is none within ``tolerance_s``."""
    if frame_times_s is None or len(frame_times_s) == 0:
        return np.full(len(step_times_s), -1, dtype=np.int64), np.zeros(len(step_times_s), dtype=bool)
    j = np.clip(np.searchsorted(frame_times_s, step_times_s), 1, max(len(frame_times_s) - 1, 1))
    if len(frame_times_s) == 1:
        j = np.zeros(len(step_times_s), dtype=np.int64)
    else:
        left_closer = np.abs(step_times_s - frame_times_s[j - 1]) <= np.abs(frame_times_s[j] - step_times_s)
        j = np.where(left_closer, j - 1, j)
    far = np.abs(frame_times_s[j] - step_times_s) > tolerance_s
    return j.astype(np.int64), far


def step_frames_and_flags(
    t_steps: np.ndarray, frame_times_s: np.ndarray | None, sample_flags: np.ndarray, step: int, step_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per 20 Hz step: the video frame index and the quality flags (tracking flags of the
    samples in the step, no video frame near it, the final step)."""
    frame_index, far = video_frame_index(t_steps, frame_times_s, step_s)
    flags = step_flags(sample_flags, step)
    if frame_times_s is not None:
        flags[far] |= np.uint8(Flag.NO_VIDEO_FRAME)
    flags[-1] |= np.uint8(Flag.FINAL_STEP)
    return frame_index, flags


def assemble_actions(
    wrist_poses: np.ndarray, bins: np.ndarray, grippers: np.ndarray, height_steps: np.ndarray
) -> np.ndarray:
    """The (T, 18) actions of the spec from the smoothed wrist poses (T, 2, 4, 4), locomotion
    bins (T, 3), grippers (T, 2) and the height command per step (T,)."""
    actions = spec.empty_actions(len(wrist_poses))
    wa = wrist_actions(wrist_poses)
    actions[:, spec.LEFT_WRIST] = wa[:, :6]
    actions[:, spec.RIGHT_WRIST] = wa[:, 6:]
    actions[:, spec.LOCOMOTION] = bins
    actions[:, spec.GRIPPER] = grippers
    actions[:, spec.DELTA_HEIGHT] = height_steps
    return actions


def align_human_recording(
    rec: HumanRecording, cfg: AlignConfig, video_times_s: np.ndarray | None = None
) -> AlignedEpisode:
    """Align one recording; ``video_times_s`` are the video's frame times in the recording clock [s]."""
    rate = cfg.resample.rate_hz
    step = cfg.resample.downsample
    dt = 1.0 / rate
    ub, lo, gc = cfg.upper_body, cfg.locomotion, cfg.gripper

    grid = uniform_grid(rec.t_s, rate)
    n = len(grid)
    i, a = interp_index(rec.t_s, grid)
    sample_flags = np.zeros(n, dtype=np.uint8)
    sample_flags[(rec.t_s[i + 1] - rec.t_s[i]) > cfg.resample.max_gap_s] |= np.uint8(Flag.RECORDING_GAP)

    # Base frame: pelvis and hip line only (3 of the 24 joints).
    body = lerp(rec.body_pos[:, [BODY["pelvis"], BODY["left_hip"], BODY["right_hip"]]], i, a)
    # Body-tracker jitter (3-8 mm per joint on real PICO recordings) reaches every wrist pose through
    # the base frame: a zero-phase low-pass above the pelvis's true motion (gait bob and sway are 1-2 Hz)
    # after the paper's Savitzky-Golay.
    pelvis = lowpass(savgol(body[:, 0], lo.sg_window, lo.sg_order), lo.base_lowpass_hz, rate)
    heading = lowpass(
        savgol(hip_line_heading(body[:, 1], body[:, 2]), lo.heading_sg_window, lo.heading_sg_order),
        lo.base_lowpass_hz,
        rate,
    )
    R_base = rot_z(heading)
    steps = np.arange(0, n, step)

    # Hands into the base frame, gaps filled there (the body may walk on during a gap).
    hands = lerp(rec.hand_pos, i, a)  # (N, 2, 26, 3)
    hvalid = valid_at(rec.hand_valid, i, a)  # (N, 2)
    rel = hands - pelvis[:, None, None, :]
    hands_b = np.einsum("nji,nhkj->nhki", R_base, rel)  # R^T (p - pelvis)
    max_gap = int(round(ub.max_interp_gap_s * rate))
    wrist_poses = np.zeros((len(steps), 2, 4, 4))
    grippers = np.zeros((len(steps), 2), dtype=np.float32)
    grasp_sig = np.zeros((len(steps), 2))
    for k, side in enumerate(SIDES):
        filled, held = fill_gaps(hands_b[:, k], hvalid[:, k], max_gap)
        # A sample is flagged when the smoothing window around it reaches a lost sample: its pose
        # then depends on gap-filled values (a held pose jumps at the end of the gap).
        lost = dilate(~hvalid[:, k], ub.sg_window // 2)
        sample_flags[lost] |= np.uint8(Flag.LEFT_HAND_LOST if k == 0 else Flag.RIGHT_HAND_LOST)
        sample_flags[held] |= np.uint8(Flag.LEFT_HAND_HELD if k == 0 else Flag.RIGHT_HAND_HELD)
        if not hvalid[:, k].any():
            wrist_poses[:, k] = np.eye(4)  # never tracked: a fixed pose, zero deltas, all flagged
            continue
        if ub.hand_frame == "rigid_fit":
            Rw, pw = rigid_hand_frames(filled, side, hvalid[:, k])
        else:
            Rw, pw = hand_frames(filled, side)
        wrist_poses[:, k] = smooth_wrist_poses(Rw, pw, ub.sg_window, ub.sg_order, steps)
        states, sig = grasp_states(filled, hvalid[:, k], gc, rate)
        grippers[:, k] = states[steps]
        grasp_sig[:, k] = sig[steps]

    if lo.heading == "path_tangent":
        loco_heading = path_tangent_heading(pelvis[:, :2], dt, lo.path_tangent_min_speed_m_s)
    else:
        loco_heading = heading
    vel_mean, bins = locomotion_bins(pelvis[:, :2], loco_heading, rate, step, lo)

    t_steps = grid[steps]
    frame_index, flags = step_frames_and_flags(t_steps, video_times_s, sample_flags, step, cfg.step_s)
    actions = assemble_actions(wrist_poses, bins, grippers, height_commands(pelvis[:, 2], rate, steps, lo))
    base_poses = make_poses(R_base[steps], pelvis[steps])
    return AlignedEpisode(
        actions=actions,
        timestamps_s=t_steps,
        frame_index=frame_index,
        wrist_poses=wrist_poses,
        flags=flags,
        source="human",
        velocities=vel_mean,
        grasp_signal=grasp_sig,
        base_poses=base_poses,
        meta={
            "path": rec.path,
            "raw_samples": int(len(rec.t_s)),
            "grid_samples": int(n),
            "dropped_samples": int(rec.dropped_samples),
            "body_lost_samples": int(getattr(rec, "body_lost_samples", 0)),
            "heading": lo.heading,
            "grasp_close_above": gc.close_above,
            "grasp_open_below": gc.open_below,
        },
    )
