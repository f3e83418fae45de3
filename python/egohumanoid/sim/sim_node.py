"""``SimNode``: the fake G1 stepped as an LCM process (the CLI is sim/node.py).

It composes the parts: FakeRobot + HeadCamera (physics, rendering), SimLink (LCM), CommandInputs
(validation of the commands), Lockstep (the lock-step protocol, sim/lockstep.py), Pacer (real-time
pacing), bounded statistics and the bounded trajectory. Single-threaded.

Subscribes EGO_JOINT_CMD and EGO_LOCO_CMD (plus EGO_ACTION_CHUNK in lock-step, only to know when a
chunk has been sent), publishes EGO_ROBOT_STATE every physics step (500 Hz), EGO_CAMERA_RGB (and
EGO_CAMERA_DEPTH on request) at 20 Hz, and in lock-step EGO_SIM_CLOCK every step. Real time:
physics is paced to the wall clock (a lag over 50 ms re-syncs and is counted); timestamps are
CLOCK_REALTIME [us] (the controller's wall clock).

A monitor (``monitor=``, built by ``load_monitor("module:attr", robot, **kwargs)``; sim/ imports no
task code) is called on every camera frame right after the frame is rendered, before the step's
physics: ``on_frame() -> bool`` (True: the run is over, e.g. a task tracker saw the trial end); the
node then finishes that step and stops, and writes ``monitor.summary()`` under ``"monitor"`` in its
summary. The monitor sees the state the camera frame shows, at the same step a re-simulation from the
recorded commands sees it (tasks/referee.py), so a run that stopped early is still reproduced.
"""

from __future__ import annotations

import importlib
import logging
import os
import time
from collections import deque

import mujoco
import numpy as np

from egohumanoid.sim.camera import HeadCamera
from egohumanoid.sim.config import SimConfig
from egohumanoid.sim.fake_robot import FakeRobot
from egohumanoid.sim.inputs import CommandInputs
from egohumanoid.sim.link import SimLink
from egohumanoid.sim.lockstep import Lockstep
from egohumanoid.sim.pacing import Pacer
from egohumanoid.sim.scenes import get_scene
from egohumanoid.sim.trajectory import EVERY_N_STEPS, Trajectory
from egohumanoid.transport.clock import monotonic_us, wall_us
from egohumanoid.transport.messages import Rejections
from egohumanoid.transport.stats import RunningStats

log = logging.getLogger("egohumanoid.sim")

#: Per-frame (seq, capture, published) times [us] kept for the summary (real time only).
FRAME_PUBLISH_KEPT = 2000
REALTIME_RESYNC_S = 0.05


def load_monitor(spec: str, robot: FakeRobot, **kwargs):
    """``module:attr`` -> ``attr(robot, **kwargs)``; the object needs ``on_frame() -> bool`` and ``summary() -> dict``."""
    mod, sep, attr = spec.partition(":")
    if not sep or not mod or not attr:
        raise ValueError(f"--monitor wants MODULE:ATTR (e.g. egohumanoid.tasks.monitor:TaskMonitor), got {spec!r}")
    try:
        factory = getattr(importlib.import_module(mod), attr)
    except (ImportError, AttributeError) as e:
        raise ValueError(f"--monitor {spec}: {e}") from None
    mon = factory(robot, **kwargs)
    for m in ("on_frame", "summary"):
        if not callable(getattr(mon, m, None)):
            raise ValueError(f"--monitor {spec}: the object has no {m}() method")
    return mon


