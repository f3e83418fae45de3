"""VR teleoperation as a policy: PICO controllers -> action chunks the controller accepts.

The paper's mapping (and the official teleop's): the left stick gives the forward / lateral bins,
the right stick's x the yaw bin, each past a dead zone; X squats, Y stands; the triggers close the
Dex3 grasps; A saves and B discards the episode (marks written to ``marks_path``); each wrist's
target follows its controller's pose relative to the headset, in the headset's yaw-only frame,
while that hand's grip is held (the clutch: release, move, take again to re-centre; the target stays
where it was). The robot's wrists start from where they are.

Dead man: with no grip held, or without a fresh valid sample (the headset's timestamp must have
advanced since the previous chunk, and the headset and the clutched controllers' poses must be
non-zero, finite, unit), no chunk is sent (``PolicyUnavailable``): the controller holds once its
``chunk_timeout_ms`` (90 ms) passes without a chunk, so HOLD comes within 100 ms of the last chunk
made from a valid sample.

Chunks are plans toward the operator's targets, made from where the controller's own targets are:
the teleoperator replays the chunks it sent through the controller's chunk blender and integrator
(the C++ ``ChunkBlender`` and ``ActionIntegrator`` through the C ABI, with the controller's config),
so it knows the wrist targets and height the controller has at each observation. A new chunk's
first step is the step the controller executes then anyway (the blend gives a new chunk's first
step no weight), and the rest moves from there to the targets at bounded speed. When the targets do
not change, a new chunk is the old one's remainder, so blending them changes nothing, and the wrists
reach the operator's targets.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from scipy.spatial.transform import Rotation, Slerp

from egohumanoid import spec
from egohumanoid.capture.conventions import pose_row_to_matrix, yaw_only
from egohumanoid.capture.source import read_sample
from egohumanoid.geometry.so3 import inv_poses, make_poses, pose_deltas
from egohumanoid.paths import CONFIG_DIR
from egohumanoid.policy.base import Observation, PolicyUnavailable

STEP_S = spec.STEP_PERIOD_S
N = spec.CHUNK_LENGTH


@dataclass(frozen=True)
class TeleopMapping:
    dead_zone: float = 0.3  # stick deflection below this is no command (|axis| in [0, 1])
    clutch_above: float = 0.5  # grip value that holds the clutch
    grasp_above: float = 0.5  # trigger value that closes the hand
    squat_m: float = 0.15  # X lowers the pelvis this much below the stand height [m]
    wrist_scale: float = 1.0  # robot wrist motion per controller motion
    max_speed_m_s: float = 0.4  # wrist target speed toward the operator's target [m/s]
    max_turn_rad_s: float = 1.5  # wrist target rotation speed [rad/s]
    height_speed_m_s: float = 0.15  # squat / stand speed [m/s]


def _integrator_config(path):
    """The controller's integrator rules from its YAML (workspace clamp, height limits, bin velocities)."""
    from egohumanoid.native.actions import IntegratorConfig

    return IntegratorConfig.from_controller_yaml(path)


def _workspace() -> tuple[np.ndarray, np.ndarray]:
    """The controller's wrist target clamp (config/controller.yaml ``workspace``), (2, 3) each."""
    w = yaml.safe_load((CONFIG_DIR / "controller.yaml").read_text())["workspace"]
    lo = np.array([w["left_min_m"], w["right_min_m"]], float)
    hi = np.array([w["left_max_m"], w["right_max_m"]], float)
    return lo, hi


def _path(T0: np.ndarray, T1: np.ndarray, vmax: float, wmax: float, n_steps: int = N + 1) -> np.ndarray:
    """Poses from T0 to T1 at bounded speed, one per step, ending at T1 and holding: (n_steps, 4, 4)."""
    d = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
    a = float(np.linalg.norm(Rotation.from_matrix(T0[:3, :3].T @ T1[:3, :3]).as_rotvec()))
    n = max(1, math.ceil(max(d / (vmax * STEP_S), a / (wmax * STEP_S)) - 1e-9))
    u = np.clip(np.arange(n_steps) / n, 0.0, 1.0)
    p = (1 - u)[:, None] * T0[:3, 3] + u[:, None] * T1[:3, 3]
    R = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([T0[:3, :3], T1[:3, :3]])))(u).as_matrix()
    return make_poses(R, p)


