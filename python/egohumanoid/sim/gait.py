"""A procedural gait and squat for the fake's legs (looks and collides right; not a controller).

The pelvis is moved by the base follower; this module only poses the legs so the feet stay on the
floor: a planar two-link inverse kinematics per leg (hip pitch, knee, ankle pitch; hip roll, hip
yaw and ankle roll at zero) puts each ankle at its target in the pelvis' sagittal plane, with the
sole flat. While the base moves, the feet alternate: stance feet slide back under the pelvis at
the walking speed, swing feet move forward on a sine lift. Squatting lowers the pelvis, which
bends the knees. Link lengths are measured on the model.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from egohumanoid.sim.config import GaitConfig
from egohumanoid.sim.robot_model import JointMap


class _Leg:
    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, joints: JointMap, first: int):
        # SDK indices first..first+5: hip_pitch, hip_roll, hip_yaw, knee, ankle_pitch, ankle_roll
        self.idx = np.arange(first, first + 6)
        jid = joints.body_jnt[self.idx]
        h, k, a = (data.xanchor[jid[0]], data.xanchor[jid[3]], data.xanchor[jid[4]])
        root = data.xpos[model.jnt_bodyid[jid[0]]]  # unused position reference
        del root
        self.hip = np.array([h[0], h[2]])  # in the pelvis frame (pelvis at the origin) [m]
        knee = np.array([k[0], k[2]])
        ankle = np.array([a[0], a[2]])
        self.l1 = float(np.linalg.norm(knee - self.hip))
        self.l2 = float(np.linalg.norm(ankle - knee))
        self.a1_0 = math.atan2(knee[0] - self.hip[0], -(knee[1] - self.hip[1]))
        self.a2_0 = math.atan2(ankle[0] - knee[0], -(ankle[1] - knee[1]))
        self.ankle0 = ankle - self.hip  # ankle relative to the hip in the zero pose
        # sole: lowest point of the ankle-roll body's geoms, below the ankle-pitch joint
        foot_body = model.jnt_bodyid[jid[5]]
        low = math.inf
        for g in range(model.ngeom):
            if model.geom_bodyid[g] != foot_body:
                continue
            c, hs = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
            corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * hs + c
            z = data.geom_xpos[g][2] + (corners @ data.geom_xmat[g].reshape(3, 3).T)[:, 2]
            low = min(low, float(z.min()))
        self.ankle_above_sole = float(a[2] - low) if math.isfinite(low) else 0.05

    def solve(self, fx: float, fz: float) -> tuple[float, float, float]:
        """Ankle target (fx, fz) relative to the hip [m] -> hip pitch, knee, ankle pitch [rad]."""
        d = math.hypot(fx, fz)
        d = min(max(d, abs(self.l1 - self.l2) + 1e-4), 0.9995 * (self.l1 + self.l2))
        phi = math.atan2(fx, -fz)
        cos_alpha = (self.l1**2 + d**2 - self.l2**2) / (2 * self.l1 * d)
        a1 = phi + math.acos(max(-1.0, min(1.0, cos_alpha)))
        kx, kz = self.l1 * math.sin(a1), -self.l1 * math.cos(a1)
        fx2, fz2 = d * math.sin(phi), -d * math.cos(phi)
        a2 = math.atan2(fx2 - kx, -(fz2 - kz))
        hip = self.a1_0 - a1
        knee = self.a2_0 - a2 - hip
        return hip, knee, -(hip + knee)


class Gait:
    """Leg joint positions and velocities from the base motion. One thread."""

    def __init__(self, model: mujoco.MjModel, joints: JointMap, cfg: GaitConfig, root_body: int):
        data = mujoco.MjData(model)
        data.mocap_pos[model.body_mocapid[root_body]] = 0.0
        data.mocap_quat[model.body_mocapid[root_body]] = (1, 0, 0, 0)
        mujoco.mj_kinematics(model, data)
        self.cfg = cfg
        self.legs = (_Leg(model, data, joints, 0), _Leg(model, data, joints, 6))
        self.phase = 0.0  # [0, 1)
        self.weight = 0.0  # gait amplitude fade in [0, 1]
        self.q = np.zeros(12)
        self.dq = np.zeros(12)
        self._first = True

    def step(self, dt: float, v_base: np.ndarray, yaw_rate: float, pelvis_height: float) -> None:
        c = self.cfg
        speed = float(np.hypot(*v_base))
        moving = speed > c.speed_threshold_m_s or abs(yaw_rate) > c.yaw_threshold_rad_s
        self.weight += ((1.0 if moving else 0.0) - self.weight) * min(1.0, dt / max(c.blend_s, dt))
        if self.weight > 1e-3:
            self.phase = (self.phase + dt / c.step_period_s) % 1.0
        else:
            self.phase = 0.0
        stride = float(v_base[0]) * c.step_period_s / 2.0  # foot travel during one stance [m]
        q = np.zeros(12)
        for i, leg in enumerate(self.legs):
            p = (self.phase + 0.5 * i) % 1.0
            if p < 0.5:  # stance: slide back
                x = stride / 2 - stride * (p / 0.5)
                lift = 0.0
            else:  # swing: forward with a lift
                s = (p - 0.5) / 0.5
                x = -stride / 2 + stride * s
                lift = c.step_height_m * math.sin(math.pi * s)
            x *= self.weight
            lift *= self.weight
            hip_z = pelvis_height + leg.hip[1]
            fz = (leg.ankle_above_sole + lift) - hip_z
            hip, knee, ankle = leg.solve(leg.ankle0[0] + x, fz)
            q[6 * i + 0], q[6 * i + 3], q[6 * i + 4] = hip, knee, ankle
        self.dq = np.zeros(12) if self._first else (q - self.q) / dt
        self.q = q
        self._first = False
