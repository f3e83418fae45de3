"""The fake G1: MuJoCo physics of the waist, arms and hands under PD control, a kinematic floating
base that follows velocity/height commands (the stand-in for the robot's learned whole-body
controller), procedurally posed legs, grasp-by-attachment and the head camera.

``FakeRobot`` is plain physics with no I/O; ``egohumanoid.sim.node`` connects it to LCM.
Joint order is the SDK order (sim/robot_model.py).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from egohumanoid.sim.base import BaseFollower
from egohumanoid.sim.config import SimConfig
from egohumanoid.sim.gait import Gait
from egohumanoid.sim.grasp import Grasp
from egohumanoid.sim.handle import HandleCoupling
from egohumanoid.sim.robot_model import ARM_IDX, HAND_CURL, LEG_IDX, NUM_BODY, NUM_HAND, WAIST_IDX
from egohumanoid.sim.scenes import Scene
from egohumanoid.sim.two_hand import two_hand_boxes


def _pose_matrix(pos: np.ndarray, mat: np.ndarray) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = mat.reshape(3, 3)
    t[:3, 3] = pos
    return t


class FakeRobot:
    """One simulated G1 in a scene. Not thread-safe: call from one thread."""

    def __init__(self, scene: Scene, cfg: SimConfig):
        self.scene, self.cfg = scene, cfg
        self.model = scene.model
        self.data = mujoco.MjData(self.model)
        self.j = scene.joints
        self.dt = float(self.model.opt.timestep)
        self.step_count = 0
        self._upper = np.concatenate([WAIST_IDX, ARM_IDX])
        self._upper_dof = self.j.body_dof[self._upper]
        self._upper_qpos = self.j.body_qpos[self._upper]
        self._leg_qpos = self.j.body_qpos[LEG_IDX]
        self._leg_dof = self.j.body_dof[LEG_IDX]
        # commands (start: hold the standing pose with the model's default gains)
        self.q_cmd = scene.standing_q.copy()
        self.dq_cmd = np.zeros(NUM_BODY)
        self.kp = scene.default_kp.copy()
        self.kd = scene.default_kd.copy()
        self.hand_q_cmd = scene.standing_hand_q.copy()
        self.hand_kp = scene.default_hand_kp.copy()
        self.hand_kd = scene.default_hand_kd.copy()
        self.tau = np.zeros(NUM_BODY)
        self.hand_tau = np.zeros(NUM_HAND)
        self._body_force_lo, self._hand_force_lo = -self.j.body_force, -self.j.hand_force
        self.base = BaseFollower(cfg.base, scene.standing_height_m)
        self.gait = Gait(self.model, self.j, cfg.gait, scene.root_body)
        sites = []
        for name in (cfg.model.left_ee_site, cfg.model.right_ee_site):
            sid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, name)
            if sid < 0:
                raise ValueError(f"the robot model has no site '{name}' (model.*_ee_site in config/sim.yaml)")
            sites.append(sid)
        self.ee_sites = (sites[0], sites[1])
        # a handle (the cart's) is held by a constraint (sim/handle.py), never attached by the grasp
        self.handle = HandleCoupling.from_scene(self.model, scene.meta, self.ee_sites, cfg.grasp, cfg.handle)
        attachable = {n: b for n, b in scene.objects.items() if self.handle is None or b != self.handle.body}
        self.grasp = Grasp(self.model, self.j, cfg.grasp, self.ee_sites, attachable, two_hand_boxes(scene.meta))
        # initial state: standing pose, legs from the gait at the standing height
        self.data.qpos[self.j.body_qpos] = scene.standing_q
        self.data.qpos[self.j.hand_qpos] = scene.standing_hand_q
        self.gait.step(self.dt, np.zeros(2), 0.0, self.base.pos[2])
        self._write_base_and_legs()
        mujoco.mj_forward(self.model, self.data)
        self._hold_at_start(scene.held_at_start)

    def _hold_at_start(self, held: dict[str, str]) -> None:
        """Close the named hands (curl joints at their range end) and attach their objects (one
        object named for both hands is a two-hand hold: the grasp attaches it to one of them)."""
        if not held:
            return
        for hand in held:
            h = ("left", "right").index(hand)
            idx = np.array(HAND_CURL) + 7 * h
            rng = self.j.hand_range[idx]
            self.hand_q_cmd[idx] = np.where(np.abs(rng[:, 1]) >= np.abs(rng[:, 0]), rng[:, 1], rng[:, 0])
        self.data.qpos[self.j.hand_qpos] = self.hand_q_cmd
        mujoco.mj_forward(self.model, self.data)
        self.grasp.update(self.data, self.hand_q_cmd)
        holding = {self.grasp.holding(0), self.grasp.holding(1)}
        for hand, obj in held.items():  # a two-hand hold names the object for both; one hand attaches it
            if obj not in holding:
                raise ValueError(
                    f"scene '{self.scene.name}': the {hand} hand should hold '{obj}' at the start, but "
                    f"it is not within grasp.zone_radius_m ({self.cfg.grasp.zone_radius_m} m) of the palm"
                )
        self.grasp.apply(self.data)
        mujoco.mj_forward(self.model, self.data)

    # ---- commands ---------------------------------------------------------------------------
    def set_joint_command(self, q, dq, kp, kd, hand_q, hand_kp, hand_kd) -> None:
        """Position targets [rad], velocity feed-forward [rad/s], gains; legs (0-11) are ignored
        (the gait poses them)."""
        self.q_cmd[:] = q
        self.dq_cmd[:] = dq
        self.kp[:] = kp
        self.kd[:] = kd
        self.kp[LEG_IDX] = 0.0
        self.kd[LEG_IDX] = 0.0
        self.hand_q_cmd[:] = hand_q
        self.hand_kp[:] = hand_kp
        self.hand_kd[:] = hand_kd

    def set_locomotion_command(self, vx: float, vy: float, yaw_rate: float, base_height_m: float) -> None:
        self.base.command(vx, vy, yaw_rate, base_height_m)

    # ---- stepping ---------------------------------------------------------------------------
    def _write_base_and_legs(self) -> None:
        d = self.data
        d.mocap_pos[self.scene.mocap_id] = self.base.pos
        d.mocap_quat[self.scene.mocap_id] = self.base.quat
        d.qpos[self._leg_qpos] = self.gait.q
        d.qvel[self._leg_dof] = self.gait.dq

    def step(self) -> None:
        """Advance one physics step (dt = physics.timestep_s)."""
        d, j = self.data, self.j
        self.base.step(self.dt)
        self.gait.step(self.dt, self.base.v_base, self.base.yaw_rate, self.base.pos[2])
        self._write_base_and_legs()
        self.grasp.update(d, self.hand_q_cmd)
        if self.handle is not None:
            self.handle.update(d, self.grasp.closure, busy=[h is not None for h in self.grasp.held])
        self.grasp.apply(d)
        q = d.qpos[j.body_qpos]
        dq = d.qvel[j.body_dof]
        tau = self.kp * (self.q_cmd - q) + self.kd * (self.dq_cmd - dq)
        tau = np.minimum(np.maximum(tau, self._body_force_lo), j.body_force)  # np.clip's values, cheaper
        tau[LEG_IDX] = 0.0
        hq = d.qpos[j.hand_qpos]
        hdq = d.qvel[j.hand_dof]
        htau = self.hand_kp * (self.hand_q_cmd - hq) - self.hand_kd * hdq
        htau = np.minimum(np.maximum(htau, self._hand_force_lo), j.hand_force)
        d.qfrc_applied[:] = 0.0
        d.qfrc_applied[j.body_dof] = tau
        d.qfrc_applied[j.hand_dof] = htau
        self.tau, self.hand_tau = tau, htau
        mujoco.mj_step(self.model, d)
        self._write_base_and_legs()
        self.step_count += 1

    def forward_kinematics(self) -> None:
        """Refresh body and site poses for the current state (before rendering or reading poses)."""
        mujoco.mj_kinematics(self.model, self.data)
        self.grasp.apply(self.data)

    # ---- observation ------------------------------------------------------------------------
    @property
    def time_s(self) -> float:
        return self.step_count * self.dt

    def state(self) -> dict[str, np.ndarray]:
        d, j = self.data, self.j
        return {
            "q": d.qpos[j.body_qpos].copy(),
            "dq": d.qvel[j.body_dof].copy(),
            "tau": self.tau.copy(),
            "hand_q": d.qpos[j.hand_qpos].copy(),
            "hand_dq": d.qvel[j.hand_dof].copy(),
            "base_pos": self.base.pos.copy(),
            "base_quat": self.base.quat,
            "base_lin_vel": self.base.lin_vel_world,
            "base_ang_vel": self.base.ang_vel_base,
        }

    def base_pose(self) -> np.ndarray:
        """4x4 pelvis pose in the world."""
        c, s = math.cos(self.base.yaw), math.sin(self.base.yaw)
        t = np.eye(4)
        t[:2, :2] = [[c, -s], [s, c]]
        t[:3, 3] = self.base.pos
        return t

    def ee_poses_base(self) -> tuple[np.ndarray, np.ndarray]:
        """4x4 poses of the left and right palm sites in the base (pelvis) frame, from the current
        body poses (call forward_kinematics() first for exact values)."""
        inv = np.linalg.inv(self.base_pose())
        return tuple(inv @ _pose_matrix(self.data.site_xpos[s], self.data.site_xmat[s]) for s in self.ee_sites)
