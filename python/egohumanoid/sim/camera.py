"""The head camera: RGB (and depth on request) rendered with MuJoCo on the CPU.

Uses the fast software-GL settings from FIELD_NOTES (no shadows, no reflections, no offscreen
multisampling) plus coarser primitive tessellation (``camera.slices``); MUJOCO_GL defaults to
egl. Intrinsics are the project's convention for MuJoCo renders (:mod:`egohumanoid.model.camera`:
vertical field of view, square pixels, principal point at ((W - 1) / 2, (H - 1) / 2)).
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from egohumanoid.model.camera import intrinsics_from_fovy  # noqa: E402


class HeadCamera:
    """Renders one named camera. Create and use from one thread."""

    def __init__(
        self, model: mujoco.MjModel, camera: str, width: int, height: int, depth: bool = False, slices: int = 12
    ):
        self.cam_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if self.cam_id < 0:
            raise ValueError(f"the model has no camera '{camera}' (model.head_camera in config/sim.yaml)")
        model.vis.quality.shadowsize = 0
        model.vis.quality.offsamples = 0
        # Fewer facets per capsule/cylinder/sphere: on software GL this halves the render time
        # (224x224: ~7.5 -> ~3.8 ms here) and still looks smooth at this resolution.
        model.vis.quality.numslices = slices
        model.vis.quality.numstacks = max(4, slices // 2)
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        self.width, self.height, self.depth = width, height, depth
        self._rgb = mujoco.Renderer(model, height, width)
        self._rgb.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        self._rgb.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        self._depth = None
        if depth:
            self._depth = mujoco.Renderer(model, height, width)
            self._depth.enable_depth_rendering()
        self.K = intrinsics_from_fovy(float(model.cam_fovy[self.cam_id]), width, height)
        self.fx, self.fy, self.cx, self.cy = (
            float(self.K[0, 0]),
            float(self.K[1, 1]),
            float(self.K[0, 2]),
            float(self.K[1, 2]),
        )

    def render(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray | None]:
        """(H, W, 3) uint8 RGB and, when enabled, (H, W) float32 z-depth [m]."""
        self._rgb.update_scene(data, camera=self.cam_id)
        rgb = self._rgb.render()
        depth = None
        if self._depth is not None:
            self._depth.update_scene(data, camera=self.cam_id)
            depth = self._depth.render().astype(np.float32)
        return rgb, depth

    def close(self) -> None:
        self._rgb.close()
        if self._depth is not None:
            self._depth.close()
