"""Palm-site poses in the base frame from joint positions, on the project's MJCF (MuJoCo FK)."""

from __future__ import annotations

import mujoco
import numpy as np

from egohumanoid.sim.config import SimConfig, load_sim_config
from egohumanoid.sim.scenes import build_empty


class EeKinematics:
    """``poses(q, hand_q) -> (2, 4, 4)`` left/right palm frames in the pelvis frame. One thread."""

    def __init__(self, cfg: SimConfig | None = None):
        cfg = cfg or load_sim_config()
        self.scene = build_empty(cfg)
        self.model = self.scene.model
        self.data = mujoco.MjData(self.model)
        self.sites = [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, n)
                      for n in (cfg.model.left_ee_site, cfg.model.right_ee_site)]
        self.data.mocap_pos[self.scene.mocap_id] = 0.0
        self.data.mocap_quat[self.scene.mocap_id] = (1, 0, 0, 0)

    def poses(self, q: np.ndarray, hand_q: np.ndarray | None = None) -> np.ndarray:
        self.data.qpos[self.scene.joints.body_qpos] = q
        if hand_q is not None:
            self.data.qpos[self.scene.joints.hand_qpos] = hand_q
        mujoco.mj_kinematics(self.model, self.data)
        out = np.tile(np.eye(4), (2, 1, 1))
        for i, s in enumerate(self.sites):
            out[i, :3, :3] = self.data.site_xmat[s].reshape(3, 3)
            out[i, :3, 3] = self.data.site_xpos[s]
        return out
