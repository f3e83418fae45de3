"""Robot episodes recorded by this project's stack (``egohumanoid run --record``): LCM logs.

Channels and types come from config/channels.yaml (a run may append a suffix to every channel
name; it is detected when not given). Times are the messages' own ``timestamp_us`` (capture
time, int64 microseconds), not the logger's receive times; a message recorded twice with the same
time (a lock-step sim re-sends the state and frame it waits on) counts once. Joint order: Unitree SDK (29 body
joints; hands left 7 then right 7 in Dex3 order). Base quaternion w x y z.

A log may be in its compact form (formats/lcm_compact.py: ``lcm.log.xz`` with the camera frames'
pixels in ``lcm.log.camera.mp4``): read alike, the same arrays, frames and times.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from egohumanoid.formats.lcm_compact import camera_video_name, stripped_frame
from egohumanoid.transport.channels import Channels, message_type
from egohumanoid.transport.log import LogError, detect_suffix, find_log, is_compressed_log, iter_events, read_events_at
from egohumanoid.transport.messages import image_array

US = 1e-6

#: The log cannot be used; the message says why (the transport layer's error).
RobotLogError = LogError
__all__ = ["RobotLogError", "RobotRecording", "find_log", "read_robot_log"]


@dataclass
class RobotRecording:
    path: str
    state_t_s: np.ndarray  # (N,) [s]
    q: np.ndarray  # (N, 29) [rad]
    hand_q: np.ndarray  # (N, 14) [rad]
    base_pos: np.ndarray  # (N, 3) pelvis in the world [m]
    base_quat: np.ndarray  # (N, 4) w x y z
    loco_t_s: np.ndarray  # (M,) [s]
    loco: np.ndarray  # (M, 4) vx [m/s], vy [m/s], yaw rate [rad/s], base height [m]
    cmd_t_s: np.ndarray  # (K,) joint command times [s]
    cmd_hand_q: np.ndarray  # (K, 14) commanded hand targets [rad]
    camera_t_s: np.ndarray  # (F,) [s]
    camera_offsets: list = field(default_factory=list)  # file offsets of the camera events
    camera_channel: str = ""
    # a compact log: its camera video, and per camera frame the video frame holding its pixels (-1: in the log)
    camera_video: str = ""
    camera_video_frames: list = field(default_factory=list)
    # the action chunks the controller received (policy or teleoperator), in log order
    chunk_seq: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    chunk_obs_us: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # observation time [us]
    chunk_publish_us: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # publish time [us]
    chunk_step_s: np.ndarray = field(default_factory=lambda: np.zeros(0))  # step period [s]
    chunk_actions: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 18), np.float32))  # (C, steps, 18)

    def camera_frames(self, indices):
        """Yield RGB uint8 (H, W, 3) camera frames at ``indices``."""
        indices = [int(i) for i in indices]
        vids = [self.camera_video_frames[i] for i in indices] if self.camera_video_frames else [-1] * len(indices)
        if all(v < 0 for v in vids):
            yield from self._logged_frames(indices)
            return
        from egohumanoid.formats.video import VideoFrames

        if not Path(self.camera_video).exists():
            raise RobotLogError(f"{self.path}: its camera frames' video {self.camera_video} is missing")
        video = VideoFrames(self.camera_video, recording_t0_ns=0)
        if all(v >= 0 for v in vids) and all(b >= a for a, b in zip(vids, vids[1:])):
            yield from video.frames(vids)  # the usual request: in time order, decoded as it goes
            return
        wanted = sorted({v for v in vids if v >= 0})  # mixed or out of order: the frames asked for, once
        got = dict(zip(wanted, video.frames(wanted)))
        in_log = sorted({i for i, v in zip(indices, vids) if v < 0})
        logged = dict(zip(in_log, self._logged_frames(in_log)))
        for i, v in zip(indices, vids):
            yield got[v] if v >= 0 else logged[i]

    def _logged_frames(self, indices):
        camera_image_t = message_type("camera_rgb")
        offsets = [self.camera_offsets[i] for i in indices]
        for i, data in zip(indices, read_events_at(self.path, offsets)):
            msg = camera_image_t.decode(data)
            if msg.encoding != "rgb8":
                raise RobotLogError(f"{self.path}: camera frame {i} has encoding '{msg.encoding}', need rgb8")
            yield image_array(msg)


def read_robot_log(path: str | Path, channel_suffix: str | None = None) -> RobotRecording:
    """Read robot state, locomotion and joint commands, and index the camera frames."""
    robot_state_t, locomotion_command_t = message_type("robot_state"), message_type("locomotion_command")
    joint_command_t, camera_image_t = message_type("joint_command"), message_type("camera_rgb")
    action_chunk_t = message_type("action_chunk")

    log_path = find_log(path)
    compact = is_compressed_log(log_path)
    events = [(off, ch, data) for off, ch, _, data in iter_events(log_path)]
    seen = {ch for _, ch, _ in events}
    suffix = channel_suffix if channel_suffix is not None else detect_suffix(seen, "robot_state", str(log_path))
    names = Channels(suffix).all()
    st_t, q, hq, bp, bq = [], [], [], [], []
    lo_t, lo = [], []
    jc_t, jc = [], []
    cam_t, cam_off, cam_vid = [], [], []
    ch_meta, ch_act = [], []
    bad = 0
    for off, ch, data in events:
        try:
            if ch == names["robot_state"]:
                m = robot_state_t.decode(data)
                st_t.append(m.timestamp_us)
                q.append(m.q)
                hq.append(m.hand_q)
                bp.append(m.base_pos)
                bq.append(m.base_quat)
            elif ch == names["locomotion_command"]:
                m = locomotion_command_t.decode(data)
                lo_t.append(m.timestamp_us)
                lo.append((m.vx, m.vy, m.yaw_rate, m.base_height))
            elif ch == names["joint_command"]:
                m = joint_command_t.decode(data)
                jc_t.append(m.timestamp_us)
                jc.append(m.hand_q)
            elif ch == names["camera_rgb"]:
                m = camera_image_t.decode(data)
                cam_t.append(m.timestamp_us)
                cam_off.append(off)
                cam_vid.append(compact and stripped_frame(m))  # its pixels are in the camera video
            elif ch == names["action_chunk"]:
                m = action_chunk_t.decode(data)
                a = np.asarray(m.actions, np.float32)
                if a.ndim != 2 or a.shape[1] != 18 or (ch_act and a.shape != ch_act[0].shape):
                    raise ValueError(f"action chunk of shape {a.shape}")
                ch_meta.append((m.seq, m.obs_timestamp_us, m.publish_timestamp_us, m.step_period_s))
                ch_act.append(a)
        except ValueError:
            bad += 1
    if len(st_t) < 2:
        raise RobotLogError(
            f"{log_path}: fewer than 2 robot_state messages on '{names['robot_state']}' "
            f"(channels in the log: {sorted(seen)})"
        )

    def order(t, *arrays):
        t = np.asarray(t, dtype=np.int64)
        keep = np.ones(len(t), dtype=bool)
        if len(t):
            idx = np.argsort(t, kind="stable")
            t = t[idx]
            keep[1:] = np.diff(t) > 0
            arrays = [np.asarray(a)[idx][keep] for a in arrays]
            t = t[keep]
        return (t * US, *arrays)

    st = order(st_t, np.asarray(q, float), np.asarray(hq, float), np.asarray(bp, float), np.asarray(bq, float))
    lo_ = order(lo_t, np.asarray(lo, float).reshape(-1, 4))
    jc_ = order(jc_t, np.asarray(jc, float).reshape(-1, 14))
    cam_t_arr = np.asarray(cam_t, dtype=np.int64)
    corder = np.argsort(cam_t_arr, kind="stable")
    if len(corder):  # a frame re-sent by a lock-step sim waiting for its chunk: the first copy only
        corder = corder[np.r_[True, np.diff(cam_t_arr[corder]) > 0]]
    # a compact log's camera video: one frame per time stamp of the frames whose pixels it holds, in time order
    rank = {t: k for k, t in enumerate(sorted({int(t) for t, moved in zip(cam_t, cam_vid) if moved}))}
    rec = RobotRecording(
        path=str(log_path),
        state_t_s=st[0],
        q=st[1],
        hand_q=st[2],
        base_pos=st[3],
        base_quat=st[4],
        loco_t_s=lo_[0],
        loco=lo_[1],
        cmd_t_s=jc_[0],
        cmd_hand_q=jc_[1],
        camera_t_s=cam_t_arr[corder] * US,
        camera_offsets=[cam_off[i] for i in corder],
        camera_channel=names["camera_rgb"],
        camera_video=str(camera_video_name(log_path)) if rank else "",
        camera_video_frames=[rank[int(cam_t[i])] if cam_vid[i] else -1 for i in corder] if rank else [],
    )
    if ch_meta:
        meta = np.asarray(ch_meta, dtype=np.float64)
        rec.chunk_seq, rec.chunk_obs_us, rec.chunk_publish_us = (
            np.asarray([c[i] for c in ch_meta], np.int64) for i in range(3)
        )
        rec.chunk_step_s = meta[:, 3]
        rec.chunk_actions = np.stack(ch_act)
    rec.undecodable = bad  # type: ignore[attr-defined]
    return rec