class _ControllerReplica:
    """The controller's wrist targets and height offset, from the chunks it was sent: its chunk
    blender (config/controller.yaml's rules) and integrator, stepped at the action rate."""

    def __init__(self, wrists: np.ndarray, t_us: int, height_m: float | None = None):
        from egohumanoid.native.actions import Blender, BlenderConfig, Integrator

        cfg_path = CONFIG_DIR / "controller.yaml"
        self.blender = Blender(BlenderConfig.from_controller_yaml(cfg_path))
        self.integ = Integrator(_integrator_config(cfg_path))
        # the controller starts from the measured pelvis height (or its nominal one)
        self.h0 = (
            float(yaml.safe_load(cfg_path.read_text())["locomotion"]["base_height_m"]) if height_m is None else height_m
        )
        self.integ.reset(wrists[0], wrists[1], self.h0)
        self.wrists, self.height = wrists.copy(), self.h0
        self.t_us = int(t_us)  # the next step to execute
        self.seq = 0
        self.last_submit_us: int | None = None
        self.timeout_us = int(yaml.safe_load(cfg_path.read_text())["timeouts"]["chunk_timeout_ms"] * 1000)

    def advance(self, t_us: int) -> tuple[np.ndarray, float]:
        """Execute the steps before ``t_us``; -> the wrist targets (2, 4, 4) and base height [m] then."""
        step_us = int(round(STEP_S * 1e6))
        while self.t_us + step_us // 2 < t_us:
            a = self.blender.next_action(self.t_us)
            if a.available:
                o = self.integ.step(a.action)
                self.wrists = np.stack([o.left_wrist, o.right_wrist])
                self.height = o.height_m
            self.t_us += step_us
        return self.wrists, self.height

    def execute(self, t_us: int):
        """Execute the step at ``t_us`` (what the controller does when a chunk arrives: the blend
        gives the new chunk's first step no weight) -> (action, wrists after, height after), or None
        when no plan is running."""
        if self.t_us > t_us + int(round(STEP_S * 1e6)) // 2:
            return None
        a = self.blender.next_action(self.t_us)
        self.t_us += int(round(STEP_S * 1e6))
        if not a.available:
            return None
        o = self.integ.step(a.action)
        self.wrists = np.stack([o.left_wrist, o.right_wrist])
        self.height = o.height_m
        return a.action, self.wrists.copy(), self.height

    def hold(self, t_us: int) -> None:
        """No chunk at ``t_us``: the controller executes its plan until ``chunk_timeout_ms`` after the
        last chunk, then holds its targets; its plan stays (time-indexed), and a later chunk is blended
        with what is left of it."""
        if self.last_submit_us is not None:
            self.advance(min(t_us, self.last_submit_us + self.timeout_us))
            self.last_submit_us = None
        step_us = int(round(STEP_S * 1e6))
        while self.t_us + step_us // 2 < t_us:  # held: the plan's steps pass, the targets do not move
            self.blender.next_action(self.t_us)
            self.t_us += step_us

    def submit(self, chunk: np.ndarray, t_us: int) -> None:
        self.last_submit_us = int(t_us)
        self.seq += 1
        self.blender.submit(chunk, seq=self.seq, t_obs_us=t_us, t_now_us=t_us, step_period_s=STEP_S)