class SimNode:
    """Owns the FakeRobot, the camera and the LCM link. Single-threaded."""

    def __init__(
        self,
        cfg: SimConfig,
        scene: str,
        url: str,
        suffix: str,
        lockstep: bool,
        duration_s: float | None,
        await_chunk_every: int = 1,
        viewer: bool = False,
        lcm_commands: bool = True,
        monitor: str | None = None,
        monitor_args: dict | None = None,
        link: SimLink | None = None,
        render: bool = True,
    ):
        """``lcm_commands=False``: the robot's commands arrive through another face (robot/dds/node.py),
        which subscribes what it needs; EGO_JOINT_CMD and EGO_LOCO_CMD are then not the robot's input.
        ``monitor``: ``module:attr`` of a per-frame monitor (see the module docstring). ``link``: the
        link to use instead of an LCM one on ``url`` (the in-process run, deploy/inproc.py, records
        what the node publishes and replaces ``protocol`` too). ``render=False``: no head camera (no
        renderer is made, nothing is rendered or published on the camera channels), for a run whose
        policy reads no image (the in-process run decides, deploy/inproc.py); every camera frame's step
        is otherwise the same: the kinematics refresh, the frame count, the monitor's call."""
        self.cfg = cfg
        self.scene = get_scene(scene, cfg)
        self.robot = FakeRobot(self.scene, cfg)
        self.render = bool(render)
        self.camera = (
            HeadCamera(
                self.scene.model,
                cfg.model.head_camera,
                cfg.camera.width,
                cfg.camera.height,
                cfg.camera.depth,
                cfg.camera.slices,
            )
            if self.render
            else None
        )
        self.link = link if link is not None else SimLink(url, suffix)
        self.ch = self.link.ch
        #: frame seq -> whether its image is rendered (None: every frame). An in-process run whose log
        #: keeps no camera frames renders only the frames its policy reads (deploy/inproc.py).
        self.frame_needed = None
        self.lockstep = lockstep
        self.duration_s = duration_s
        self.rej = Rejections(log)
        self.dt_us = int(round(self.robot.dt * 1e6))
        self.cam_every = cfg.camera_every_n_steps
        self.stop_requested = False
        self.monitor = load_monitor(monitor, self.robot, **(monitor_args or {})) if monitor else None
        self.monitor_stop = False  # the monitor ended the run (after the current step)
        self.monitor_ms = RunningStats()
        self.physics_us = RunningStats()
        self.cpu_parts_s = {"physics": 0.0, "rendering": 0.0, "monitor": 0.0}  # process CPU time [s] (all threads)
        self.inputs = CommandInputs(self.robot, cfg, self.rej, self.now_us, lockstep)
        self.protocol = Lockstep(cfg.lockstep, self.link, self.inputs, await_chunk_every, lambda: self.stop_requested)
        self.pacer = Pacer(self.robot.dt, REALTIME_RESYNC_S)
        self.frame_seq = 0
        self.frame_publish: deque[tuple[int, int, int]] = deque(maxlen=FRAME_PUBLISH_KEPT)
        self.state_seq = 0
        self.render_ms = RunningStats()
        self.step_us = RunningStats()
        self.traj = Trajectory()
        if lcm_commands:
            self.link.subscribe("joint_command", self.inputs.on_joint)
            self.link.subscribe("locomotion_command", self.inputs.on_loco)
        if lockstep:
            self.link.subscribe("action_chunk", self.protocol.on_chunk)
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

    # ---- outputs -----------------------------------------------------------------------------
    def publish_state(self, ts: int) -> None:
        self.link.publish_state(ts, self.state_seq, self.robot.state())

    def publish_clock(self) -> None:
        self.link.publish_clock(self.sim_us(), self.robot.step_count)

    def capture(self, ts: int) -> list[tuple[str, bytes]]:
        """Render the head camera; return the encoded messages (published by the caller). Without a
        camera (``render=False``) only the kinematics refresh that precedes a render."""
        if self.camera is None or (self.frame_needed is not None and not self.frame_needed(self.frame_seq)):
            self.robot.forward_kinematics()
            return []
        t0, c0 = time.perf_counter(), time.process_time()
        self.robot.forward_kinematics()
        rgb, depth = self.camera.render(self.robot.data)
        self.render_ms.add((time.perf_counter() - t0) * 1e3)
        self.cpu_parts_s["rendering"] += time.process_time() - c0
        return self.link.encode_frames(ts, self.frame_seq, self.camera, rgb, depth)

    # ---- main loop ---------------------------------------------------------------------------
    def _record(self) -> None:
        if self.robot.step_count % EVERY_N_STEPS:
            return
        self.robot.forward_kinematics()
        left, right = self.robot.ee_poses_base()
        b = self.robot.base
        self.traj.add(
            np.concatenate(
                [
                    [self.robot.time_s],
                    b.pos,
                    [b.yaw],
                    left[:3, 3],
                    right[:3, 3],
                    [self.robot.grasp.closure[0], self.robot.grasp.closure[1]],
                ]
            )
        )

    def step(self) -> None:
        """One physics step with its messages (and, in lock-step, its waits)."""
        k = self.robot.step_count
        ts = self.now_us()
        t_step = time.perf_counter()
        if k % self.cfg.physics.state_every_n_steps == 0 or k % self.cam_every == 0:  # a frame has its state
            self.publish_state(ts)
            self.state_seq += 1
        frames: list[tuple[str, bytes]] = []
        if k % self.cam_every == 0:
            frames = self.capture(ts)
            self.protocol.frame_captured(k, self.frame_seq, ts)
            if not self.lockstep:  # handed to LCM at this time (the publish call sends the fragments)
                self.frame_publish.append((self.frame_seq, ts, self.now_us()))
            for ch, raw in frames:
                self.link.publish(ch, raw)
            self.frame_seq += 1
            if self.monitor is not None and not self.monitor_stop:
                t0, c0 = time.perf_counter(), time.process_time()
                self.monitor_stop = bool(self.monitor.on_frame())
                self.monitor_ms.add((time.perf_counter() - t0) * 1e3)
                self.cpu_parts_s["monitor"] += time.process_time() - c0
        if self.lockstep:
            self.protocol.wait_due_chunks(k, ts, frames, lambda: self.publish_state(ts))
            self.publish_clock()
            self.protocol.wait_commands(ts, lambda: (self.publish_state(ts), self.publish_clock()))
        else:
            self.link.drain(0.0)
        t_phys, c0 = time.perf_counter(), time.process_time()
        self.robot.step()
        self.physics_us.add((time.perf_counter() - t_phys) * 1e6)
        self.cpu_parts_s["physics"] += time.process_time() - c0
        self._record()
        self.step_us.add((time.perf_counter() - t_step) * 1e6)
        if self._viewer is not None and k % 16 == 0:
            if not self._viewer.is_running():
                self.stop_requested = True
            self._viewer.sync()

    def run(self) -> int:
        steps_total = None if self.duration_s is None else int(round(self.duration_s / self.robot.dt))
        wall0 = time.monotonic()
        self.cpu_at_start_s = time.process_time()
        self.pacer.start()
        log.info("sim running: scene=%s lockstep=%s duration=%s", self.scene.name, self.lockstep, self.duration_s)
        while (
            not self.stop_requested
            and not self.monitor_stop
            and (steps_total is None or self.robot.step_count < steps_total)
        ):
            self.step()
            if not self.lockstep:
                self.pacer.wait()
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

        delays = RunningStats(FRAME_PUBLISH_KEPT)
        for _, c, p in self.frame_publish:
            delays.add((p - c) / 1e3)
        sim_s = self.robot.time_s
        wall = getattr(self, "wall_s", float("nan"))
        ls = self.protocol
        return {
            "scene": self.scene.name,
            "lockstep": self.lockstep,
            "steps": self.robot.step_count,
            "sim_time_s": sim_s,
            "wall_time_s": wall,
            "real_time_factor": sim_s / wall if wall > 0 else None,
            "camera_frames": self.frame_seq,
            "camera": {
                "width": self.cfg.camera.width,
                "height": self.cfg.camera.height,
                "rendered": self.render,
                "rate_hz": self.cfg.camera.rate_hz,
                "depth": self.cfg.camera.depth,
            },
            "render_ms": self.render_ms.summary(),
            "step_us": self.step_us.summary(),
            "cpu_s": time.process_time(),  # this process's CPU seconds so far (all threads)
            "cpu_startup_s": getattr(self, "cpu_at_start_s", None),  # ... of which before the first step
            "physics_us": self.physics_us.summary(),
            "monitor_ms": self.monitor_ms.summary(),
            "cpu_parts_s": dict(self.cpu_parts_s),  # CPU seconds in physics steps, rendering, the monitor
            "frame_publish_delay_ms": delays.summary(),
            "frame_publish_us": [list(x) for x in self.frame_publish],
            "joint_commands": self.inputs.joint_cmds,
            "locomotion_commands": self.inputs.loco_cmds,
            "chunks_seen": ls.chunks_seen,
            "rejected": self.rej.as_dict(),
            "rejected_total": self.rej.total(),
            "last_error": self.rej.last_error,
            "lockstep_waits": ls.waits,
            "realtime_resyncs": self.pacer.resyncs,
            "trajectory_rows_dropped": self.traj.dropped,
            "final_base": {"pos": b.pos.tolist(), "yaw_rad": b.yaw, "quat_wxyz": b.quat.tolist()},
            "final_wrists_base": {"left": pose(left), "right": pose(right)},
            "initial_wrists_base": {"left": pose(self.initial_ee[0]), "right": pose(self.initial_ee[1])},
            "grasp_events": [{"t_s": t, "hand": h, "event": e, "object": o} for t, h, e, o in self.robot.grasp.events],
            "holding": {"left": self.robot.grasp.holding(0), "right": self.robot.grasp.holding(1)},
            "objects_world": {n: self.robot.data.xpos[b].tolist() for n, b in self.scene.objects.items()},
            "initial_objects_world": self.initial_objects,
            **(
                {"monitor": {**self.monitor.summary(), "stopped_run": self.monitor_stop}}
                if self.monitor is not None
                else {}
            ),
        }

    def trajectory(self) -> np.ndarray:
        """(N, 13) at 50 Hz: t, base x y z, yaw, left wrist xyz (base frame), right wrist xyz, closures."""
        return self.traj.array()

    def close(self) -> None:
        if self.camera is not None:
            self.camera.close()
        if self._viewer is not None:
            self._viewer.close()
