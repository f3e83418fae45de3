"""The view-alignment pipeline: depth -> reprojection to the robot camera -> inpainting.

``align_view(frames, depth, cfg)`` turns an episode's human frames into (N, 224, 224, 3) uint8
RGB frames as the robot's head camera would see them, ready for the LeRobot exporter. The robot
camera is the same camera model as the human one (both a head-mounted ZED X Mini in the paper),
so ``K_dst`` is ``K_src`` rescaled to the output size, exactly what resizing a robot frame to
224x224 does.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Sequence

import cv2
import numpy as np

import egohumanoid.align.view.camera as cam
from egohumanoid.align.view.config import ViewConfig, load_view_config
from egohumanoid.align.view.depth import DepthProvider, FileDepth, MoGeDepth, ScaleFreeDepth
from egohumanoid.align.view.inpaint import Inpainter, OpenCVInpainter, SD2Inpainter, TemporalConsistency, paste_back
from egohumanoid.align.view.warp import reproject

log = logging.getLogger(__name__)


@dataclasses.dataclass
class ViewResult:
    """Everything ``align_view(..., details=True)`` computed, per frame (N leading)."""

    images: np.ndarray  # (N, h, w, 3) uint8 final frames
    reprojected: np.ndarray  # (N, h, w, 3) uint8 warped frames, zeros in holes
    valid: np.ndarray  # (N, h, w) bool, pixels with a source point
    depth: np.ndarray  # (N, H, W) float32 source depth used [m]
    drops_m: np.ndarray  # (N,) camera drop used per frame [m] (nan for a calibrated T)


class _ArrayDepth:
    name = "array"
    metric = True

    def __init__(self, depths):
        self._d = depths

    def depth(self, rgb, key):
        return np.asarray(self._d[int(key)], dtype=np.float32)


def make_depth_provider(cfg: ViewConfig, spec: str | None = None, K: np.ndarray | None = None) -> DepthProvider:
    """Depth provider from the config, or from a CLI spec ``file:DIR`` / ``moge`` / ``moge:PATH``."""
    kind, _, arg = (spec or cfg.depth.provider).partition(":")
    c = cfg.camera
    K = c.K_for((c.height_px, c.width_px)) if K is None else K
    pitch = math.radians(c.pitch_down_deg)
    if kind == "file":
        if not arg:
            raise ValueError("file depth needs a directory: --depth file:DIR")
        prov = FileDepth(arg, cfg.depth.file_scale)
    elif kind == "moge":
        prov = MoGeDepth(
            K, c.height_m, pitch, weights=arg or cfg.depth.moge_weights or None, device=cfg.depth.moge_device
        )
    elif kind == "sim":
        raise ValueError("sim depth comes with simulated frames: use INPUT sim:SEEDS (see --help)")
    else:
        raise ValueError(f"unknown depth provider '{kind}' (use file:DIR, sim or moge)")
    if cfg.depth.scale_from_floor and kind == "file":
        prov = ScaleFreeDepth(prov, K, c.height_m, pitch)
    return prov


def make_inpainter_from_config(cfg: ViewConfig) -> Inpainter:
    ic = cfg.inpaint
    if ic.provider == "opencv":
        return OpenCVInpainter(ic.method, ic.radius_px, ic.pyramid_levels)
    return SD2Inpainter(
        ic.sd2_model_path or None,
        ic.sd2_steps,
        ic.sd2_guidance_scale,
        ic.sd2_prompt,
        ic.seed,
        ic.sd2_device,
        batch_size=cfg.batch_size,
    )


def sample_drops(cfg: ViewConfig, n: int, training: bool, seed: int | Sequence[int], start: int = 0) -> np.ndarray:
    """Camera drop [m] of frames ``start .. start + n - 1``: the configured one, plus the paper's
    uniform noise in training, drawn once per episode (seeded by ``seed``, an int or a sequence
    of ints such as ``(run seed, episode id)``) or, with ``noise_per_frame``, per frame from
    ``(seed, frame index)``, so any slice of an episode gets the same values however it is
    batched or resumed."""
    t = cfg.target
    if not training or t.train_noise_m == 0:
        return np.full(n, t.drop_m)
    a = t.train_noise_m
    key = [int(x) for x in np.atleast_1d(seed)]
    if t.noise_per_frame:
        return np.array([t.drop_m + np.random.default_rng([*key, i]).uniform(-a, a) for i in range(start, start + n)])
    return np.full(n, t.drop_m + np.random.default_rng(key).uniform(-a, a))


def align_view(
    frames: Sequence[np.ndarray] | np.ndarray,
    depth: DepthProvider | Sequence[np.ndarray] | np.ndarray,
    cfg: ViewConfig | None = None,
    *,
    keys: Sequence[str] | None = None,
    K_src: np.ndarray | None = None,
    T_src_to_dst: np.ndarray | None = None,
    drops_m: Sequence[float] | None = None,
    training: bool = False,
    seed: int | Sequence[int] = 0,
    inpainter: Inpainter | None = None,
    temporal: TemporalConsistency | None = None,
    details: bool = False,
):
    """Align an episode's human frames to the robot viewpoint.

    Args:
        frames: N uint8 (H, W, 3) RGB images of one episode (in time order).
        depth: a DepthProvider, or N metric z-depth maps (H, W) [m].
        cfg: view config (default: config/view.yaml).
        keys: per-frame keys for the provider (default "000000", "000001", ...).
        K_src: source intrinsics (default: from cfg.camera for the frames' size).
        T_src_to_dst: fixed target transform (default: from cfg.target, with training noise).
        drops_m: explicit per-frame camera drops [m] (e.g. drawn once for a whole episode that is
            processed in batches); overrides ``training``.
        training: draw the drop with the paper's +-noise (per episode unless noise_per_frame).
        seed: seed of that draw, an int or a sequence of ints: give each episode its own (e.g.
            ``(run_seed, episode_index)``), since one seed gives one drop.
        inpainter: override the configured inpainter.
        temporal: video-consistency state to carry across calls (batches of one episode);
            default: a fresh one when cfg.inpaint.temporal is set.
        details: return a :class:`ViewResult` instead of just the images.

    Returns:
        (N, out_h, out_w, 3) uint8 RGB, or a ViewResult.
    """
    cfg = cfg or load_view_config()
    n = len(frames)
    if n == 0:
        raise ValueError("align_view got no frames")
    hw = frames[0].shape[:2]
    for i, f in enumerate(frames):
        if f.shape[:2] != hw or f.dtype != np.uint8 or f.ndim != 3:
            raise ValueError(f"frame {i}: expected uint8 {hw + (3,)} like frame 0, got {f.dtype} {f.shape}")
    K = np.asarray(K_src, dtype=np.float64) if K_src is not None else cfg.camera.K_for(hw)
    K_dst = cam.scale_intrinsics(K, hw, cfg.out_hw)
    provider = depth if hasattr(depth, "depth") else _ArrayDepth(depth)
    keys = list(keys) if keys is not None else [f"{i:06d}" for i in range(n)]
    if T_src_to_dst is not None:
        transforms = [np.asarray(T_src_to_dst, dtype=np.float64)] * n
        drops = np.full(n, np.nan)
    else:
        drops = np.asarray(drops_m, dtype=np.float64) if drops_m is not None else sample_drops(cfg, n, training, seed)
        if len(drops) != n:
            raise ValueError(f"drops_m has {len(drops)} values for {n} frames")
        if cfg.target.T_src_to_dst:
            drops[:] = np.nan
        transforms = [cfg.target_transform(float(d)) for d in drops]
    inp = inpainter or make_inpainter_from_config(cfg)
    if temporal is None and cfg.inpaint.temporal:
        temporal = TemporalConsistency(cfg.inpaint.temporal_alpha)
    rc = cfg.reproject
    ss = rc.supersample if rc.supersample == "auto" else int(rc.supersample)

    out = np.zeros((n, *cfg.out_hw, 3), np.uint8)
    warped = np.zeros_like(out) if details else None
    valids = np.zeros((n, *cfg.out_hw), bool) if details else None
    depths = np.zeros((n, *hw), np.float32) if details else None
    for start in range(0, n, cfg.batch_size):
        idx = range(start, min(n, start + cfg.batch_size))
        ws, vs = [], []
        for i in idx:
            try:
                d = provider.depth(frames[i], keys[i])
            except ValueError as e:  # e.g. no floor for the metric scale: say which frame
                raise ValueError(f"frame '{keys[i]}': {e}") from e
            w, v = reproject(
                frames[i],
                d,
                K,
                transforms[i],
                K_dst,
                cfg.out_hw,
                supersample=ss,
                prefilter=rc.prefilter,
                decimate=rc.decimate,
                fill_cracks=rc.fill_cracks,
                near_m=rc.near_m,
            )
            ws.append(w)
            vs.append(v)
            if details:
                depths[i] = d
        holes = [~v for v in vs]
        gen = inp.fill(ws, holes)
        for j, i in enumerate(idx):
            base = gen[j] if isinstance(inp, OpenCVInpainter) else None
            img = paste_back(ws[j], holes[j], gen[j], cfg.inpaint.feather_px, base=base)
            if temporal is not None:
                img = temporal(img, holes[j])
            out[i] = img
            if details:
                warped[i], valids[i] = ws[j], vs[j]
    if details:
        return ViewResult(out, warped, valids, depths, drops)
    return out


def shift_baseline(
    rgb: np.ndarray, K: np.ndarray, T_src_to_dst: np.ndarray, ref_depth_m: float, out_hw: tuple[int, int]
) -> np.ndarray:
    """2D shift-and-crop heuristic: translate the whole image by the motion of a point straight
    ahead at ``ref_depth_m`` (edge pixels replicated into the uncovered border), then resize."""
    h, w = rgb.shape[:2]
    p = T_src_to_dst[:3, :3] @ np.array([0.0, 0.0, ref_depth_m]) + T_src_to_dst[:3, 3]
    uv = cam.project(K, p[None])[0]
    dx, dy = uv[0] - K[0, 2], uv[1] - K[1, 2]
    M = np.array([[1.0, 0.0, dx], [0.0, 1.0, dy]])
    shifted = cv2.warpAffine(rgb, M, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return cv2.resize(shifted, (out_hw[1], out_hw[0]), interpolation=cv2.INTER_AREA)


def resize_to(rgb: np.ndarray, out_hw: tuple[int, int]) -> np.ndarray:
    """Area resize, the way robot frames are brought to the policy's input size."""
    return cv2.resize(rgb, (out_hw[1], out_hw[0]), interpolation=cv2.INTER_AREA)
