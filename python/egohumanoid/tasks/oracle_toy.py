"""The Toy Transfer oracle: walk to the stand facing the toy, bring both palms to the toy's sides,
close both hands, lift, back off, turn and walk to the table, place the toy and withdraw.

Privileged channel as in tasks/oracle.py: the scene file gives the toy's grip box (site
``toy_grip``, its centre and axes at the start), the stand's and the table's faces and the table's
target region. The arm motions are planned from the observation at the start of each script (the
observed pelvis pose and palm poses), so a walk that stops a few centimetres off is corrected by the
arms. The palms stay inside the arm's reach around its standing pose (forward ~8 cm, down ~5 cm, up
~30 cm, measured with the controller's IK); heights beyond that come from the pelvis height command.
"""

from __future__ import annotations

import math

import numpy as np

from egohumanoid.policy.base import Observation
from egohumanoid.tasks.oracle_steps import ScriptStep, TaskOracle, Walk, _yaw, script

#: Pelvis height command range used by the oracle [m] (the controller's 0.45-0.80, with a margin).
HEIGHT_RANGE_M = (0.47, 0.78)
#: Palm height change the arms make around their standing pose [m] (IK reach: -0.05 / +0.30).
ARM_Z_RANGE_M = (-0.04, 0.25)
#: How far forward of its standing pose a palm may be asked to go [m] (IK reach ~0.08).
ARM_FORWARD_M = 0.07


