"""Quality of view alignment against ground truth on the MuJoCo scene set (used by bench + tests).

For each scene and view pair the human frame is aligned with the pair's true transform and the
result compared with the true robot frame (resized to the output size like a robot frame is):

* ``aligned``: the final frame (reprojected + inpainted), all pixels; ``aligned_valid``: the
  reprojection on pixels it covers (no inpainting involved);
* ``unaligned``: the human frame itself; ``shift``: the 2D shift-and-crop heuristic (whole-image
  translation by the motion of a point straight ahead at the frame's median depth).

"valid" numbers of every method are taken on the same mask: the pixels the reprojection covers.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
from tqdm import tqdm

import egohumanoid.align.view.camera as cam
import egohumanoid.align.view.metrics as metrics
from egohumanoid.align.view.config import ViewConfig
from egohumanoid.align.view.depth import corrupt_depth, metric_scale_from_floor
from egohumanoid.align.view.inpaint import OpenCVInpainter
from egohumanoid.align.view.pipeline import align_view, resize_to, shift_baseline
from egohumanoid.align.view.warp import reproject


@dataclasses.dataclass
class Sample:
    """One ground-truth pair, rendered."""

    seed: int
    K: np.ndarray
    human_rgb: np.ndarray
    human_depth: np.ndarray
    robot_rgb: np.ndarray
    T: np.ndarray
    drop_m: float
    pitch_down_rad: float
    human_height_m: float


def render_samples(
    scene_seeds,
    views_per_scene: int,
    width: int = 640,
    height: int = 360,
    fovy_deg: float = 60.0,
    progress: bool = True,
) -> list[Sample]:
    from egohumanoid.align.view.scenes import GroundTruthScene

    out = []
    for seed in tqdm(list(scene_seeds), desc="render scenes", disable=not progress, leave=False):
        with GroundTruthScene(seed, width, height, fovy_deg) as scene:
            for p in scene.view_pairs(views_per_scene):
                h = scene.render(p.T_world_human)
                r = scene.render(p.T_world_robot)
                out.append(
                    Sample(
                        seed,
                        scene.K,
                        h.rgb,
                        h.depth,
                        r.rgb,
                        p.T_human_to_robot,
                        p.drop_m,
                        p.pitch_down_rad,
                        float(p.T_world_human[2, 3]),
                    )
                )
    return out


def _mean(xs):
    xs = [x for x in xs if x == x and math.isfinite(x)]
    return float(np.mean(xs)) if xs else float("nan")


def best_shift_psnr(s: Sample, truth: np.ndarray, out_hw) -> float:
    """PSNR of the best shift-and-crop with hindsight: the reference depth of the heuristic searched
    (0.5-8 m, 40 steps) against the true robot view, an upper bound for any depth-free 2D shift
    along the camera motion (shows the heuristic's median depth is a fair choice, not a straw man)."""
    heuristic = float(np.median(s.human_depth[s.human_depth > 0]))
    return max(
        metrics.psnr(shift_baseline(s.human_rgb, s.K, s.T, float(z), out_hw), truth)
        for z in np.r_[np.geomspace(0.5, 8.0, 40), heuristic]
    )


def quality(
    samples: list[Sample], cfg: ViewConfig, depth_fn=None, progress: bool = True, shift_oracle: bool = False
) -> dict:
    """Mean PSNR/SSIM of aligned, unaligned and shift baselines; ``depth_fn(sample) -> depth``
    replaces the true depth (for the depth-error study); ``shift_oracle`` adds
    ``psnr_shift_oracle`` (see :func:`best_shift_psnr`)."""
    rows = []
    inp = OpenCVInpainter(cfg.inpaint.method, cfg.inpaint.radius_px, cfg.inpaint.pyramid_levels)
    for s in tqdm(samples, desc="align", disable=not progress, leave=False):
        depth = s.human_depth if depth_fn is None else depth_fn(s)
        res = align_view([s.human_rgb], [depth], cfg, K_src=s.K, T_src_to_dst=s.T, inpainter=inp, details=True)
        truth = resize_to(s.robot_rgb, cfg.out_hw)
        unal = resize_to(s.human_rgb, cfg.out_hw)
        ref = float(np.median(s.human_depth[s.human_depth > 0]))
        shift = shift_baseline(s.human_rgb, s.K, s.T, ref, cfg.out_hw)
        v = res.valid[0]
        hole = ~v
        rows.append(
            dict(
                psnr_aligned=metrics.psnr(res.images[0], truth),
                psnr_aligned_valid=metrics.psnr(res.reprojected[0], truth, v),
                psnr_unaligned=metrics.psnr(unal, truth),
                psnr_unaligned_valid=metrics.psnr(unal, truth, v),
                psnr_shift=metrics.psnr(shift, truth),
                psnr_shift_valid=metrics.psnr(shift, truth, v),
                psnr_inpainted_holes=metrics.psnr(res.images[0], truth, hole) if hole.any() else float("nan"),
                ssim_aligned=metrics.ssim(res.images[0], truth),
                ssim_aligned_valid=metrics.ssim(res.reprojected[0], truth, v),
                ssim_unaligned=metrics.ssim(unal, truth),
                ssim_unaligned_valid=metrics.ssim(unal, truth, v),
                ssim_shift=metrics.ssim(shift, truth),
                ssim_shift_valid=metrics.ssim(shift, truth, v),
                hole_fraction=float(hole.mean()),
                **({"psnr_shift_oracle": best_shift_psnr(s, truth, cfg.out_hw)} if shift_oracle else {}),
            )
        )
    out = {k: _mean([r[k] for r in rows]) for k in rows[0]}
    out["gain_valid_db"] = out["psnr_aligned_valid"] - out["psnr_unaligned_valid"]
    out["per_sample_min_gain_valid_db"] = float(min(r["psnr_aligned_valid"] - r["psnr_unaligned_valid"] for r in rows))
    return out


DEPTH_ERRORS = {
    "scale_0.97": dict(scale=0.97),
    "scale_1.03": dict(scale=1.03),
    "scale_1.05": dict(scale=1.05),
    "noise_2pct": dict(noise_rel=0.02),
    "missing_10pct": dict(holes=0.10),
    "scale_1.03+noise_1pct+missing_5pct": dict(scale=1.03, noise_rel=0.01, holes=0.05),
}


def depth_error_study(samples, cfg, progress=True) -> dict:
    out = {}
    for name, kw in DEPTH_ERRORS.items():
        q = quality(
            samples, cfg, depth_fn=lambda s, kw=kw: corrupt_depth(s.human_depth, seed=s.seed, **kw), progress=progress
        )
        out[name] = {k: q[k] for k in ("psnr_aligned", "psnr_aligned_valid", "psnr_unaligned_valid", "hole_fraction")}
    return out


def floor_scale_study(samples, unknown_factor: float = 1.7) -> dict:
    """Sim depth divided by an unknown factor, rescaled from the known camera height."""
    errs = []
    for s in samples:
        k = metric_scale_from_floor(s.human_depth / unknown_factor, s.K, s.human_height_m, s.pitch_down_rad)
        errs.append(abs(k / unknown_factor - 1.0))
    return {
        "unknown_factor": unknown_factor,
        "mean_rel_error": float(np.mean(errs)),
        "max_rel_error": float(np.max(errs)),
    }


def reproject_fps(samples: Sample | list[Sample], out_hw, iterations: int = 300, **options) -> dict:
    """Frames/s of :func:`reproject` over the samples: each sample's time is its best of 3 rounds
    (the machine is shared) with a warm geometry cache, as within an episode (one transform);
    ``fps`` is the overall rate (total time of one pass over all samples), ``min_fps`` the slowest."""
    samples = [samples] if isinstance(samples, Sample) else list(samples)
    per_round = max(3, iterations // (3 * len(samples)))
    times = []
    for s in samples:
        K_dst = cam.scale_intrinsics(s.K, s.human_rgb.shape[:2], out_hw)
        reproject(s.human_rgb, s.human_depth, s.K, s.T, K_dst, out_hw, **options)  # warm cache
        best = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            for _ in range(per_round):
                reproject(s.human_rgb, s.human_depth, s.K, s.T, K_dst, out_hw, **options)
            best = min(best, (time.perf_counter() - t0) / per_round)
        times.append(best)
    return {"fps": len(times) / sum(times), "min_fps": 1.0 / max(times)}


def reproject_cpu_ms_moving(
    samples: Sample | list[Sample], out_hw, iterations: int = 60, cold_rays: bool = False, **options
) -> float:
    """CPU milliseconds per frame of :func:`reproject` when the head camera moves every frame (a new
    transform each call, as the per-frame pitch of a head-mounted camera gives): every call misses
    the geometry cache. ``cold_rays`` also drops the per-(size, K) ray and buffer cache before each call: the
    cost of a frame before that cache existed, the baseline measured in the same run. The process's
    CPU time (one thread), best of 3 rounds: what a frame costs whatever else runs on the machine."""
    import egohumanoid.align.view.warp as warp

    samples = [samples] if isinstance(samples, Sample) else list(samples)
    n = max(1, iterations // (3 * len(samples)))
    k, best = 0, float("inf")
    for _ in range(3):
        cpu = 0.0
        for s in samples:
            K_dst = cam.scale_intrinsics(s.K, s.human_rgb.shape[:2], out_hw)
            for _ in range(n):
                k += 1
                a = 1e-4 * k  # a pitch change of 0.1 mrad per frame: a new geometry
                T = s.T.copy()
                T[:3, :3] = (
                    np.array([[1.0, 0.0, 0.0], [0.0, math.cos(a), -math.sin(a)], [0.0, math.sin(a), math.cos(a)]])
                    @ T[:3, :3]
                )
                if cold_rays:
                    warp._SOURCES.clear()
                t0 = time.process_time()
                reproject(s.human_rgb, s.human_depth, s.K, T, K_dst, out_hw, **options)
                cpu += time.process_time() - t0
        best = min(best, cpu / (n * len(samples)))
    return 1e3 * best


def inpaint_fps(samples, cfg: ViewConfig, iterations: int = 300) -> dict:
    """OpenCV inpainting and paste-back rate at the output size on the scene set's real holes."""
    inp = OpenCVInpainter(cfg.inpaint.method, cfg.inpaint.radius_px, cfg.inpaint.pyramid_levels)
    warped = []
    for s in samples:
        K_dst = cam.scale_intrinsics(s.K, s.human_rgb.shape[:2], cfg.out_hw)
        w, v = reproject(s.human_rgb, s.human_depth, s.K, s.T, K_dst, cfg.out_hw)
        warped.append((w, ~v))
    from egohumanoid.align.view.inpaint import paste_back

    t0 = time.perf_counter()
    for i in range(iterations):
        w, h = warped[i % len(warped)]
        inp.fill([w], [h])
    t_fill = (time.perf_counter() - t0) / iterations
    t0 = time.perf_counter()
    for i in range(iterations):
        w, h = warped[i % len(warped)]
        g = inp.fill([w], [h])[0]
        paste_back(w, h, g, cfg.inpaint.feather_px, base=g)
    t_all = (time.perf_counter() - t0) / iterations
    return {"inpaint_fps": 1.0 / t_fill, "inpaint_with_paste_back_fps": 1.0 / t_all}


def flicker_study(scene_seed: int, cfg: ViewConfig, frames: int = 12, progress: bool = True) -> dict:
    """A short camera move; flicker (mean |frame t - frame t-1|) inside inpainted regions with
    and without the temporal option, the same for the true robot frames in those regions, and
    the inpainted-region PSNR of both options (consistency must not cost accuracy)."""
    from egohumanoid.align.view.scenes import GroundTruthScene

    with GroundTruthScene(scene_seed) as scene:
        start = scene.view_pairs(1, seed_offset=17)[0]
        path = scene.camera_path(start, frames)
        hs, ds, truths, Ts = [], [], [], []
        for p in tqdm(path, desc="render path", disable=not progress, leave=False):
            h = scene.render(p.T_world_human)
            r = scene.render(p.T_world_robot)
            hs.append(h.rgb)
            ds.append(h.depth)
            truths.append(resize_to(r.rgb, cfg.out_hw))
            Ts.append(p.T_human_to_robot)
        K = scene.K
    T = Ts[0]  # same relative transform all along the path
    out = {"frames": frames}
    for name, temporal in (("none", False), ("temporal", True)):
        c = dataclasses.replace(cfg, inpaint=dataclasses.replace(cfg.inpaint, temporal=temporal))
        res = align_view(hs, ds, c, K_src=K, T_src_to_dst=T, details=True)
        holes = ~res.valid
        out[f"flicker_holes_{name}"] = metrics.flicker(res.images, holes)
        out[f"psnr_holes_{name}"] = _mean([metrics.psnr(res.images[i], truths[i], holes[i]) for i in range(frames)])
        if name == "none":
            out["flicker_holes_truth"] = metrics.flicker(np.stack(truths), holes)
    return out
