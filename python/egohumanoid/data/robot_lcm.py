"""Robot episodes recorded by this project's stack (``egohumanoid run --record``): LCM logs.

Channels and types come from config/channels.yaml (a run may append a suffix to every channel
name; it is detected when not given). Times are the messages' own ``timestamp_us`` (capture
time, int64 microseconds), not the logger's receive times. Joint order: Unitree SDK (29 body
joints; hands left 7 then right 7 in Dex3 order). Base quaternion w x y z.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from egohumanoid.paths import config_path

LCM_LOG_MAGIC = b"\xed\xa1\xda\x01"
US = 1e-6


class RobotLogError(ValueError):
    """The log cannot be used; the message says why."""


def channel_names(suffix: str = "") -> dict[str, str]:
    """channel key (robot_state, ...) -> name with ``suffix``."""
    with open(config_path("channels.yaml")) as f:
        ch = yaml.safe_load(f)["channels"]
    return {k: v["name"] + suffix for k, v in ch.items()}


def find_log(path: str | Path) -> Path:
    """The LCM log itself, or the one log inside a run directory (found by its magic number)."""
    p = Path(path)
    if not p.exists():
        raise RobotLogError(f"{p}: not found")
    if p.is_file():
        return p
    logs = []
    for c in sorted(p.rglob("*")):
        if c.is_file() and c.stat().st_size >= 4:
            with open(c, "rb") as f:
                if f.read(4) == LCM_LOG_MAGIC:
                    logs.append(c)
    if not logs:
        raise RobotLogError(f"{p}: no LCM log in this directory (expected the file lcm-logger writes)")
    if len(logs) > 1:
        raise RobotLogError(f"{p}: several LCM logs ({', '.join(str(x) for x in logs)}); pass one")
    return logs[0]


@dataclass
class RobotRecording:
    path: str
    state_t_s: np.ndarray          # (N,) [s]
    q: np.ndarray                  # (N, 29) [rad]
    hand_q: np.ndarray             # (N, 14) [rad]
    base_pos: np.ndarray           # (N, 3) pelvis in the world [m]
    base_quat: np.ndarray          # (N, 4) w x y z
    loco_t_s: np.ndarray           # (M,) [s]
    loco: np.ndarray               # (M, 4) vx [m/s], vy [m/s], yaw rate [rad/s], base height [m]
    cmd_t_s: np.ndarray            # (K,) joint command times [s]
    cmd_hand_q: np.ndarray         # (K, 14) commanded hand targets [rad]
    camera_t_s: np.ndarray         # (F,) [s]
    camera_offsets: list = field(default_factory=list)   # file offsets of the camera events
    camera_channel: str = ""

    def camera_frames(self, indices):
        """Yield RGB uint8 (H, W, 3) camera frames at ``indices``."""
        import lcm
        from egolcm import camera_image_t

        log = lcm.EventLog(self.path, "r")
        try:
            for i in indices:
                log.seek(self.camera_offsets[int(i)])
                ev = log.read_next_event()
                msg = camera_image_t.decode(ev.data)
                if msg.encoding != "rgb8":
                    raise RobotLogError(f"{self.path}: camera frame {i} has encoding '{msg.encoding}', need rgb8")
                yield np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.width, 3)
        finally:
            log.close()


def _detect_suffix(channels_seen: set[str], base: str, path: str = "log") -> str:
    if base in channels_seen:
        return ""
    cands = sorted({c[len(base):] for c in channels_seen if c.startswith(base)})
    if len(cands) == 1:
        return cands[0]
    if not channels_seen:
        raise RobotLogError(f"{path}: the log holds no complete event (empty, or cut off right after it started)")
    if not cands:
        raise RobotLogError(f"{path}: no '{base}' channel in the log (channels: {sorted(channels_seen)}); "
                            f"record with egohumanoid run --record, which logs the robot state")
    raise RobotLogError(f"{path}: several '{base}*' channels ({cands}); pass channel_suffix")


def read_robot_log(path: str | Path, channel_suffix: str | None = None) -> RobotRecording:
    """Read robot state, locomotion and joint commands, and index the camera frames."""
    import lcm
    from egolcm import camera_image_t, joint_command_t, locomotion_command_t, robot_state_t

    log_path = find_log(path)
    try:
        log = lcm.EventLog(str(log_path), "r")
    except (IOError, OSError) as e:
        raise RobotLogError(f"{log_path}: not a readable LCM log ({e})") from e
    events = []
    seen: set[str] = set()
    try:
        while True:
            off = log.tell()
            ev = log.read_next_event()
            if ev is None:
                break
            seen.add(ev.channel)
            events.append((off, ev.channel, ev.data))
    finally:
        log.close()
    base = channel_names()
    suffix = channel_suffix if channel_suffix is not None else _detect_suffix(seen, base["robot_state"], str(log_path))
    names = channel_names(suffix)
    st_t, q, hq, bp, bq = [], [], [], [], []
    lo_t, lo = [], []
    jc_t, jc = [], []
    cam_t, cam_off = [], []
    bad = 0
    for off, ch, data in events:
        try:
            if ch == names["robot_state"]:
                m = robot_state_t.decode(data)
                st_t.append(m.timestamp_us); q.append(m.q); hq.append(m.hand_q)
                bp.append(m.base_pos); bq.append(m.base_quat)
            elif ch == names["locomotion_command"]:
                m = locomotion_command_t.decode(data)
                lo_t.append(m.timestamp_us); lo.append((m.vx, m.vy, m.yaw_rate, m.base_height))
            elif ch == names["joint_command"]:
                m = joint_command_t.decode(data)
                jc_t.append(m.timestamp_us); jc.append(m.hand_q)
            elif ch == names["camera_rgb"]:
                m = camera_image_t.decode(data)
                cam_t.append(m.timestamp_us); cam_off.append(off)
        except ValueError:
            bad += 1
    if len(st_t) < 2:
        raise RobotLogError(f"{log_path}: fewer than 2 robot_state messages on '{names['robot_state']}' "
                            f"(channels in the log: {sorted(seen)})")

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
    rec = RobotRecording(path=str(log_path), state_t_s=st[0], q=st[1], hand_q=st[2], base_pos=st[3], base_quat=st[4],
                         loco_t_s=lo_[0], loco=lo_[1], cmd_t_s=jc_[0], cmd_hand_q=jc_[1],
                         camera_t_s=cam_t_arr[corder] * US, camera_offsets=[cam_off[i] for i in corder],
                         camera_channel=names["camera_rgb"])
    rec.undecodable = bad  # type: ignore[attr-defined]
    return rec
