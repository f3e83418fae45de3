"""A lock-step run in one process: the sim node, the C++ controller and the policy, no LCM.

``run_inproc(RunSpec-like arguments)`` makes the run directory a lock-step ``egohumanoid run`` makes
(``lcm.log``, ``sim_summary.json``, ``trajectory.npy``, ``client_summary.json``, ``report.json``), from
the same code:

- the sim is ``SimNode`` (sim/sim_node.py), its step unchanged: physics, camera, the monitor, the
  trajectory, the command checks (sim/inputs.py). Its LCM link is replaced by :class:`InprocLink`,
  which writes every message it would publish into ``lcm.log`` and hands the robot state to the
  controller, and its lock-step protocol by :class:`InprocLockstep`;
- the controller is the C++ ``ControlLoop`` + ``Controller`` on the simulator's clock through the C
  ABI (native/controller.py): per step it gets the state, then the chunk when one is due, then the
  clock tick, the order the controller process receives them in (sim/lockstep.py);
- the policy is called as the policy client calls it (deploy/policy_client.py ``observation`` and
  ``infer_chunk``): on every ``chunk_every_n_frames``-th frame, with the state stamped at the frame's
  time, once per frame; its chunk reaches the controller ``lockstep.policy_latency_steps`` steps
  after the frame (the deadline the protocol gives; with the default 0, the frame's own step);
- the commands reach the robot through ``CommandInputs``'s checks, as the messages LCM would carry.

Everything LCM carries is lossless here (doubles, the chunk's float32, the image bytes), so both paths
give the same commands, poses and stages (tests/integration/test_inproc_equivalence.py). The log is
written from the messages' own timestamps (sim time), so it is a function of the run's inputs.
What is not here: wall-clock pacing (lock-step only), DDS, the viewer, restarts of the policy.

Two savings for runs that need less (an evaluation trial, eval/trial.py): ``record`` = ``"no_camera"``
writes the log without the camera frames (the referee and the report read none of them), ``"none"``
writes no log at all (no message is then even built: the commands reach ``CommandInputs``'s checks as
the arrays the messages would carry); ``render=None`` renders the head camera only for a policy that
reads images (policy/base.py ``uses_image``). Neither changes the commands, poses or stages.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import time
from collections import deque
from pathlib import Path
from types import SimpleNamespace
from typing import NamedTuple

import numpy as np

from egohumanoid.deploy.policy_client import PalmPoses, infer_chunk, observation
from egohumanoid.paths import CONFIG_DIR
from egohumanoid.policy.base import PolicyUnavailable
from egohumanoid.transport import messages as msgs
from egohumanoid.transport.channels import Channels, message_type
from egohumanoid.transport.stats import RunningStats

log = logging.getLogger(__name__)

#: Camera frames kept for chunks not yet due (policy_latency_steps > 0).
FRAMES_KEPT = 64
#: What ``run_inproc`` writes into lcm.log: every message, every message but the camera frames, none.
RECORD_LEVELS = ("all", "no_camera", "none")


class _LogBus:
    """What SimLink publishes on: each message becomes an event of ``lcm.log`` stamped ``utime`` [us]."""

    def __init__(self, path: Path):
        import lcm

        self.log = lcm.EventLog(str(path), "w", overwrite=True)
        self.utime = 0
        self.messages = 0

    def publish(self, channel: str, data: bytes) -> None:
        self.log.write_event(self.utime, channel, data)
        self.messages += 1

    def close(self) -> None:
        self.log.close()


class _Pixels(NamedTuple):
    """A camera frame handed to the in-process client without a message: capture time [us], frame number, pixels."""

    ts: int
    seq: int
    pixels: np.ndarray


def _decoded(m) -> tuple[int, int, np.ndarray]:
    return int(m.timestamp_us), int(m.seq), msgs.image_array(m)


def _link_class():
    from egohumanoid.sim.link import SimLink

    class InprocLink(SimLink):
        """SimLink without LCM: publishing writes the log (``bus``; None: nothing is written, nor encoded);
        the robot state also goes to the controller, and each camera frame is kept (decoded as the client
        decodes it) with the state of its step. ``camera_in_log``: whether camera frames go into the log."""

        def __init__(self, suffix: str, bus: _LogBus | None, controller, camera_in_log: bool = True):
            self.T_clock = message_type("sim_clock")
            self.T_img = message_type("camera_rgb")
            self.ch = Channels(suffix)
            self.lc = bus
            self.camera_in_log = camera_in_log
            self._camera_channels = (self.ch.camera_rgb, self.ch.camera_depth)
            self._state_msg = None
            self._state = None  # the last state as the client would decode it (for the frames)
            self._sources = []
            self.controller = controller
            self.frames: dict[int, list] = {}  # capture time [us] -> [seq, image, state, depth]
            self._depth: dict[int, object] = {}
            self.states_rejected = 0

        def subscribe(self, key, handler) -> None:  # noqa: ARG002 - nothing arrives from outside
            pass

        def drain(self, timeout_s: float = 0.0) -> bool:  # noqa: ARG002
            return False

        def publish_state(self, ts: int, seq: int, s: dict) -> None:
            if self.lc is not None:
                self.lc.utime = ts
                super().publish_state(ts, seq, s)
            self._state = (int(ts), s)  # FakeRobot.state(): fresh arrays each step
            if not self.controller.push_state(ts, s):
                self.states_rejected += 1

        def publish_clock(self, ts: int, step: int) -> None:
            if self.lc is not None:
                super().publish_clock(ts, step)

        def frame_captured(self, ts: int, seq: int) -> None:
            """A camera frame at ``ts``: kept with the state of its step (its image, if rendered, follows)."""
            t, s = self._state
            # the fields of robot_state_t the observation reads, the values LCM carries (float64)
            state = SimpleNamespace(
                timestamp_us=t,
                q=s["q"].tolist(),
                hand_q=s["hand_q"].tolist(),
                base_pos=s["base_pos"].tolist(),
                base_quat=np.asarray(s["base_quat"], dtype=float).tolist(),
            )
            self.frames[int(ts)] = [int(seq), None, state, None]
            while len(self.frames) > FRAMES_KEPT:
                self.frames.pop(next(iter(self.frames)))

        def encode_frames(self, ts: int, seq: int, camera, rgb, depth) -> list:
            """As SimLink's when the frames go into the log; otherwise no message is encoded (~0.35 ms a
            224 x 224 frame): the pixels are handed over as the client would decode them (a read-only
            copy: uint8 RGB, float32 depth)."""
            if self.lc is not None and self.camera_in_log:
                return super().encode_frames(ts, seq, camera, rgb, depth)
            out = []
            for ch, img, dtype in ((self.ch.camera_rgb, rgb, np.uint8), (self.ch.camera_depth, depth, np.float32)):
                if img is None:
                    continue
                a = np.array(img, dtype=dtype, copy=True)  # the renderer reuses its buffer
                a.flags.writeable = False
                out.append((ch, _Pixels(int(ts), int(seq), a)))
            return out

        def publish(self, channel: str, raw) -> None:
            px = raw if isinstance(raw, _Pixels) else None
            if px is None and self.lc is not None and (self.camera_in_log or channel not in self._camera_channels):
                self.lc.publish(channel, raw)
            if channel == self.ch.camera_rgb:
                px = px or _Pixels(*_decoded(self.T_img.decode(raw)))
                fr = self.frames[px.ts]
                fr[1], fr[3] = px.pixels, self._depth.pop(px.seq, None)
            elif channel == self.ch.camera_depth:
                px = px or _Pixels(*_decoded(self.T_img.decode(raw)))
                self._depth = {px.seq: px.pixels}

    return InprocLink


class InprocLockstep:
    """The lock-step protocol's steps 2 and 4 (sim/lockstep.py) with the policy and the controller
    called in place of waiting for them; the interface of ``Lockstep`` that ``SimNode`` uses."""

    def __init__(
        self,
        cfg,
        link,
        inputs,
        controller,
        policy,
        every: int,
        prompt: str | None = None,
        status_period_us: int = 20000,
    ):
        self.cfg, self.link, self.inputs, self.controller, self.policy = cfg, link, inputs, controller, policy
        self.await_every = max(1, int(every))
        self.prompt = prompt
        self.kin = PalmPoses()
        self.pending: deque[tuple[int, int]] = deque()  # (due step, obs timestamp)
        self.chunks_seen = 0
        self.unavailable = 0
        self.inference_ms = RunningStats()
        self.waits = {
            "command_timeouts": 0,
            "chunk_timeouts": 0,
            "command_wait_s": 0.0,
            "chunk_wait_s": 0.0,
            "retries": 0,
        }
        self.T_jc, self.T_lc = message_type("joint_command"), message_type("locomotion_command")
        self.T_status = message_type("controller_status")
        self._jc, self._lc = self.T_jc(), self.T_lc()
        self.status_period_us = int(status_period_us)
        self._t_status = None
        self.cpu_parts_s = {"controller": 0.0, "policy": 0.0}

    def on_chunk(self, channel: str, data: bytes) -> None:  # noqa: ARG002 - chunks come from infer here
        pass

    def frame_captured(self, step: int, seq: int, ts: int) -> None:
        self.link.frame_captured(ts, seq)
        if seq % self.await_every == 0:
            self.pending.append((step + self.cfg.policy_latency_steps, ts))

    def wait_due_chunks(self, step: int, ts: int, frames, resend_state=None) -> None:  # noqa: ARG002
        while self.pending and self.pending[0][0] <= step:
            _, obs_ts = self.pending.popleft()
            self._answer(obs_ts)

    def _answer(self, obs_ts: int) -> None:
        seq, img, state, depth = self.link.frames[obs_ts]
        obs = observation(obs_ts, seq, img, state, self.kin, depth, self.prompt)
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            chunk = infer_chunk(self.policy, obs)
        except PolicyUnavailable as e:  # as the client: no chunk for this frame, the controller holds
            self.unavailable += 1
            log.warning("frame %d: no chunk (#%d): %s", seq, self.unavailable, e)
            return
        finally:
            self.cpu_parts_s["policy"] += time.process_time() - c0
        ms = (time.perf_counter() - t0) * 1e3
        self.inference_ms.add(ms)
        m = msgs.chunk_message(chunk, seq, obs_ts, obs_ts, policy=self.policy.name, inference_ms=ms)
        if self.link.lc is not None:
            self.link.lc.publish(self.link.ch.action_chunk, m.encode())
        self.controller.push_chunk(m.seq, m.obs_timestamp_us, m.publish_timestamp_us, chunk, m.step_period_s)
        self.chunks_seen += 1

    def wait_commands(self, ts: int, resend=None) -> None:  # noqa: ARG002
        c0 = time.process_time()
        out = self.controller.step(ts)
        recording = self.link.lc is not None
        if recording and (self._t_status is None or ts >= self._t_status):  # the status is only logged
            self._publish_status(ts)
            self._t_status = ts + self.status_period_us
        self.cpu_parts_s["controller"] += time.process_time() - c0
        if out is None:  # the LCM sim would wait for it in vain and step on with the last command
            self.waits["command_timeouts"] += 1
            return
        joint, loco = out
        ch = self.link.ch
        if not recording:  # the same checks and application, from the values the messages would carry
            self.inputs.accept_loco_values(
                ch.locomotion_command,
                loco["timestamp_us"],
                loco["vx"],
                loco["vy"],
                loco["yaw_rate"],
                loco["base_height"],
            )
            self.inputs.accept_joint_arrays(ch.joint_command, joint["timestamp_us"], joint)
            return
        lm, jm = self._lc, self._jc
        lm.timestamp_us, lm.seq = loco["timestamp_us"], loco["seq"]
        lm.vx, lm.vy, lm.yaw_rate, lm.base_height = loco["vx"], loco["vy"], loco["yaw_rate"], loco["base_height"]
        jm.timestamp_us, jm.seq = joint["timestamp_us"], joint["seq"]
        for f in ("q", "dq", "kp", "kd", "hand_q", "hand_kp", "hand_kd"):
            setattr(jm, f, joint[f].tolist())
        # locomotion first, as the controller's publisher sends them; each recorded, then taken as the
        # sim takes it from LCM (the message itself: decoding what was just encoded gives it back)
        for channel, m, accept in (
            (ch.locomotion_command, lm, self.inputs.accept_loco),
            (ch.joint_command, jm, self.inputs.accept_joint),
        ):
            self.link.lc.publish(channel, m.encode())
            accept(channel, m)

    def _publish_status(self, ts: int) -> None:
        s = self.controller.status(ts)
        m = self.T_status()
        for f in m.__slots__:  # every field the controller process fills from the same status
            if f in s:
                setattr(m, f, s[f])
        m.chunk_pickup_p50_us = m.chunk_pickup_p99_us = -1.0
        self.link.lc.publish(self.link.ch.controller_status, m.encode())

    def client_summary(self) -> dict:
        return {
            "policy": self.policy.name,
            "prompt": self.prompt,
            "frames": self.chunks_seen + self.unavailable,
            "chunks": self.chunks_seen,
            "policy_unavailable": self.unavailable,
            "frames_awaiting_state": 0,
            "inference_ms": self.inference_ms.summary(),
            "inference_cpu_s": self.cpu_parts_s["policy"],
            "image_latency_ms": RunningStats().summary(),
            "rejected": {},
            "rejected_total": 0,
            "last_error": "",
            "in_process": True,
        }

    def close(self) -> None:
        self.kin.close()


@contextlib.contextmanager
def _environ(extra: dict):
    """os.environ with ``extra`` set for the duration (the policy factories read their scene and tier there)."""
    old = {k: os.environ.get(k) for k in extra}
    os.environ.update({k: str(v) for k, v in extra.items()})
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def run_inproc(
    run_dir: Path,
    scene: str,
    policy: str,
    duration_s: float,
    *,
    env: dict | None = None,
    monitor: str | None = None,
    monitor_args: list[str] | None = None,
    sim_overrides: list[str] | None = None,
    controller_config: Path = CONFIG_DIR / "controller.yaml",
    chunk_every_n_frames: int | None = None,
    prompt: str | None = None,
    suffix: str = "",
    record: str = "all",
    render: bool | None = True,
) -> dict:
    """One lock-step run in this process, recorded to ``run_dir`` as ``egohumanoid run --lockstep --record``
    records it; returns its report (report.json). ``env``: environment the policy is built in (e.g. the
    teleoperator's scene and tier). ``record``: what lcm.log holds (``RECORD_LEVELS``: all, no_camera, or
    none: no lcm.log). ``render``: render the head camera (None: if the policy reads images)."""
    if record not in RECORD_LEVELS:
        raise ValueError(f"record must be one of {', '.join(RECORD_LEVELS)}, got {record!r}")
    os.environ.setdefault("MUJOCO_GL", "egl")
    from egohumanoid.deploy.launcher import absolute_policy_spec
    from egohumanoid.deploy.report import build_report
    from egohumanoid.deploy.settings import paired_controller_config
    from egohumanoid.native.controller import LockstepController
    from egohumanoid.policy.base import uses_image
    from egohumanoid.policy.registry import make_policy
    from egohumanoid.sim.config import load_sim_config
    from egohumanoid.sim.node import monitor_kwargs
    from egohumanoid.sim.sim_node import SimNode

    run_dir = Path(run_dir).resolve()
    run_dir.mkdir(parents=True, exist_ok=True)
    t0, cpu0 = time.monotonic(), time.process_time()
    policy = absolute_policy_spec(policy)
    every, controller_config, note = paired_controller_config(policy, chunk_every_n_frames, controller_config, run_dir)
    if note:
        log.info("%s", note)
    with _environ(env or {}):
        pol = make_policy(policy)
    if render is None:
        render = uses_image(pol)
    cfg = load_sim_config(None, list(sim_overrides or []))
    bus = _LogBus(run_dir / "lcm.log") if record != "none" else None
    ctl = LockstepController(controller_config)
    link = _link_class()(suffix, bus, ctl, camera_in_log=record == "all")
    node = SimNode(
        cfg,
        scene,
        "",
        suffix,
        True,
        duration_s,
        every,
        link=link,
        monitor=monitor,
        monitor_args=monitor_kwargs(monitor_args or []),
        render=render,
    )
    proto = InprocLockstep(cfg.lockstep, link, node.inputs, ctl, pol, every, prompt)
    node.protocol = proto
    if record != "all":  # no frame goes into the log: render only those the policy reads
        node.frame_needed = lambda seq: seq % every == 0
    try:
        node.run()
    finally:
        summ = node.summary()
        summ["cpu_parts_s"].update(proto.cpu_parts_s)
        summ["in_process"] = True
        (run_dir / "sim_summary.json").write_text(json.dumps(summ, indent=2))
        import numpy as np

        np.save(run_dir / "trajectory.npy", node.trajectory())
        (run_dir / "client_summary.json").write_text(json.dumps(proto.client_summary(), indent=2))
        node.close()
        proto.close()
        if bus is not None:
            bus.close()
        ctl.close()
        if callable(getattr(pol, "close", None)):  # e.g. a remote policy's connection (a worker goes on)
            pol.close()
    meta = {
        "scene": scene,
        "policy": policy,
        "prompt": prompt,
        "duration_s": duration_s,
        "lockstep": True,
        "lcm_url": None,
        "channel_suffix": suffix,
        "run_dir": str(run_dir),
        "netns": False,
        "robot": "sim",
        "path": "inproc",
        "record": record,
        "rendered": bool(render),
        "exit_codes": {},
        "wall_time_s": time.monotonic() - t0,
        "cpu_s": time.process_time() - cpu0,
    }
    report = build_report(run_dir, suffix, meta)
    (run_dir / "report.json").write_text(json.dumps(report, indent=2))
    return report
