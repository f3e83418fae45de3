"""``egohumanoid bench view --json``: view-alignment quality against MuJoCo ground truth, and speed.

Quality: PSNR/SSIM of the aligned frame, the unaligned human frame and a 2D shift-and-crop
heuristic against the true robot frame (all pixels, and the pixels the reprojection covers),
the shift's hindsight-best reference depth as an upper bound for any such 2D shift (fairness),
hole fraction; the same under simulated depth error; floor-plane scale recovery error; flicker
in inpainted regions over a short camera move with and without the temporal option.
Speed: reprojection 640x360 -> 224x224 and OpenCV inpainting at 224x224, on ONE thread (torch,
OpenCV and BLAS pools set to 1).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import numpy as np


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    parser.add_argument("--scenes", type=int, default=4, help="number of scene seeds (default 4)")
    parser.add_argument("--views", type=int, default=3, help="view pairs per scene (default 3)")
    parser.add_argument("--iterations", type=int, default=300, help="timing iterations (default 300)")
    parser.add_argument("--flicker-frames", type=int, default=12, help="frames of the camera move (default 12)")
    parser.add_argument("--config", default=None, help="view config (default config/view.yaml)")


def run(
    scenes: int = 4,
    views: int = 3,
    iterations: int = 300,
    flicker_frames: int = 12,
    config: str | None = None,
    progress: bool = True,
) -> dict:
    # One thread everywhere. The env vars reach OpenMP/BLAS pools not yet started (set them in the
    # shell too for a strict run: OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1); the per-frame hot
    # paths use only numpy element-wise kernels and OpenCV, which run single-threaded below.
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
    import cv2

    if "torch" in sys.modules:  # only MoGe/SD2 bring torch in; the measured paths never use it
        sys.modules["torch"].set_num_threads(1)
    cv2.setNumThreads(1)
    from egohumanoid.align.view import evaluate as ev
    from egohumanoid.align.view.config import load_view_config

    cfg = load_view_config(config)
    t0 = time.perf_counter()
    samples = ev.render_samples(range(scenes), views, progress=progress)
    t_render = time.perf_counter() - t0
    q = ev.quality(samples, cfg, progress=progress, shift_oracle=True)
    errors = ev.depth_error_study(samples, cfg, progress=progress)
    scale = ev.floor_scale_study(samples)
    rc = cfg.reproject
    rate = ev.reproject_fps(samples, cfg.out_hw, iterations, prefilter=rc.prefilter, decimate=rc.decimate)
    fps = rate["fps"]
    fps_full = ev.reproject_fps(samples, cfg.out_hw, iterations, prefilter=rc.prefilter, decimate=False)["fps"]
    opts = dict(prefilter=rc.prefilter, decimate=rc.decimate)
    moving = ev.reproject_cpu_ms_moving(samples, cfg.out_hw, iterations, **opts)
    moving_cold = ev.reproject_cpu_ms_moving(samples, cfg.out_hw, iterations, cold_rays=True, **opts)
    # the baseline of the native splat in the same run: the numpy reference (bit-identical output)
    from egohumanoid.align.view.warp import _use_native

    native = _use_native("auto")
    moving_numpy = ev.reproject_cpu_ms_moving(samples, cfg.out_hw, iterations, backend="numpy", **opts)
    inp = ev.inpaint_fps(samples, cfg, iterations)
    flick = ev.flicker_study(0, cfg, flicker_frames, progress=progress)
    # Machine-speed reference measured in the same run: a plain area resize 640x360 -> 224x224.
    img = samples[0].human_rgb
    t0 = time.perf_counter()
    for _ in range(iterations):
        cv2.resize(img, cfg.out_hw[::-1], interpolation=cv2.INTER_AREA)
    resize_fps = iterations / (time.perf_counter() - t0)
    result = {
        "psnr_aligned": q["psnr_aligned"],
        "psnr_unaligned": q["psnr_unaligned"],
        "psnr_shift": q["psnr_shift"],
        "psnr_shift_oracle": q["psnr_shift_oracle"],
        "psnr_aligned_valid": q["psnr_aligned_valid"],
        "psnr_unaligned_valid": q["psnr_unaligned_valid"],
        "psnr_shift_valid": q["psnr_shift_valid"],
        "psnr_inpainted_holes": q["psnr_inpainted_holes"],
        "ssim_aligned": q["ssim_aligned"],
        "ssim_unaligned": q["ssim_unaligned"],
        "ssim_shift": q["ssim_shift"],
        "ssim_aligned_valid": q["ssim_aligned_valid"],
        "ssim_unaligned_valid": q["ssim_unaligned_valid"],
        "ssim_shift_valid": q["ssim_shift_valid"],
        "hole_fraction": q["hole_fraction"],
        "gain_valid_db": q["gain_valid_db"],
        "per_sample_min_gain_valid_db": q["per_sample_min_gain_valid_db"],
        "psnr_under_depth_error": errors,
        "floor_scale_recovery": scale,
        "reproject_fps": fps,
        "reproject_fps_slowest_sample": rate["min_fps"],
        "reproject_fps_no_decimation": fps_full,
        "reproject_cpu_ms_moving_camera": moving,
        "reproject_cpu_ms_moving_camera_uncached_rays": moving_cold,
        "reproject_cpu_ms_moving_camera_numpy_zbuffer": moving_numpy,
        "reproject_backend": "native" if native else "numpy",
        "inpaint_fps": inp["inpaint_fps"],
        "inpaint_with_paste_back_fps": inp["inpaint_with_paste_back_fps"],
        "resize_reference_fps": resize_fps,
        "flicker": flick,
        "targets": {
            "gain_valid_db_ge_6": bool(q["gain_valid_db"] >= 6.0),
            "reproject_fps_ge_200": bool(fps >= 200.0),
            "inpaint_fps_ge_100": bool(inp["inpaint_fps"] >= 100.0),
        },
        "setup": {
            "scenes": scenes,
            "views_per_scene": views,
            "samples": len(samples),
            "source_hw": list(samples[0].human_rgb.shape[:2]),
            "output_hw": list(cfg.out_hw),
            "drop_m_range": [float(min(s.drop_m for s in samples)), float(max(s.drop_m for s in samples))],
            "threads": 1,
            "timing": "reproject: every sample, best of 3 rounds each, warm cache (one transform); moving camera: "
            "CPU ms per frame with a new transform every frame (the geometry cache misses), with the ray cache and "
            "without it (the baseline), and with the numpy z-buffer instead of the C++ splat (its baseline), best of "
            "3 rounds; "
            "inpaint: mean over the scene set's holes",
            "inpaint": f"opencv-{cfg.inpaint.method} r={cfg.inpaint.radius_px}",
            "render_s": t_render,
            "machine": platform.machine(),
            "python": platform.python_version(),
            "numpy": np.__version__,
            "opencv": cv2.__version__,
        },
    }
    return result


def main(args: argparse.Namespace) -> int:
    res = run(args.scenes, args.views, args.iterations, args.flicker_frames, args.config, progress=True)
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        for k, v in res.items():
            print(f"{k}: {v}", file=sys.stdout)
    return 0
