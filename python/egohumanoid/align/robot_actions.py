"""Robot recording (LCM log of this project's stack) -> AlignedEpisode.

State at 500 Hz is resampled to 100 Hz; wrist poses come from forward kinematics of the joint
state (KDL, the controller's), expressed in the action space's base frame (config/action_space.yaml:
pelvis position, z up against gravity, x the pelvis's heading; :func:`frames.base_R_pelvis`), or
for diagnostics in the pelvis link itself, smoothed like the human ones (Savitzky-Golay on
translations, SO(3) tangent filter on rotations) and downsampled by 5 to 20 Hz. Locomotion bins
are the ones the controller executed at each step (the logged action chunks run through the
controller's own blender; or, with ``robot.loco_source: command``, the logged velocity command
thresholded), grippers from the hand joints' flexion (state or command), delta height from the
pelvis height.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from egohumanoid import paths, spec
from egohumanoid.align.config import AlignConfig
from egohumanoid.align.episode import AlignedEpisode, Flag
from egohumanoid.align.frames import base_R_pelvis
from egohumanoid.align.gripper import hysteresis
from egohumanoid.align.human_actions import assemble_actions, step_frames_and_flags
from egohumanoid.align.locomotion import delta_height, quantise, window_mean
from egohumanoid.align.resample import interp_index, lerp, uniform_grid
from egohumanoid.align.upper_body import smooth_wrist_poses
from egohumanoid.geometry.so3 import make_poses, rot_z, savgol
from egohumanoid.native.actions import Blender, BlenderConfig


class KdlFK:
    """EE poses (N, 2, 4, 4) in the pelvis link frame from (N, 29) joints: the controller's own
    FK (KDL through the C ABI, :class:`egohumanoid.native.kinematics.RobotModel`)."""

    def __init__(self, urdf_path=None):
        from egohumanoid.native.kinematics import RobotModel

        self._robot = RobotModel() if urdf_path is None else RobotModel(urdf_path)

    def __call__(self, q: np.ndarray) -> np.ndarray:
        p = self._robot.fk(np.atleast_2d(np.asarray(q, dtype=np.float64)))
        return np.stack([p["left_ee"], p["right_ee"]], axis=1)


def quat_wxyz_to_matrix(q: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(q, scalar_first=True).as_matrix()


def hand_flexion(hand_q: np.ndarray, cfg) -> np.ndarray:
    """(N, 14) Dex3 joints (left 7, right 7) -> (N, 2) mean flexion fraction (0 open .. 1 closed)."""
    idx = np.asarray(cfg.flexion_joints)
    full = np.asarray(cfg.flexion_full_rad)
    left = cfg.left_flexion_sign * hand_q[:, idx] / full
    right = cfg.right_flexion_sign * hand_q[:, 7 + idx] / full
    return np.stack([left.mean(axis=1), right.mean(axis=1)], axis=1)


def _hold(t_src: np.ndarray, values: np.ndarray, grid: np.ndarray, before: float = 0.0) -> np.ndarray:
    """Zero-order hold of command ``values`` at times ``t_src`` onto ``grid`` (``before`` before the first)."""
    out = np.full((len(grid),) + values.shape[1:], before, dtype=np.float64)
    if len(t_src):
        j = np.searchsorted(t_src, grid, side="right") - 1
        ok = j >= 0
        out[ok] = values[j[ok]]
    return out


def executed_bins(rec, t_steps_s: np.ndarray, controller_config) -> np.ndarray:
    """(T, 3) locomotion bins the controller executed over each step starting at ``t_steps_s``: the
    logged action chunks submitted, at their publish times, to the controller's own blender (the C++
    ChunkBlender through the C ABI, with the rules of ``controller_config``), which drops the steps a
    chunk's latency used up and switches the discrete dimensions within the blended overlap as the
    controller does; zero where no plan covered the step (the controller holds)."""
    if len(rec.chunk_publish_us) == 0:
        raise ValueError(
            f"{rec.path}: the log holds no action chunks, so the executed locomotion bins cannot be "
            "recovered: align it with robot.loco_source: command (config/align.yaml)"
        )
    blender = Blender(BlenderConfig.from_controller_yaml(controller_config))
    order = np.argsort(rec.chunk_publish_us, kind="stable")
    t_us = np.round(np.asarray(t_steps_s) * 1e6).astype(np.int64)
    out = np.zeros((len(t_us), 3), np.float64)
    loco = slice(spec.LOCOMOTION.start, spec.LOCOMOTION.stop)
    k = 0
    try:
        for j, t in enumerate(t_us):
            while k < len(order) and rec.chunk_publish_us[order[k]] <= t:
                c = order[k]
                blender.submit(
                    rec.chunk_actions[c],
                    seq=int(rec.chunk_seq[c]),
                    t_obs_us=int(rec.chunk_obs_us[c]),
                    t_now_us=int(max(rec.chunk_publish_us[c], rec.chunk_obs_us[c])),
                    step_period_s=float(rec.chunk_step_s[c]),
                )
                k += 1
            a = blender.next_action(int(t))
            if a.available:
                out[j] = a.action[loco]
    finally:
        blender.close()
    return out


def align_robot_recording(rec, cfg: AlignConfig, fk=None) -> AlignedEpisode:
    rate = cfg.resample.rate_hz
    step = cfg.resample.downsample
    ub, rc = cfg.upper_body, cfg.robot
    grid = uniform_grid(rec.state_t_s, rate)
    n = len(grid)
    i, a = interp_index(rec.state_t_s, grid)
    sample_flags = np.zeros(n, dtype=np.uint8)
    sample_flags[(rec.state_t_s[i + 1] - rec.state_t_s[i]) > cfg.resample.max_gap_s] |= np.uint8(Flag.RECORDING_GAP)
    q = lerp(rec.q, i, a)
    hq = lerp(rec.hand_q, i, a)
    pos = lerp(rec.base_pos, i, a)
    bq = rec.base_quat * np.sign(np.sum(rec.base_quat * rec.base_quat[:1], axis=1, keepdims=True) + 1e-12)
    bq = lerp(bq, i, a)
    bq /= np.linalg.norm(bq, axis=1, keepdims=True)
    R_p = quat_wxyz_to_matrix(bq)
    yaw = np.unwrap(np.arctan2(R_p[:, 1, 0], R_p[:, 0, 0]))

    fk = fk or KdlFK()
    ee = np.asarray(fk(q))  # (N, 2, 4, 4) in the pelvis link frame
    if ee.shape != (n, 2, 4, 4):
        raise ValueError(f"fk returned shape {ee.shape}, expected {(n, 2, 4, 4)}")
    if rc.base_frame == "gravity_aligned":
        M = base_R_pelvis(R_p)  # pelvis link -> base frame
        ee = make_poses(np.einsum("nij,nkjl->nkil", M, ee[..., :3, :3]), np.einsum("nij,nkj->nki", M, ee[..., :3, 3]))
    steps = np.arange(0, n, step)
    wrist_poses = np.stack(
        [smooth_wrist_poses(ee[:, k, :3, :3], ee[:, k, :3, 3], ub.sg_window, ub.sg_order, steps) for k in range(2)],
        axis=1,
    )

    cmd = _hold(rec.loco_t_s, rec.loco[:, :3], grid)
    vel = window_mean(cmd, steps, step)
    if rc.loco_source == "executed":
        cc = Path(rc.controller_config)
        bins = executed_bins(rec, grid[steps], cc if cc.is_absolute() else paths.REPO_ROOT / cc)
    else:
        s = rc.loco_threshold_scale
        lo = cfg.locomotion
        bins = quantise(vel, (lo.vx_threshold_m_s * s, lo.vy_threshold_m_s * s, lo.yaw_threshold_rad_s * s))

    if rc.gripper_source == "command":
        if len(rec.cmd_t_s) == 0:
            raise ValueError(f"{rec.path}: gripper_source 'command' but the log has no joint commands")
        flex = hand_flexion(_hold(rec.cmd_t_s, rec.cmd_hand_q, grid), rc)
    else:
        flex = hand_flexion(hq, rc)
    grippers = np.stack([hysteresis(flex[:, k], rc.close_above, rc.open_below) for k in range(2)], axis=1)

    z = savgol(pos[:, 2], cfg.locomotion.sg_window, cfg.locomotion.sg_order)
    t_steps = grid[steps]
    cam = rec.camera_t_s if len(rec.camera_t_s) else None
    frame_index, flags = step_frames_and_flags(t_steps, cam, sample_flags, step, cfg.step_s)
    # the robot's height is the commanded stand height (the sim's base and the G1's own stand height do not bob):
    # plain step differences are its stand/squat commands
    actions = assemble_actions(wrist_poses, bins, grippers[steps], delta_height(z[steps]))
    base_poses = make_poses(rot_z(yaw[steps]), pos[steps])
    return AlignedEpisode(
        actions=actions,
        timestamps_s=t_steps,
        frame_index=frame_index,
        wrist_poses=wrist_poses,
        flags=flags,
        source="robot",
        velocities=vel,
        grasp_signal=flex[steps],
        base_poses=base_poses,
        meta={
            "path": rec.path,
            "raw_samples": int(len(rec.state_t_s)),
            "grid_samples": int(n),
            "camera_frames": int(len(rec.camera_t_s)),
            "base_frame": rc.base_frame,
            "gripper_source": rc.gripper_source,
            "loco_source": rc.loco_source,
            "grasp_close_above": rc.close_above,
            "grasp_open_below": rc.open_below,
        },
    )
