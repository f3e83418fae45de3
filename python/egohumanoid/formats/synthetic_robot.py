"""Synthetic robot episode as an LCM log in the format ``egohumanoid run --record`` writes
(robot_state_t 500 Hz, locomotion_command_t 500 Hz, joint_command_t 500 Hz, camera_image_t
20 Hz rgb8, and the 50-step action chunks a 20 Hz policy sent: each step's locomotion bins and
grippers as the script gives them), from known joint trajectories and commands, with the truth
to test against."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from egohumanoid import spec
from egohumanoid.transport.channels import Channels
from egohumanoid.transport.messages import state_message

#: (duration [s], vx [m/s], vy [m/s], yaw rate [rad/s], left closed, right closed)
DEFAULT_ROBOT_SCRIPT = (
    (1.5, 0.0, 0.0, 0.0, 0, 0),
    (3.0, 0.2, 0.0, 0.0, 0, 0),
    (1.0, 0.0, 0.0, 0.0, 0, 1),
    (2.5, 0.0, 0.2, 0.0, 0, 1),
    (2.5, 0.0, 0.0, -0.3, 1, 1),
    (1.5, -0.1, 0.0, 0.0, 1, 0),
    (1.0, 0.0, 0.0, 0.0, 0, 0),
)


@dataclass
class RobotTruth:
    t_s: np.ndarray  # (T,) step times, recording clock [s]
    q_at: callable  # t [s] -> (N, 29) joint positions
    base_quat_at: callable  # t [s] -> (N, 4) w x y z
    bins: np.ndarray  # (T, 3)
    grippers: np.ndarray  # (T, 2)
    near_transition: np.ndarray  # (T,)
    camera_t_s: np.ndarray  # (F,)


def _arm_q(t: np.ndarray) -> np.ndarray:
    q = np.zeros((len(t), 29))
    for side, base in ((1.0, 15), (-1.0, 22)):
        q[:, base + 0] = -0.3 + 0.35 * np.sin(0.9 * t + (0.0 if side > 0 else 1.0))  # shoulder pitch
        q[:, base + 1] = side * (0.25 + 0.15 * np.sin(0.7 * t))  # shoulder roll
        q[:, base + 2] = 0.2 * np.sin(0.5 * t)  # shoulder yaw
        q[:, base + 3] = 0.9 + 0.3 * np.sin(1.1 * t)  # elbow
        q[:, base + 4] = 0.4 * np.sin(0.8 * t + 0.5)  # wrist roll
        q[:, base + 5] = 0.3 * np.sin(0.6 * t + 1.0)  # wrist pitch
        q[:, base + 6] = 0.3 * np.sin(0.75 * t + 2.0)  # wrist yaw
    q[:, 12] = 0.1 * np.sin(0.3 * t)  # waist yaw
    q[:, 3] = q[:, 9] = 0.3  # knees
    return q


def generate_robot_log(
    path: str | Path,
    script=DEFAULT_ROBOT_SCRIPT,
    suffix: str = "",
    t0_us: int = 5_000_000,
    camera_size: tuple[int, int] = (32, 24),
    seed: int = 0,
    chunks: bool = True,
    loco_ramp_s: float = 0.0,
) -> RobotTruth:
    """Write the log to ``path`` and return the truth (``chunks=False``: a log without action chunks,
    as a recording of another teleoperation stack may be). ``loco_ramp_s`` > 0: the logged velocity
    command ramps to each new target at the rate that takes a full bin that long (the controller's
    jerk-limited smoother takes ~0.4 s to 0.2 m/s); the base moves with the ramped command."""
    import lcm

    from egolcm import action_chunk_t, camera_image_t, joint_command_t, locomotion_command_t

    rng = np.random.default_rng(seed)
    names = Channels(suffix).all()
    bounds = np.concatenate([[0.0], np.cumsum([s[0] for s in script])])
    dur = bounds[-1]
    t = np.arange(0.0, dur, 0.002)
    seg = np.clip(np.searchsorted(bounds, t, side="right") - 1, 0, len(script) - 1)
    cmd = np.array([s[1:4] for s in script])[seg]
    if loco_ramp_s > 0:
        rate = np.abs(np.array([0.2, 0.2, 0.3])) / loco_ramp_s * 0.002  # per 2 ms sample
        ramped = np.zeros_like(cmd)
        for n in range(1, len(t)):
            ramped[n] = ramped[n - 1] + np.clip(cmd[n] - ramped[n - 1], -rate, rate)
        cmd = ramped
    closed = np.array([s[4:6] for s in script], dtype=float)[seg]
    yaw = np.cumsum(cmd[:, 2]) * 0.002
    c, s_ = np.cos(yaw), np.sin(yaw)
    vw = np.stack([c * cmd[:, 0] - s_ * cmd[:, 1], s_ * cmd[:, 0] + c * cmd[:, 1]], axis=1)
    xy = np.cumsum(vw, axis=0) * 0.002
    z = 0.75 + 0.02 * np.sin(0.8 * t)
    tilt = np.stack([0.03 * np.sin(2.0 * t), 0.04 * np.sin(1.3 * t + 0.4)], axis=1)  # roll, pitch [rad]

    def quat_at(tt):
        r = np.interp(tt, t, tilt[:, 0])
        p = np.interp(tt, t, tilt[:, 1])
        y = np.interp(tt, t, yaw)
        return Rotation.from_euler("ZYX", np.stack([y, p, r], axis=1)).as_quat(scalar_first=True)

    # Hand closure ramps over 0.3 s toward the commanded posture (Dex3: left closes negative).
    k = 150
    closure = np.stack(
        [np.convolve(np.pad(closed[:, j], (k, k), mode="edge"), np.ones(k) / k, "same")[k:-k] for j in range(2)], axis=1
    )
    full = np.array([1.5708, 1.74533, 1.5708, 1.74533])
    hand_q = np.zeros((len(t), 14))
    hand_q[:, 3:7] = -closure[:, :1] * full
    hand_q[:, 10:14] = closure[:, 1:2] * full
    hand_cmd = np.zeros((len(t), 14))
    hand_cmd[:, 3:7] = -closed[:, :1] * full
    hand_cmd[:, 10:14] = closed[:, 1:2] * full
    q = _arm_q(t)
    quat = quat_at(t)
    log = lcm.EventLog(str(path), "w", overwrite=True)
    cam_t = []
    try:
        for n in range(len(t)):
            us = t0_us + int(round(t[n] * 1e6))
            st = state_message(us, q[n], hand_q[n], (xy[n, 0], xy[n, 1], z[n]), quat[n], seq=n)
            log.write_event(us + int(rng.integers(50, 300)), names["robot_state"], st.encode())
            lc = locomotion_command_t()
            lc.timestamp_us, lc.seq = us, n
            lc.vx, lc.vy, lc.yaw_rate, lc.base_height = float(cmd[n, 0]), float(cmd[n, 1]), float(cmd[n, 2]), 0.75
            log.write_event(us + 10, names["locomotion_command"], lc.encode())
            jc = joint_command_t()
            jc.timestamp_us, jc.seq = us, n
            jc.q = list(q[n])
            jc.dq = [0.0] * 29
            jc.kp = [0.0] * 29
            jc.kd = [0.0] * 29
            jc.hand_q = list(hand_cmd[n])
            jc.hand_kp = [1.5] * 14
            jc.hand_kd = [0.2] * 14
            log.write_event(us + 20, names["joint_command"], jc.encode())
            if n % 25 == 0 and chunks:
                # the chunk a policy computed from this step's observation: the script's next 50 steps
                rows = np.zeros((spec.CHUNK_LENGTH, spec.ACTION_DIM), np.float32)
                step_seg = np.clip(
                    np.searchsorted(bounds, t[n] + 0.05 * np.arange(spec.CHUNK_LENGTH) + 1e-9, side="right") - 1,
                    0,
                    len(script) - 1,
                )
                rows[:, spec.LOCOMOTION] = np.sign(np.array([sc[1:4] for sc in script])[step_seg])
                rows[:, spec.GRIPPER] = np.array([sc[4:6] for sc in script], dtype=np.float32)[step_seg]
                ac = action_chunk_t()
                ac.seq, ac.obs_timestamp_us, ac.publish_timestamp_us = n // 25, us, us
                ac.step_period_s, ac.num_steps, ac.action_dim = 0.05, spec.CHUNK_LENGTH, spec.ACTION_DIM
                ac.actions = rows.tolist()
                ac.inference_ms, ac.policy = 0.0, "synthetic"
                log.write_event(us + 30, names["action_chunk"], ac.encode())
            if n % 25 == 0:
                w, h = camera_size
                img = np.full((h, w, 3), (n // 25) % 256, dtype=np.uint8)
                ci = camera_image_t()
                ci.timestamp_us, ci.seq, ci.width, ci.height, ci.encoding = us, n // 25, w, h, "rgb8"
                ci.fx = ci.fy = float(w)
                ci.cx, ci.cy = w / 2.0, h / 2.0
                ci.data = img.tobytes()
                ci.size = len(ci.data)
                log.write_event(us + 500, names["camera_rgb"], ci.encode())
                cam_t.append(us * 1e-6)
    finally:
        log.close()
    t_steps = t0_us * 1e-6 + np.arange(0.0, t[-1] + 1e-9, 0.05)
    rel = t_steps - t0_us * 1e-6
    # a step starting on a segment boundary is the new segment's (1e-9: the boundaries' rounding)
    sseg = np.clip(np.searchsorted(bounds, rel + 1e-9, side="right") - 1, 0, len(script) - 1)
    bins = np.sign(np.array([s[1:4] for s in script])[sseg]).astype(np.float32)
    grip = np.array([s[4:6] for s in script], dtype=np.float32)[sseg]
    near = np.zeros(len(rel), dtype=bool)
    for b in bounds[1:-1]:
        near |= np.abs(rel - b) < 0.4
    return RobotTruth(
        t_s=t_steps,
        q_at=lambda tt: _arm_q(np.asarray(tt) - t0_us * 1e-6),
        base_quat_at=lambda tt: quat_at(np.asarray(tt) - t0_us * 1e-6),
        bins=bins,
        grippers=grip,
        near_transition=near,
        camera_t_s=np.asarray(cam_t),
    )
