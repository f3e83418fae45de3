"""The human's motion over time: a timeline of the base (pelvis x, y, heading, squat), the torso
lean, both end-effector poses in the base frame and the finger curls, built from simple motions
(hold, minimum-jerk moves, straight walks with speed ramps, turns in place), plus the gait laid on
top while the body moves: pelvis bob at the step frequency (about 2 Hz), lateral sway and heading
sway at the stride frequency, feet stepping.

    tl = Timeline(start_state, rate_hz=500)
    tl.hold(0.5).walk_to((2.0, 0.1), speed=0.2).turn_to(0.0).move(1.5, squat=0.2, right_pos=(0.4, -0.2, 0.0))
    motion = tl.build(GaitConfig(), shape, rng)
    posture = motion.posture(times)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from egohumanoid.demos.human_body import BodyShape, Posture
from egohumanoid.geometry.so3 import make_poses, rot_z

#: The timeline's channels (one column each).
CHANNELS = (
    "x",
    "y",
    "yaw",
    "squat",
    "lean",
    "lx",
    "ly",
    "lz",
    "lrx",
    "lry",
    "lrz",
    "rx",
    "ry",
    "rz",
    "rrx",
    "rry",
    "rrz",
    "lcurl",
    "rcurl",
    "gaze",
)
COL = {c: i for i, c in enumerate(CHANNELS)}
_GROUPS = {
    "left_pos": ("lx", "ly", "lz"),
    "left_rot": ("lrx", "lry", "lrz"),
    "right_pos": ("rx", "ry", "rz"),
    "right_rot": ("rrx", "rry", "rrz"),
}


@dataclass(frozen=True)
class GaitConfig:
    step_hz: float = 1.9  # steps per second (two per stride); adults walk at 1.8-2.0 Hz
    bob_m: float = 0.012  # pelvis/head vertical bob amplitude at the step frequency [m]
    sway_lateral_m: float = 0.015  # pelvis lateral sway amplitude at the stride frequency [m]
    sway_yaw_rad: float = 0.04  # heading sway amplitude at the stride frequency [rad]
    step_m_per_m_s: float = 0.26  # step length per unit speed (slow walking: short steps) [s]
    nominal_speed_m_s: float = 0.2  # speed at which the sway reaches its full amplitude [m/s]


def min_jerk(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10 - 15 * u + 6 * u**2)


class Timeline:
    """A sampled timeline (``rate_hz``) of the channels; every method appends and returns self."""

    def __init__(self, start: dict, rate_hz: float = 500.0):
        missing = [c for c in CHANNELS if c not in start]
        if missing:
            raise ValueError(f"the start state lacks channels {missing}")
        self.dt = 1.0 / rate_hz
        self.rows = [np.array([float(start[c]) for c in CHANNELS])]
        self.marks: dict[str, float] = {}

    @property
    def t(self) -> float:
        return (len(self.rows) - 1) * self.dt

    @property
    def now(self) -> dict:
        return dict(zip(CHANNELS, self.rows[-1]))

    def mark(self, name: str) -> Timeline:
        self.marks[name] = self.t
        return self

    def _append(self, block: np.ndarray) -> Timeline:
        self.rows.extend(block)
        return self

    def hold(self, seconds: float) -> Timeline:
        n = max(int(round(seconds / self.dt)), 1)
        return self._append(np.repeat(self.rows[-1][None], n, axis=0))

    def move(self, seconds: float, **targets) -> Timeline:
        """Minimum-jerk move of the named channels (or groups: left_pos, right_rot, ...) to targets."""
        goal = self.rows[-1].copy()
        for k, v in targets.items():
            names = _GROUPS.get(k, (k,))
            vals = np.atleast_1d(np.asarray(v, float))
            if names[0] not in COL or len(vals) != len(names):
                raise ValueError(f"unknown channel or wrong size: {k}={v}")
            for nm, val in zip(names, vals):
                goal[COL[nm]] = val
        n = max(int(round(seconds / self.dt)), 1)
        s = min_jerk(np.arange(1, n + 1) / n)[:, None]
        return self._append(self.rows[-1] + s * (goal - self.rows[-1]))

    def turn_to(self, yaw: float, rate_rad_s: float = 0.3, ramp_s: float = 0.3) -> Timeline:
        """Turn in place to ``yaw`` at about ``rate_rad_s`` (trapezoidal rate)."""
        y0 = self.rows[-1][COL["yaw"]]
        d = (yaw - y0 + math.pi) % (2 * math.pi) - math.pi
        return self._profile({"yaw": d}, abs(d), rate_rad_s, ramp_s)

    def walk_to(self, xy, speed_m_s: float = 0.2, ramp_s: float = 0.3) -> Timeline:
        """Walk in a straight line to ``xy`` at about ``speed_m_s`` (the heading is not changed: a
        walk that does not point along the heading is a side step or a diagonal walk)."""
        x0, y0 = self.rows[-1][COL["x"]], self.rows[-1][COL["y"]]
        dx, dy = float(xy[0]) - x0, float(xy[1]) - y0
        return self._profile({"x": dx, "y": dy}, math.hypot(dx, dy), speed_m_s, ramp_s)

    def _profile(self, deltas: dict, dist: float, speed: float, ramp: float) -> Timeline:
        if dist < 1e-6:
            return self
        cruise = max(dist / speed - ramp, 0.0)  # area of a trapezoid with ramps of `ramp`
        total = cruise + 2 * ramp if cruise > 0 else 2 * math.sqrt(dist * ramp / speed)
        n = max(int(round(total / self.dt)), 2)
        t = np.arange(1, n + 1) * self.dt
        r = min(ramp, total / 2)
        v = np.minimum(np.minimum(t / r, (total - t + self.dt) / r), 1.0)
        frac = np.cumsum(np.clip(v, 0, None))
        frac /= frac[-1]
        block = np.repeat(self.rows[-1][None], n, axis=0)
        for k, dv in deltas.items():
            block[:, COL[k]] += frac * dv
        return self._append(block)

    def build(self, gait: GaitConfig, shape: BodyShape, rng: np.random.Generator) -> Motion:
        return Motion(np.array(self.rows), self.dt, gait, shape, dict(self.marks), float(rng.uniform(0, 2 * np.pi)))


@dataclass
class Motion:
    """The timeline with the gait on top; ``posture(t)`` at any times in [0, duration]."""

    rows: np.ndarray  # (M, channels) at dt
    dt: float
    gait: GaitConfig
    shape: BodyShape
    marks: dict = field(default_factory=dict)
    phase0: float = 0.0

    def __post_init__(self):
        r, dt = self.rows, self.dt
        vx = np.gradient(r[:, COL["x"]], dt)
        vy = np.gradient(r[:, COL["y"]], dt)
        wz = np.gradient(r[:, COL["yaw"]], dt)
        speed = np.hypot(vx, vy)
        g = self.gait
        self.moving = np.clip(speed / g.nominal_speed_m_s + np.abs(wz) / 0.3, 0.0, 1.0)
        # the gait phase advances only while moving (steps), one stride = two steps
        self.phase = self.phase0 + np.cumsum(self.moving) * dt * math.pi * g.step_hz
        self.speed = speed

    @property
    def duration_s(self) -> float:
        return (len(self.rows) - 1) * self.dt

    def channels(self, t: np.ndarray) -> dict:
        t = np.asarray(t, float)
        grid = np.arange(len(self.rows)) * self.dt
        out = {c: np.interp(t, grid, self.rows[:, i]) for i, c in enumerate(CHANNELS)}
        out["moving"] = np.interp(t, grid, self.moving)
        out["phase"] = np.interp(t, grid, self.phase)
        out["speed"] = np.interp(t, grid, self.speed)
        return out

    def base(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The sway-free base frame: pelvis (N, 3) at standing height minus squat, heading (N,)."""
        c = self.channels(t)
        pel = np.stack([c["x"], c["y"], self.shape.pelvis_z - c["squat"]], axis=1)
        return pel, c["yaw"]

    def ee_in_base(self, t: np.ndarray) -> np.ndarray:
        """(N, 2, 4, 4) the planned palm poses in the sway-free base frame."""
        c = self.channels(t)
        out = []
        for pre in ("l", "r"):
            p = np.stack([c[f"{pre}x"], c[f"{pre}y"], c[f"{pre}z"]], axis=1)
            rv = np.stack([c[f"{pre}rx"], c[f"{pre}ry"], c[f"{pre}rz"]], axis=1)
            out.append(make_poses(Rotation.from_rotvec(rv).as_matrix(), p))
        return np.stack(out, axis=1)

    def posture(self, t: np.ndarray) -> Posture:
        t = np.atleast_1d(np.asarray(t, float))
        c = self.channels(t)
        g, sh = self.gait, self.shape
        m, ph = c["moving"], c["phase"]
        base_pel, yaw = self.base(t)
        R = rot_z(yaw)
        lat = g.sway_lateral_m * m * np.sin(ph)
        bob = g.bob_m * m * np.cos(2 * ph)
        pel = base_pel + lat[:, None] * R[:, :, 1] + bob[:, None] * np.array([0, 0, 1.0])
        heading = yaw + g.sway_yaw_rad * m * np.sin(ph)
        T_base = make_poses(R, base_pel)
        ee = np.einsum("nij,nkjl->nkil", T_base, self.ee_in_base(t))
        # feet: under the hips, stepping forward and back with the stride while walking
        step = g.step_m_per_m_s * c["speed"]
        feet = np.zeros((len(t), 2, 3))
        for k, sgn in enumerate((1.0, -1.0)):
            swing = 0.5 * step * np.sin(ph + (0 if k == 0 else np.pi))
            lift = 0.04 * m * np.maximum(np.sin(ph + (0 if k == 0 else np.pi) + np.pi / 2), 0)
            feet[:, k] = (
                base_pel * [1, 1, 0]
                + sgn * sh.hip_half * R[:, :, 1]
                + swing[:, None] * R[:, :, 0]
                + (sh.ankle_z + lift)[:, None] * np.array([0, 0, 1.0])
            )
        return Posture(
            pelvis=pel,
            heading=heading,
            lean=c["lean"],
            ee_world=ee,
            curl=np.stack([c["lcurl"], c["rcurl"]], axis=1),
            feet=feet,
        )

    def head_camera(
        self, t: np.ndarray, body: np.ndarray, heading: np.ndarray, lean: np.ndarray, pitch_down_rad: float
    ) -> np.ndarray:
        """(N, 4, 4) head-camera poses (OpenCV axes) at the eyes, looking along the heading, pitched
        down by the camera's mount pitch, half the torso lean (the head follows the torso) and the
        gaze (the head tilts down to look at the hands while manipulating)."""
        from egohumanoid.align.view import camera as cam
        from egohumanoid.demos.human_body import EYE_FORWARD
        from egohumanoid.formats.human_hdf5 import BODY

        gaze = self.channels(t)["gaze"]
        out = np.zeros((len(t), 4, 4))
        for i in range(len(t)):
            R = cam.look_rotation(float(heading[i]), pitch_down_rad + 0.5 * float(lean[i]) + float(gaze[i]))
            eye = (
                body[i, BODY["head"]]
                + EYE_FORWARD * self.shape.height_m * np.array([math.cos(heading[i]), math.sin(heading[i]), 0.0])
                + [0.0, 0.0, self.shape.eye_z - self.shape.head_z]
            )
            out[i] = cam.pose(R, eye)
        return out
