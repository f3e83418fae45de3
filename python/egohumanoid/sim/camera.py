"""The head camera: RGB (and depth on request) rendered with MuJoCo on the CPU.

Uses the fast software-GL settings from FIELD_NOTES (no shadows, no reflections, no offscreen
multisampling) plus coarser primitive tessellation (``camera.slices``); MUJOCO_GL defaults to
egl. Intrinsics follow from the camera's vertical field of view with square pixels and the
principal point at the image centre.
"""

from __future__ import annotations

import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402


class HeadCamera:
    """Renders one named camera. Create and use from one thread."""

    def __init__(self, model: mujoco.MjModel, camera: str, width: int, height: int, depth: bool = False,
                 slices: int = 12):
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
        fovy = math.radians(float(model.cam_fovy[self.cam_id]))
        self.fy = 0.5 * height / math.tan(fovy / 2)
        self.fx = self.fy
        self.cx, self.cy = (width - 1) / 2.0, (height - 1) / 2.0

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
