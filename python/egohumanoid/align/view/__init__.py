"""View alignment: human egocentric frames reprojected and inpainted to the robot's viewpoint.

    from egohumanoid.align.view import align_view, load_view_config
    frames224 = align_view(frames, depths, load_view_config())   # (N, 224, 224, 3) uint8

Pieces: :func:`reproject` (forward warp with a hard z-buffer), depth providers (``SimDepth``,
``FileDepth``, ``MoGeDepth``, ``ScaleFreeDepth`` with floor-plane metric scale), inpainters
(``OpenCVInpainter``, ``SD2Inpainter``, ``paste_back``, ``TemporalConsistency``), metrics
(``psnr``, ``ssim``, ``flicker``), ground-truth MuJoCo scenes in ``scenes.py`` (imported lazily,
since it sets up an EGL renderer). Camera frames are OpenCV's; see ``camera.py``.
"""

from egohumanoid.align.view.camera import (
    intrinsics_from_fovy,
    lowered_camera_transform,
    relative_transform,
    scale_intrinsics,
)
from egohumanoid.align.view.config import ViewConfig, load_view_config
from egohumanoid.align.view.depth import (
    DepthProvider,
    FileDepth,
    MoGeDepth,
    ProviderUnavailable,
    ScaleFreeDepth,
    SimDepth,
    corrupt_depth,
    fit_floor_plane,
    metric_scale_from_floor,
)
from egohumanoid.align.view.inpaint import (
    Inpainter,
    OpenCVInpainter,
    SD2Inpainter,
    TemporalConsistency,
    make_inpainter,
    paste_back,
)
from egohumanoid.align.view.metrics import flicker, psnr, ssim
from egohumanoid.align.view.pipeline import ViewResult, align_view, make_depth_provider, shift_baseline
from egohumanoid.align.view.warp import reproject

__all__ = [
    "reproject",
    "align_view",
    "ViewResult",
    "ViewConfig",
    "load_view_config",
    "DepthProvider",
    "SimDepth",
    "FileDepth",
    "MoGeDepth",
    "ScaleFreeDepth",
    "ProviderUnavailable",
    "metric_scale_from_floor",
    "fit_floor_plane",
    "corrupt_depth",
    "make_depth_provider",
    "Inpainter",
    "OpenCVInpainter",
    "SD2Inpainter",
    "TemporalConsistency",
    "make_inpainter",
    "paste_back",
    "psnr",
    "ssim",
    "flicker",
    "shift_baseline",
    "intrinsics_from_fovy",
    "scale_intrinsics",
    "lowered_camera_transform",
    "relative_transform",
]
