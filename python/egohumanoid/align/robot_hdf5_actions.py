"""Official robot episode (formats/robot_hdf5.py, the release's teleop exporter) -> AlignedEpisode.

As for this project's own LCM logs (align/robot_actions.py): the streams are resampled to
``resample.rate_hz`` (linear for positions, slerp for rotations), wrist poses smoothed the same way
(Savitzky-Golay on translations, SO(3) tangent filter on rotations) and taken every
``resample.downsample`` samples (20 Hz). Differences, from what the file holds:

- wrist poses are ``observation_eef_state`` (measured; ``robot.gripper_source: command`` takes
  ``action_eef``), in the pelvis frame: the file has no base orientation, so they cannot be turned
  into the gravity-aligned base frame (the G1's pelvis stays near level while its WBC stands or
  walks); ``meta['base_frame'] = 'pelvis_link'`` says so;
- locomotion bins are the sign of ``teleop_navigate_command`` (discrete in the release), held
  over each step; grippers ``hand_status`` held; delta height from ``teleop_base_height_command``
  (the release's own ``delta_height``);
- no base poses (the file has no odometry).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from egohumanoid.align.config import AlignConfig
from egohumanoid.align.episode import AlignedEpisode, Flag
from egohumanoid.align.human_actions import assemble_actions, step_frames_and_flags
from egohumanoid.align.locomotion import delta_height, quantise
from egohumanoid.align.resample import interp_index, lerp, uniform_grid
from egohumanoid.align.upper_body import smooth_wrist_poses

#: A command above these magnitudes is a bin (the release's commands are 0 or >= 0.1 m/s, 0.3 rad/s).
BIN_THRESHOLDS = (0.02, 0.02, 0.05)


def _hold(t: np.ndarray, x: np.ndarray, grid: np.ndarray) -> np.ndarray:
    j = np.clip(np.searchsorted(t, grid, side="right") - 1, 0, len(t) - 1)
    return x[j]


def align_official_robot(ep, cfg: AlignConfig, video_times_s: np.ndarray | None = None) -> AlignedEpisode:
    rate, step = cfg.resample.rate_hz, cfg.resample.downsample
    ub = cfg.upper_body
    grid = uniform_grid(ep.t_s, rate)
    i, a = interp_index(ep.t_s, grid)
    sample_flags = np.zeros(len(grid), np.uint8)
    sample_flags[(ep.t_s[i + 1] - ep.t_s[i]) > cfg.resample.max_gap_s] |= np.uint8(Flag.RECORDING_GAP)
    src = ep.eef_cmd if (cfg.robot.gripper_source == "command" and ep.eef_cmd is not None) else ep.eef
    steps = np.arange(0, len(grid), step)
    wrists = []
    for k in range(2):
        p = lerp(src[:, k, :3].copy(), i, a)
        R = Slerp(ep.t_s, Rotation.from_quat(src[:, k, 3:], scalar_first=True))(np.clip(grid, ep.t_s[0], ep.t_s[-1]))
        wrists.append(smooth_wrist_poses(R.as_matrix(), p, ub.sg_window, ub.sg_order, steps))
    wrist_poses = np.stack(wrists, axis=1)
    t_steps = grid[steps]
    vel = _hold(ep.t_s, ep.navigate, t_steps)
    bins = quantise(vel, BIN_THRESHOLDS)
    grippers = (_hold(ep.t_s, ep.hand_status, t_steps) > 0.5).astype(np.float32)
    height = _hold(ep.t_s, ep.base_height, t_steps)
    frame_index, flags = step_frames_and_flags(t_steps, video_times_s, sample_flags, step, cfg.step_s)
    actions = assemble_actions(wrist_poses, bins, grippers, delta_height(height))
    return AlignedEpisode(
        actions=actions,
        timestamps_s=t_steps,
        frame_index=frame_index,
        wrist_poses=wrist_poses,
        flags=flags,
        source="robot",
        velocities=vel,
        grasp_signal=_hold(ep.t_s, ep.hand_status, t_steps).astype(np.float64),
        meta={
            "path": ep.path,
            "format": "official_robot_hdf5",
            "raw_samples": int(len(ep.t_s)),
            "dropped_samples": int(ep.dropped_samples),
            "base_frame": "pelvis_link",
            "wrist_source": "action_eef" if src is ep.eef_cmd else "observation_eef_state",
            "task_prompt": ep.attrs.get("task_prompt", ""),
        },
    )