def _rotz(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class ToyOracle(TaskOracle):
    """Stand-off, gaps and heights below are for the toy's grip box (its y axis spans both palms)."""

    task = "toy_transfer"
    # pelvis behind the toy centre: pre-pose (the open hands reach 14 cm ahead of the palms: they stay clear of
    # the stand's front until they are above its top), grasp pose (palms 0.28 m ahead), after backing off [m]
    pre_m, grasp_m, back_m = 0.62, 0.30, 0.25
    grip_dz_m = 0.03  # palms this far above the toy's centre: the open fingers reach 7.5 cm
    # below the palm and must clear the stand's top (toy centre 7 cm above it)
    gap_m, squeeze_m = 0.04, 0.012  # palm to the toy's side face: on the way in, when closing [m]
    lift_m = 0.07  # lift off the stand [m] (the stage needs 0.04)
    table_in_m = 0.15  # toy centre this far inside the table's near edge [m]
    clear_m = 0.05  # carried over the table with its bottom this high above the top [m]

    def steps(self) -> list:
        p_toy, r_toy = self.sites["toy_grip"]
        self.toy_c, self.toy_r = p_toy, r_toy
        self.half = np.asarray(self.meta["objects"]["toy"]["box_half"], float)
        f = np.array([r_toy[0, 0], r_toy[1, 0], 0.0])
        f /= np.linalg.norm(f)
        yaw_g = math.atan2(f[1], f[0])
        face_p, n = self.face("table")
        region, _ = self.sites[self.meta["regions"]["target"]]
        along = region - face_p
        along -= np.dot(along, n) * n
        self.table_top = float(face_p[2])
        self.place = face_p + along - self.table_in_m * n
        yaw_t = math.atan2(-n[1], -n[0])
        ahead = 0.281  # palms ahead of the pelvis, standing pose [m]
        self.home = None
        # walks stop within ~4 cm (sideways bins hunt around a tighter band); the arms correct the rest
        return [
            Walk((p_toy - self.pre_m * f)[:2], yaw_g, grip=(0, 0), settle_frames=12),
            ScriptStep(lambda obs: self._to_height(obs, (0, 0), float(p_toy[2]) + self.grip_dz_m).hold(0.3).actions()),
            Walk(
                (p_toy - self.grasp_m * f)[:2],
                yaw_g,
                grip=(0, 0),
                tol_m=0.03,
                lead_m=0.03,
                tol_y_m=0.05,
                max_frames=120,
            ),
            ScriptStep(self._grasp),
            Walk(
                (p_toy - (self.grasp_m + self.back_m) * f)[:2],
                yaw_g,
                grip=(1, 1),
                tol_m=0.05,
                tol_y_m=0.08,
                max_frames=120,
            ),
            # carried with its bottom clear of the table top (the arms and the toy pass over the table's edge)
            ScriptStep(
                lambda obs: (
                    self._to_height(obs, (1, 1), self.table_top + self.half[2] + self.clear_m + self.grip_dz_m)
                    .hold(0.3)
                    .actions()
                )
            ),
            Walk(
                (self.place + ahead * n)[:2], yaw_t, grip=(1, 1), tol_m=0.04, lead_m=0.04, tol_y_m=0.06, max_frames=500
            ),
            ScriptStep(self._place),
        ]

    def infer(self, observation: Observation) -> np.ndarray:
        if self.home is None and observation.ee_poses_base is not None:
            self.home = np.asarray(observation.ee_poses_base)[:, :3, 3].copy()  # palms, standing pose (base frame)
        return super().infer(observation)

    # ---- geometry in the observed base frame --------------------------------------------------------
    def _base(self, obs: Observation) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(obs.base_pos, float), _rotz(_yaw(obs.base_quat))

    def _palms(self, obs: Observation) -> np.ndarray:
        return np.asarray(obs.ee_poses_base)[:, :3, 3].copy()

    def _split_height(self, obs: Observation, palm_z_world: float) -> tuple[float, float]:
        """(pelvis height change, palm height change) that put the palms at ``palm_z_world``, the arms
        as near their standing height as the pelvis range allows [m]."""
        h = float(obs.base_pos[2])
        a = float(self._palms(obs)[:, 2].mean())
        a0 = float(self.home[:, 2].mean())
        new_h = float(np.clip(palm_z_world - a0, *HEIGHT_RANGE_M))
        new_a = float(np.clip(palm_z_world - new_h, a0 + ARM_Z_RANGE_M[0], a0 + ARM_Z_RANGE_M[1]))
        return new_h - h, new_a - a

    def _to_height(self, obs: Observation, grip, palm_z_world: float):
        dh, da = self._split_height(obs, palm_z_world)
        sc = script(obs, grip).hold(0.2)
        if abs(dh) > 1e-3:
            sc.height(max(1.0, abs(dh) / 0.1), dh)
        if abs(da) > 1e-3:
            sc.move(max(1.0, abs(da) / 0.1), (0, 0, da), (0, 0, da))
        return sc

    def _clip_forward(self, target: np.ndarray, h: int) -> np.ndarray:
        t = target.copy()
        t[0] = min(t[0], self.home[h, 0] + ARM_FORWARD_M)
        return t

    # ---- scripts ------------------------------------------------------------------------------------
    def _grasp(self, obs: Observation) -> np.ndarray:
        """Palms to the toy's side faces (a gap first, then squeeze), close both hands, lift."""
        pos, rb = self._base(obs)
        c = rb.T @ (self.toy_c - pos) + [0, 0, self.grip_dz_m]  # the grip point in the base frame
        ay = rb.T @ self.toy_r[:, 1]  # the toy's grip axis (its left side) in the base frame
        hw = float(self.half[1])
        palms = self._palms(obs)
        pre = [self._clip_forward(c + s * (hw + self.gap_m) * ay, h) for h, s in ((0, 1), (1, -1))]
        at = [self._clip_forward(c + s * (hw + self.squeeze_m) * ay, h) for h, s in ((0, 1), (1, -1))]
        sc = script(obs, (0, 0)).hold(0.2)
        sc.move(1.5, pre[0] - palms[0], pre[1] - palms[1]).hold(0.3)
        sc.move(1.0, at[0] - pre[0], at[1] - pre[1]).hold(0.2)
        sc.gripper(left=1, right=1, seconds=1.0)
        return sc.move(1.5, (0, 0, self.lift_m), (0, 0, self.lift_m)).hold(0.8).actions()

    def _place(self, obs: Observation) -> np.ndarray:
        """Toy (between the palms) over the placing point, lowered to 1.5 cm above the table top,
        both hands open, palms out to the sides and back, stand still."""
        pos, rb = self._base(obs)
        palms = self._palms(obs)
        mid = palms.mean(axis=0)
        want = rb.T @ (self.place - pos)
        want[2] = self.table_top + self.half[2] + 0.015 + self.grip_dz_m - pos[2]
        d = want - mid
        d[0] = min(d[0], float(self.home[:, 0].mean()) + ARM_FORWARD_M - mid[0])
        dh, da = self._split_height(obs, float(pos[2] + mid[2] + d[2]))
        sc = script(obs, (1, 1)).hold(0.3)
        if abs(dh) > 1e-3:
            sc.height(max(1.0, abs(dh) / 0.1), dh)
        move = (d[0], d[1], da)
        sc.move(2.0, move, move).hold(0.5)
        sc.gripper(left=0, right=0, seconds=1.0)
        sc.move(1.0, (0, 0.06, 0), (0, -0.06, 0))
        return sc.move(1.5, (-0.15, 0, 0.03), (-0.15, 0, 0.03)).hold(2.5).actions()
