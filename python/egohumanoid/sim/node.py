"""The fake G1 as an LCM process: ``python -m egohumanoid.sim.node [options]``.

Subscribes EGO_JOINT_CMD and EGO_LOCO_CMD (plus EGO_ACTION_CHUNK in lock-step, only to know when a
chunk has been sent), publishes EGO_ROBOT_STATE every physics step (500 Hz), EGO_CAMERA_RGB (and
EGO_CAMERA_DEPTH on request) at 20 Hz, and in lock-step EGO_SIM_CLOCK every step. Channel names
carry the run's suffix.

Real time: physics is paced to the wall clock (absolute deadlines; a lag over 50 ms re-syncs and
is counted); timestamps are CLOCK_REALTIME [us] (the controller's wall clock).

Lock-step protocol, per physics step k at simulated time t_k = start_time_us + k * dt (sim time [us];
start_time_us = 1 s because the controller rejects timestamps <= 0):
  1. publish EGO_ROBOT_STATE(t_k), and on camera steps EGO_CAMERA_RGB(t_k, seq = frame number);
  2. if a policy frame is due (frame seq % await_chunk_every == 0, latency policy_latency_steps),
     wait for an EGO_ACTION_CHUNK with obs_timestamp_us >= its t (re-publishing the frame every
     retry_s; the client ignores frames it has answered);
  3. publish EGO_SIM_CLOCK(t_k, k);
  4. wait for EGO_JOINT_CMD and EGO_LOCO_CMD stamped >= t_k (re-publishing state and clock every
     retry_s; the controller ignores a clock that does not advance), apply them, step physics.
A wait that times out is counted and the step goes on with the last command; a missing policy is
then no longer waited for until it sends a chunk again. With the same inputs two runs give the
same messages.

Malformed input (undecodable, wrong sizes, non-finite values, gains or velocities out of range,
timestamps <= 0, in the future or out of order) is rejected, counted per channel and reason, logged,
and reported in the summary; the sim goes on.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import select
import signal
import sys
import time
from collections import defaultdict, deque
from pathlib import Path

import lcm
import mujoco
import numpy as np

from egohumanoid.deploy.channels import Channels, check_url, lcm_url, monotonic_us, wall_us
from egohumanoid.sim.camera import HeadCamera
from egohumanoid.sim.config import SimConfig, load_sim_config
from egohumanoid.sim.fake_robot import FakeRobot
from egohumanoid.sim.robot_model import LEG_IDX, NUM_BODY, NUM_HAND
from egohumanoid.sim.scenes import get_scene, scene_names

log = logging.getLogger("egohumanoid.sim")


def _import_types():
    try:
        from egolcm import (action_chunk_t, camera_image_t, joint_command_t, locomotion_command_t,
                            robot_state_t, sim_clock_t)
    except ImportError as e:
        raise SystemExit(f"LCM types are not generated ({e}): build the project first (make build)") from e
    return action_chunk_t, camera_image_t, joint_command_t, locomotion_command_t, robot_state_t, sim_clock_t


class Rejections:
    """Counts rejected messages per channel and reason; logs the first few of each kind."""

    def __init__(self):
        self.counts: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
        self.last_error = ""

    def reject(self, channel: str, reason: str, detail: str) -> None:
        n = self.counts[channel][reason] + 1
        self.counts[channel][reason] = n
        self.last_error = f"{channel}: {reason}: {detail}"
        if n <= 5 or n % 1000 == 0:
            log.warning("rejected message #%d on %s (%s): %s", n, channel, reason, detail)

    def total(self) -> int:
        return sum(sum(v.values()) for v in self.counts.values())

    def as_dict(self) -> dict:
        return {ch: dict(v) for ch, v in self.counts.items()}


class SimNode:
    """Owns the FakeRobot, the camera and the LCM link. Single-threaded."""

    def __init__(self, cfg: SimConfig, scene: str, url: str, suffix: str, lockstep: bool, duration_s: float | None,
                 await_chunk_every: int = 1, viewer: bool = False):
        (self.T_chunk, self.T_img, self.T_jc, self.T_lc, self.T_state, self.T_clock) = _import_types()
        self.cfg = cfg
        self.scene = get_scene(scene, cfg)
        self.robot = FakeRobot(self.scene, cfg)
        self.camera = HeadCamera(self.scene.model, cfg.model.head_camera, cfg.camera.width, cfg.camera.height,
                                 cfg.camera.depth, cfg.camera.slices)
        self.ch = Channels(suffix)
        self.lc = lcm.LCM(check_url(url))
        self.lockstep = lockstep
        self.duration_s = duration_s
        self.await_every = max(1, int(await_chunk_every))
        self.rej = Rejections()
        self.dt_us = int(round(self.robot.dt * 1e6))
        self.cam_every = cfg.camera_every_n_steps
        self.stop_requested = False
        # command bookkeeping
        self.last_jc_ts = -1
        self.last_lc_ts = -1
        self.joint_cmds = 0
        self.loco_cmds = 0
        self.last_chunk_obs_ts = -1
        self.chunks_seen = 0
        self.policy_absent = False
        self.pending_chunks: deque[tuple[int, int]] = deque()    # (due step, obs timestamp)
        self.waits = {"command_timeouts": 0, "chunk_timeouts": 0, "command_wait_s": 0.0, "chunk_wait_s": 0.0,
                      "retries": 0}
        self.seen_command = False
        self.seen_chunk = False
        self.frame_seq = 0
        self.frame_times: deque[int] = deque(maxlen=400)   # capture times of recent frames [us]
        self.frame_publish: deque[tuple[int, int, int]] = deque(maxlen=2000)  # (seq, capture, published) [us]
        self.state_seq = 0
        self.render_ms: list[float] = []
        self.step_us: list[float] = []
        self.realtime_resyncs = 0
        self.traj: list[np.ndarray] = []
        self.lc.subscribe(self.ch.joint_command, self._on_joint)
        self.lc.subscribe(self.ch.locomotion_command, self._on_loco)
        if lockstep:
            self.lc.subscribe(self.ch.action_chunk, self._on_chunk)
        self._state_msg = self.T_state()
        self._viewer = None
        if viewer:
            if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
                import mujoco.viewer
                self._viewer = mujoco.viewer.launch_passive(self.scene.model, self.robot.data)
            else:
                log.warning("--viewer: no display (DISPLAY unset); running headless")
        self.robot.forward_kinematics()
        self.initial_ee = [p.copy() for p in self.robot.ee_poses_base()]
        self.initial_objects = {n: self.robot.data.xpos[b].tolist() for n, b in self.scene.objects.items()}

    # ---- time --------------------------------------------------------------------------------
    def sim_us(self) -> int:
        """Simulated time on the wire [us]: lockstep.start_time_us + steps * dt."""
        return self.cfg.lockstep.start_time_us + self.robot.step_count * self.dt_us

    def now_us(self) -> int:
        if self.lockstep:
            return self.sim_us()
        return wall_us() if self.cfg.realtime.clock == "realtime" else monotonic_us()

    # ---- inputs ------------------------------------------------------------------------------
    def _on_joint(self, channel: str, data: bytes) -> None:
        try:
            m = self.T_jc.decode(data)
        except Exception as e:  # noqa: BLE001 - any decode failure is a malformed message
            self.rej.reject(channel, "decode", f"not a joint_command_t of the expected size/type ({e})")
            return
        arrays = {k: np.asarray(getattr(m, k), dtype=float) for k in ("q", "dq", "kp", "kd", "hand_q", "hand_kp", "hand_kd")}
        for k, v in arrays.items():
            want = NUM_HAND if k.startswith("hand") else NUM_BODY
            if v.shape != (want,):
                self.rej.reject(channel, "size", f"{k} has {v.size} entries, expected {want}")
                return
            if not np.all(np.isfinite(v)):
                self.rej.reject(channel, "nonfinite", f"{k} has a non-finite value")
                return
        pd = self.cfg.pd
        for k in ("kp", "hand_kp"):
            if np.any(arrays[k] < 0) or np.any(arrays[k] > pd.max_kp):
                self.rej.reject(channel, "range", f"{k} outside [0, {pd.max_kp}]")
                return
        for k in ("kd", "hand_kd"):
            if np.any(arrays[k] < 0) or np.any(arrays[k] > pd.max_kd):
                self.rej.reject(channel, "range", f"{k} outside [0, {pd.max_kd}]")
                return
        if np.any(np.abs(arrays["dq"]) > pd.max_dq):
            bad = int(np.argmax(np.abs(arrays["dq"])))
            self.rej.reject(channel, "range", f"dq[{bad}] = {arrays['dq'][bad]:.3g} rad/s beyond {pd.max_dq}")
            return
        j = self.robot.j
        margin = 0.05
        upper = np.setdiff1d(np.arange(NUM_BODY), LEG_IDX)
        q = arrays["q"][upper]
        lo, hi = j.body_range[upper, 0] - margin, j.body_range[upper, 1] + margin
        if np.any(q < lo) or np.any(q > hi):
            bad = upper[np.argmax((q < lo) | (q > hi))]
            self.rej.reject(channel, "range", f"q[{bad}] = {arrays['q'][bad]:.3f} outside the joint's limits")
            return
        hq = arrays["hand_q"]
        if np.any(hq < j.hand_range[:, 0] - margin) or np.any(hq > j.hand_range[:, 1] + margin):
            self.rej.reject(channel, "range", "hand_q outside the joints' limits")
            return
        if not self._stamp_ok(channel, int(m.timestamp_us), self.last_jc_ts):
            return
        self.robot.set_joint_command(arrays["q"], arrays["dq"], arrays["kp"], arrays["kd"], arrays["hand_q"],
                                     arrays["hand_kp"], arrays["hand_kd"])
        self.last_jc_ts = max(self.last_jc_ts, int(m.timestamp_us))
        self.joint_cmds += 1
        self.seen_command = True

    FUTURE_TOLERANCE_US = 1_000_000     # real time: the controller's clock may lead ours by this much

    def _stamp_ok(self, channel: str, ts: int, last: int) -> bool:
        """A command stamped <= 0 or in the future (lock-step: after the current step; real time: more
        than 1 s ahead) is out of range; one older than the last accepted is stale (out of order). Either
        would break the lock-step wait or override a newer command."""
        now = self.now_us()
        ahead = 0 if self.lockstep else self.FUTURE_TOLERANCE_US
        if ts <= 0 or ts > now + ahead:
            self.rej.reject(channel, "range", f"timestamp_us {ts} is <= 0 or in the future (now {now})")
            return False
        if ts < last:
            self.rej.reject(channel, "stale", f"timestamp_us {ts} older than the last accepted command ({last})")
            return False
        return True

    def _on_loco(self, channel: str, data: bytes) -> None:
        try:
            m = self.T_lc.decode(data)
        except Exception as e:  # noqa: BLE001
            self.rej.reject(channel, "decode", f"not a locomotion_command_t ({e})")
            return
        v = np.array([m.vx, m.vy, m.yaw_rate, m.base_height], dtype=float)
        if not np.all(np.isfinite(v)):
            self.rej.reject(channel, "nonfinite", "a velocity or the height is non-finite")
            return
        b = self.cfg.base
        if np.hypot(v[0], v[1]) > b.accept_speed_m_s or abs(v[2]) > b.accept_yaw_rate_rad_s:
            self.rej.reject(channel, "range", f"velocity ({v[0]:.3g}, {v[1]:.3g}, {v[2]:.3g}) beyond the accepted "
                            f"{b.accept_speed_m_s} m/s, {b.accept_yaw_rate_rad_s} rad/s")
            return
        lo, hi = b.accept_height_range_m
        if not lo <= v[3] <= hi:
            self.rej.reject(channel, "range", f"base_height {v[3]:.3g} m outside [{lo}, {hi}]")
            return
        if not self._stamp_ok(channel, int(m.timestamp_us), self.last_lc_ts):
            return
        self.robot.set_locomotion_command(*v)
        self.last_lc_ts = max(self.last_lc_ts, int(m.timestamp_us))
        self.loco_cmds += 1

    def _on_chunk(self, channel: str, data: bytes) -> None:
        try:
            m = self.T_chunk.decode(data)
        except Exception:  # noqa: BLE001 - the controller rejects and counts bad chunks; we only watch
            return
        if int(m.obs_timestamp_us) not in self.frame_times:
            return     # not computed from one of our frames (a stray or malformed chunk): no lock-step effect
        self.last_chunk_obs_ts = max(self.last_chunk_obs_ts, int(m.obs_timestamp_us))
        self.chunks_seen += 1
        self.seen_chunk = True
        if self.policy_absent:
            log.info("policy is back (chunk for t=%d us): waiting for its chunks again", m.obs_timestamp_us)
            self.policy_absent = False

    def _drain(self, timeout_s: float = 0.0) -> bool:
        """Handle pending LCM messages; wait up to timeout_s for the first. True if any handled."""
        got = False
        fd = self.lc.fileno()
        t = timeout_s
        while True:
            r, _, _ = select.select([fd], [], [], t)
            if not r:
                return got
            self.lc.handle()
            got = True
            t = 0.0

    # ---- outputs -----------------------------------------------------------------------------
    def publish_state(self, ts: int) -> None:
        s = self.robot.state()
        m = self._state_msg
        m.timestamp_us = ts
        m.seq = self.state_seq
        m.q, m.dq, m.tau = s["q"].tolist(), s["dq"].tolist(), s["tau"].tolist()
        m.hand_q, m.hand_dq = s["hand_q"].tolist(), s["hand_dq"].tolist()
        m.base_pos, m.base_quat = s["base_pos"].tolist(), s["base_quat"].tolist()
        m.base_lin_vel, m.base_ang_vel = s["base_lin_vel"].tolist(), s["base_ang_vel"].tolist()
        self.lc.publish(self.ch.robot_state, m.encode())

    def capture(self, ts: int) -> list[tuple[str, bytes]]:
        """Render the head camera; return the encoded messages (published by the caller)."""
        t0 = time.perf_counter()
        self.robot.forward_kinematics()
        rgb, depth = self.camera.render(self.robot.data)
        self.render_ms.append((time.perf_counter() - t0) * 1e3)
        out = []
        for ch, img, enc in ((self.ch.camera_rgb, rgb, "rgb8"), (self.ch.camera_depth, depth, "depth32f")):
            if img is None:
                continue
            m = self.T_img()
            m.timestamp_us, m.seq = ts, self.frame_seq
            m.width, m.height, m.encoding = self.camera.width, self.camera.height, enc
            m.fx, m.fy, m.cx, m.cy = self.camera.fx, self.camera.fy, self.camera.cx, self.camera.cy
            raw = np.ascontiguousarray(img).astype("<f4" if enc == "depth32f" else np.uint8).tobytes()
            m.size, m.data = len(raw), raw
            out.append((ch, m.encode()))
        return out

    def publish_clock(self) -> None:
        m = self.T_clock()
        m.timestamp_us, m.step = self.sim_us(), self.robot.step_count
        self.lc.publish(self.ch.sim_clock, m.encode())

    # ---- lock-step waits ---------------------------------------------------------------------
    def _timeout(self, normal: float) -> float:
        return self.cfg.lockstep.startup_timeout_s if not (self.seen_command and self.seen_chunk) else normal

    def _wait_chunk(self, obs_ts: int, frames: list[tuple[str, bytes]]) -> None:
        if self.policy_absent or self.last_chunk_obs_ts >= obs_ts:
            return
        ls = self.cfg.lockstep
        t0 = time.monotonic()
        limit = self.cfg.lockstep.startup_timeout_s if not self.seen_chunk else ls.chunk_timeout_s
        while self.last_chunk_obs_ts < obs_ts and not self.stop_requested:
            if time.monotonic() - t0 > limit:
                self.waits["chunk_timeouts"] += 1
                self.policy_absent = True
                log.warning("no chunk for the frame at t=%.3f s within %.1f s: going on without the policy "
                            "until it sends again", obs_ts / 1e6, limit)
                break
            if not self._drain(ls.retry_s) and self.last_chunk_obs_ts < obs_ts:
                self.waits["retries"] += 1
                for ch, raw in frames:              # the frame may have been sent before the client subscribed
                    self.lc.publish(ch, raw)
        self.waits["chunk_wait_s"] += time.monotonic() - t0

    def _wait_commands(self, ts: int) -> None:
        ls = self.cfg.lockstep
        t0 = time.monotonic()
        limit = ls.startup_timeout_s if not self.seen_command else ls.command_timeout_s
        while (self.last_jc_ts < ts or self.last_lc_ts < ts) and not self.stop_requested:
            if time.monotonic() - t0 > limit:
                self.waits["command_timeouts"] += 1
                log.warning("no controller command for t=%.3f s within %.1f s: stepping with the last one",
                            ts / 1e6, limit)
                break
            if not self._drain(ls.retry_s) and (self.last_jc_ts < ts or self.last_lc_ts < ts):
                self.waits["retries"] += 1
                self.publish_state(ts)
                self.publish_clock()
        self.waits["command_wait_s"] += time.monotonic() - t0

    # ---- main loop ---------------------------------------------------------------------------
    def _record(self) -> None:
        if self.robot.step_count % 10:
            return
        self.robot.forward_kinematics()
        left, right = self.robot.ee_poses_base()
        b = self.robot.base
        self.traj.append(np.concatenate([[self.robot.time_s], b.pos, [b.yaw], left[:3, 3], right[:3, 3],
                                         [self.robot.grasp.closure[0], self.robot.grasp.closure[1]]]))

    def run(self) -> int:
        steps_total = None if self.duration_s is None else int(round(self.duration_s / self.robot.dt))
        wall0 = time.monotonic()
        deadline = wall0
        lat = self.cfg.lockstep.policy_latency_steps
        log.info("sim running: scene=%s lockstep=%s duration=%s", self.scene.name, self.lockstep, self.duration_s)
        while not self.stop_requested and (steps_total is None or self.robot.step_count < steps_total):
            k = self.robot.step_count
            ts = self.now_us()
            t_step = time.perf_counter()
            if k % self.cfg.physics.state_every_n_steps == 0:
                self.publish_state(ts)
                self.state_seq += 1
            frames: list[tuple[str, bytes]] = []
            if k % self.cam_every == 0:
                frames = self.capture(ts)
                self.frame_times.append(ts)
                if not self.lockstep:     # handed to LCM at this time (the publish call sends the fragments)
                    self.frame_publish.append((self.frame_seq, ts, self.now_us()))
                for ch, raw in frames:
                    self.lc.publish(ch, raw)
                if self.lockstep and self.frame_seq % self.await_every == 0:
                    self.pending_chunks.append((k + lat, ts))
                self.frame_seq += 1
            if self.lockstep:
                while self.pending_chunks and self.pending_chunks[0][0] <= k:
                    _, obs = self.pending_chunks.popleft()
                    self._wait_chunk(obs, frames if obs == ts else [])
                self.publish_clock()
                self._wait_commands(ts)
            else:
                self._drain(0.0)
            self.robot.step()
            self._record()
            self.step_us.append((time.perf_counter() - t_step) * 1e6)
            if self._viewer is not None and k % 16 == 0:
                if not self._viewer.is_running():
                    self.stop_requested = True
                self._viewer.sync()
            if not self.lockstep:
                deadline += self.robot.dt
                now = time.monotonic()
                if now < deadline:
                    time.sleep(deadline - now)
                elif now - deadline > 0.05:
                    self.realtime_resyncs += 1
                    deadline = now
        self.wall_s = time.monotonic() - wall0
        return 0

    def summary(self) -> dict:
        self.robot.forward_kinematics()
        left, right = self.robot.ee_poses_base()
        b = self.robot.base

        def pose(t: np.ndarray) -> dict:
            q = np.empty(4)
            mujoco.mju_mat2Quat(q, t[:3, :3].reshape(-1))
            return {"pos": t[:3, 3].tolist(), "quat_wxyz": q.tolist()}

        def stats(v: list[float]) -> dict:
            if not v:
                return {}
            a = np.asarray(v)
            return {"mean": float(a.mean()), "p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)),
                    "max": float(a.max())}

        sim_s = self.robot.time_s
        wall = getattr(self, "wall_s", float("nan"))
        return {
            "scene": self.scene.name, "lockstep": self.lockstep, "steps": self.robot.step_count,
            "sim_time_s": sim_s, "wall_time_s": wall, "real_time_factor": sim_s / wall if wall > 0 else None,
            "camera_frames": self.frame_seq, "camera": {"width": self.camera.width, "height": self.camera.height,
                                                        "rate_hz": self.cfg.camera.rate_hz, "depth": self.cfg.camera.depth},
            "render_ms": stats(self.render_ms), "step_us": stats(self.step_us),
            "frame_publish_delay_ms": stats([(p - c) / 1e3 for _, c, p in self.frame_publish]),
            "frame_publish_us": [list(x) for x in self.frame_publish],
            "joint_commands": self.joint_cmds, "locomotion_commands": self.loco_cmds, "chunks_seen": self.chunks_seen,
            "rejected": self.rej.as_dict(), "rejected_total": self.rej.total(), "last_error": self.rej.last_error,
            "lockstep_waits": self.waits, "realtime_resyncs": self.realtime_resyncs,
            "final_base": {"pos": b.pos.tolist(), "yaw_rad": b.yaw, "quat_wxyz": b.quat.tolist()},
            "final_wrists_base": {"left": pose(left), "right": pose(right)},
            "initial_wrists_base": {"left": pose(self.initial_ee[0]), "right": pose(self.initial_ee[1])},
            "grasp_events": [{"t_s": t, "hand": h, "event": e, "object": o} for t, h, e, o in self.robot.grasp.events],
            "holding": {"left": self.robot.grasp.holding(0), "right": self.robot.grasp.holding(1)},
            "objects_world": {n: self.robot.data.xpos[b].tolist() for n, b in self.scene.objects.items()},
            "initial_objects_world": self.initial_objects,
        }

    def trajectory(self) -> np.ndarray:
        """(N, 15) at 50 Hz: t, base x y z, yaw, left wrist xyz (base frame), right wrist xyz, closures."""
        return np.array(self.traj) if self.traj else np.zeros((0, 15))

    def close(self) -> None:
        self.camera.close()
        if self._viewer is not None:
            self._viewer.close()


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scene", default="empty", help=f"scene name ({', '.join(scene_names())})")
    p.add_argument("--config", default=None, help="sim config YAML (default config/sim.yaml)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config value")
    p.add_argument("--lcm-url", default=lcm_url(), help="LCM URL (udpm with ttl=0)")
    p.add_argument("--channel-suffix", default="", help="suffix appended to every channel name")
    p.add_argument("--lockstep", action="store_true", help="publish EGO_SIM_CLOCK and wait for the controller")
    p.add_argument("--duration", type=float, default=None, help="simulated seconds to run (default: until stopped)")
    p.add_argument("--await-chunk-every", type=int, default=1,
                   help="lock-step: the policy answers every Nth camera frame; wait for those chunks")
    p.add_argument("--depth", action="store_true", help="also publish depth images")
    p.add_argument("--viewer", action="store_true", help="open MuJoCo's viewer (needs a display)")
    p.add_argument("--summary", type=Path, default=None, help="write a JSON summary here at exit")
    p.add_argument("--trajectory", type=Path, default=None, help="write the base/wrist trajectory (.npy) here")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m egohumanoid.sim.node", description=__doc__.splitlines()[0])
    add_arguments(p)
    p.add_argument("-v", "--verbose", action="store_true")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(asctime)s %(levelname)s sim: %(message)s", stream=sys.stderr)
    overrides = list(args.set) + (["camera.depth=true"] if args.depth else [])
    cfg = load_sim_config(args.config, overrides)
    node = SimNode(cfg, args.scene, args.lcm_url, args.channel_suffix, args.lockstep, args.duration,
                   args.await_chunk_every, args.viewer)

    def _stop(signum, frame):  # noqa: ARG001
        node.stop_requested = True

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    try:
        rc = node.run()
    finally:
        summ = node.summary()
        if args.summary:
            args.summary.parent.mkdir(parents=True, exist_ok=True)
            args.summary.write_text(json.dumps(summ, indent=2))
        if args.trajectory:
            np.save(args.trajectory, node.trajectory())
        node.close()
    print(f"sim done: {summ['sim_time_s']:.2f} s simulated in {summ['wall_time_s']:.2f} s "
          f"(real-time factor {summ['real_time_factor'] or 0:.2f}), rejected {summ['rejected_total']}", file=sys.stderr)
    return rc


if __name__ == "__main__":
    sys.exit(main())