class TeleopPolicy:
    """``infer(obs)`` reads the capture source at the observation's time and returns a chunk."""

    uses_image = False  # the operator's preview is saved by the teleop command, not needed here

    def __init__(
        self, source, mapping: TeleopMapping = TeleopMapping(), marks_path: str | Path | None = None, clock=None
    ):
        self.source, self.m = source, mapping
        self.marks_path = Path(marks_path) if marks_path else None
        self._now_ns = 0
        self.clock = clock if clock is not None else (lambda: self._now_ns)
        self.name = "teleop"
        self._lo, self._hi = _workspace()
        self.log: list[dict] = []  # per infer: time, what was sent (for tests and the session summary)
        self.reset()

    def reset(self) -> None:
        self._opened = False
        self._ctl = None  # the controller's targets, replayed from the chunks sent (_ControllerReplica)
        self._target = None  # (2, 4, 4)
        self._height = 0.0  # the operator's height target below the stand height (X: -squat_m, Y: 0) [m]
        self._stand_z = None  # the pelvis height when the session started [m]
        self._anchor: list = [None, None]  # per hand at clutch: (controller-in-headset pose, wrist target)
        self._last_stamp = None
        self._buttons = {"A": False, "B": False, "X": False, "Y": False}

    # --- input ----------------------------------------------------------------------------------
    def _mark(self, kind: str, t_us: int) -> None:
        if self.marks_path is not None:
            with self.marks_path.open("a") as f:
                f.write(json.dumps({"t_us": int(t_us), "kind": kind}) + "\n")

    def _edges(self, buttons: dict, t_us: int) -> None:
        for b, on in buttons.items():
            if on and not self._buttons.get(b):
                if b == "X":
                    self._height = -self.m.squat_m
                elif b == "Y":
                    self._height = 0.0
                elif b == "A":
                    self._mark("save", t_us)
                elif b == "B":
                    self._mark("discard", t_us)
            self._buttons[b] = bool(on)

    def _stop(self, why: str, t_us: int):
        if self._ctl is not None:  # the controller holds its targets; a later chunk goes on from them
            self._ctl.hold(t_us)
        for k in range(2):
            self._anchor[k] = None
        self.log.append({"t_us": t_us, "sent": False, "why": why})
        raise PolicyUnavailable(f"teleop dead man: {why}")

    def infer(self, obs: Observation) -> np.ndarray:
        t_us = int(obs.timestamp_us)
        self._now_ns = t_us * 1000
        if not self._opened:
            self.source.init()
            self._opened = True
        s = read_sample(self.source, self.clock)
        self._edges(s.buttons, t_us)
        fresh = s.device_ns != 0 and s.device_ns != self._last_stamp
        self._last_stamp = s.device_ns
        clutch = s.grips > self.m.clutch_above
        if not fresh:
            self._stop("no fresh sample from the headset", t_us)
        if not clutch.any():
            self._stop("no grip held (clutch released)", t_us)
        try:
            H = yaw_only(pose_row_to_matrix(s.headset))
            C = [pose_row_to_matrix(s.controllers[k]) if clutch[k] else None for k in range(2)]
        except ValueError as e:
            self._stop(f"invalid pose ({e})", t_us)
        if obs.ee_poses_base is None:
            raise ValueError("teleop needs the observation's wrist poses (ee_poses_base)")
        if self._ctl is None:  # start from where the wrists are (the controller's targets in IDLE)
            h = None if obs.base_pos is None else float(obs.base_pos[2])
            self._ctl = _ControllerReplica(np.asarray(obs.ee_poses_base, float), t_us, h)
            self._target = self._ctl.wrists.copy()
            if self._stand_z is None:
                self._stand_z = self._ctl.h0
        now_T, now_h = self._ctl.advance(t_us)
        first = self._ctl.execute(t_us)  # the step the controller executes now, whatever this chunk says
        Hinv = inv_poses(H)
        for k in range(2):
            if C[k] is None:
                self._anchor[k] = None
                continue
            P = Hinv @ C[k]  # the controller in the headset's yaw frame: robot base axes
            if self._anchor[k] is None:
                self._anchor[k] = (P, self._target[k].copy())
            P0, W0 = self._anchor[k]
            T = np.eye(4)
            T[:3, :3] = P[:3, :3] @ P0[:3, :3].T @ W0[:3, :3]
            T[:3, 3] = np.clip(W0[:3, 3] + self.m.wrist_scale * (P[:3, 3] - P0[:3, 3]), self._lo[k], self._hi[k])
            self._target[k] = T
        m = self.m
        if first is not None:  # plan from the pose after it; the chunk's step 0 is that step
            _, T1, h1 = first
            plan = np.stack([_path(T1[k], self._target[k], m.max_speed_m_s, m.max_turn_rad_s, N) for k in range(2)], 1)
            plan = np.concatenate([now_T[None], plan])
        else:  # no plan running (the first chunk, or after a hold): this chunk's step 0 is executed
            h1 = now_h
            plan = np.stack([_path(now_T[k], self._target[k], m.max_speed_m_s, m.max_turn_rad_s) for k in range(2)], 1)
        goal_h = self._stand_z + self._height
        step_h = m.height_speed_m_s * STEP_S
        k_h = np.arange(N + (0 if first is not None else 1))
        plan_h = h1 + np.clip(goal_h - h1, -step_h * k_h, step_h * k_h)
        if first is not None:
            plan_h = np.concatenate([[now_h], plan_h])
        chunk = spec.empty_actions(N)
        for k, sl in enumerate(spec.WRISTS):
            chunk[:, sl] = pose_deltas(plan[:, k])
        ax = s.axes
        dz = self.m.dead_zone
        bins = (
            float(np.sign(ax[0, 1]) * (abs(ax[0, 1]) > dz)),  # left stick forward -> +vx
            float(-np.sign(ax[0, 0]) * (abs(ax[0, 0]) > dz)),  # left stick right -> -vy (y is left)
            float(-np.sign(ax[1, 0]) * (abs(ax[1, 0]) > dz)),  # right stick right -> turn right (-yaw)
        )
        chunk[:, spec.LOCOMOTION] = bins
        chunk[:, spec.GRIPPER] = (s.triggers > self.m.grasp_above).astype(np.float32)
        chunk[:, spec.DELTA_HEIGHT] = np.diff(plan_h)
        self._ctl.submit(chunk, t_us)
        self.log.append(
            {
                "t_us": t_us,
                "sent": True,
                "targets": self._target.copy(),
                "bins": bins,
                "grippers": chunk[0, spec.GRIPPER].tolist(),
                "clutch": clutch.tolist(),
            }
        )
        return chunk


