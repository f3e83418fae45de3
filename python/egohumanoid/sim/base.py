"""The floating-base follower: the fake's stand-in for the robot's learned whole-body controller.

On the real G1 a learned locomotion policy turns (vx, vy, yaw rate, base height) into leg torques.
Here the pelvis pose is integrated kinematically: each commanded quantity is clamped to its limit
and followed with a first-order lag (time constant ``lag_s``) under an acceleration bound; the
pelvis stays upright (roll = pitch = 0).
"""

from __future__ import annotations

import math

import numpy as np

from egohumanoid.sim.config import BaseConfig


def _clip(x: float, lo: float, hi: float) -> float:
    """``np.clip`` of one float (the same value, without numpy's per-call cost on scalars)."""
    return lo if x < lo else hi if x > hi else x


class BaseFollower:
    """Integrates the pelvis pose in the world from velocity and height commands. One thread."""

    def __init__(self, cfg: BaseConfig, height_m: float, x: float = 0.0, y: float = 0.0, yaw: float = 0.0):
        self.cfg = cfg
        self.pos = np.array([x, y, height_m], dtype=float)  # world [m]
        self.yaw = float(yaw)  # [rad]
        self.v_base = np.zeros(2)  # lagged (vx, vy) in the base frame [m/s]
        self.yaw_rate = 0.0  # [rad/s]
        self.z_rate = 0.0  # [m/s]
        self.target = np.array([0.0, 0.0, 0.0, height_m])  # vx, vy, yaw rate, height
        self._quat_yaw, self._quat = None, None

    def command(self, vx: float, vy: float, yaw_rate: float, height_m: float) -> None:
        """Set the target (values are clamped to the configured limits)."""
        c = self.cfg
        self.target = np.array(
            [
                _clip(float(vx), -c.vx_max_m_s, c.vx_max_m_s),
                _clip(float(vy), -c.vy_max_m_s, c.vy_max_m_s),
                _clip(float(yaw_rate), -c.yaw_rate_max_rad_s, c.yaw_rate_max_rad_s),
                _clip(float(height_m), c.min_height_m, c.max_height_m),
            ]
        )

    def step(self, dt: float) -> None:
        c = self.cfg
        a = dt / max(c.lag_s, dt)
        dv = np.minimum(np.maximum((self.target[:2] - self.v_base) * a, -c.accel_max_m_s2 * dt), c.accel_max_m_s2 * dt)
        self.v_base = self.v_base + dv
        dw = _clip(float(self.target[2] - self.yaw_rate) * a, -c.yaw_accel_max_rad_s2 * dt, c.yaw_accel_max_rad_s2 * dt)
        self.yaw_rate += float(dw)
        ah = dt / max(c.height_lag_s, dt)
        dz = _clip(float(self.target[3] - self.pos[2]) * ah, -c.height_rate_max_m_s * dt, c.height_rate_max_m_s * dt)
        self.z_rate = float(dz) / dt
        self.pos[2] += float(dz)
        cy, sy = math.cos(self.yaw), math.sin(self.yaw)
        self.pos[0] += (cy * self.v_base[0] - sy * self.v_base[1]) * dt
        self.pos[1] += (sy * self.v_base[0] + cy * self.v_base[1]) * dt
        self.yaw = (self.yaw + self.yaw_rate * dt + math.pi) % (2 * math.pi) - math.pi

    @property
    def quat(self) -> np.ndarray:
        """Pelvis orientation in the world, w x y z (a new array)."""
        if self._quat_yaw != self.yaw:  # computed once per yaw (read several times per step)
            self._quat = np.array([math.cos(self.yaw / 2), 0.0, 0.0, math.sin(self.yaw / 2)])
            self._quat_yaw = self.yaw
        return self._quat.copy()

    @property
    def lin_vel_world(self) -> np.ndarray:
        cy, sy = math.cos(self.yaw), math.sin(self.yaw)
        return np.array(
            [cy * self.v_base[0] - sy * self.v_base[1], sy * self.v_base[0] + cy * self.v_base[1], self.z_rate]
        )

    @property
    def ang_vel_base(self) -> np.ndarray:
        """Angular velocity in the pelvis frame [rad/s]."""
        return np.array([0.0, 0.0, self.yaw_rate])