#: Environment the ``python:egohumanoid.capture.teleop:from_env`` factory reads (the run's policy is
#: built by name, as every policy is): the capture source spec, the marks file, the preview image.
SOURCE_ENV = "EGOHUMANOID_CAPTURE_SOURCE"
MARKS_ENV = "EGOHUMANOID_CAPTURE_MARKS"
PREVIEW_ENV = "EGOHUMANOID_CAPTURE_PREVIEW"


class PreviewingTeleop(TeleopPolicy):
    """Saves the head camera's frame for the operator (``preview.png``, replaced once a second),
    where there is no display to show it on."""

    uses_image = True

    def __init__(self, *a, preview_path: str | Path, **kw):
        super().__init__(*a, **kw)
        self.preview_path = Path(preview_path)
        self._next_preview_us = 0

    def infer(self, obs: Observation) -> np.ndarray:
        if obs.image is not None and obs.timestamp_us >= self._next_preview_us:
            import cv2

            tmp = self.preview_path.with_name(self.preview_path.stem + ".partial.png")
            cv2.imwrite(str(tmp), np.ascontiguousarray(obs.image[..., ::-1]))
            tmp.replace(self.preview_path)
            self._next_preview_us = obs.timestamp_us + 1_000_000
        return super().infer(obs)


def from_env():
    """The policy ``egohumanoid teleop`` runs: source from ``EGOHUMANOID_CAPTURE_SOURCE`` (a ``sim:``
    source runs on the observations' clock, so a lock-step session is deterministic)."""
    import os

    from egohumanoid.capture.source import open_source

    spec_ = os.environ.get(SOURCE_ENV)
    if not spec_:
        raise ValueError(f"teleop policy: set {SOURCE_ENV} (xrt or sim:...)")
    preview = os.environ.get(PREVIEW_ENV)
    kw = {"marks_path": os.environ.get(MARKS_ENV) or None}
    pol = PreviewingTeleop(None, preview_path=preview, **kw) if preview else TeleopPolicy(None, **kw)
    pol.source = open_source(spec_, clock=pol.clock)
    return pol
