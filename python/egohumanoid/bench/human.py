"""``egohumanoid bench human --json``: CPU seconds of one generated human episode in ``dataset build``,
by each way of recording its head camera (dataset/human.py ``RECORDINGS``), on the same episodes in
the same run, and how close each one's view-aligned frames come to the robot camera's view.

Episodes are the ones ``dataset build --seed 0`` makes first for the task (same styles and trial
seeds). Each is built by every recording in turn (``full``, the baseline: the ZED-like 640x360 video
at 30 fps, every frame, decoded back for the view alignment; ``steps``, the default: 320x180, only
the frames of the aligned 20 Hz steps, kept in memory), the order alternating between episodes, in
this process, after one untimed warm-up episode (imports, renderer start-up: a build's worker pays
them once). CPU seconds are the process's, its renderer's threads included, per stage as the job
reports them (``generate``: simulate, write the HDF5, render and encode the video; ``align_actions``;
``align_view``: reprojection, inpainting, the views video). The baseline inpaints at full resolution
(``--baseline-inpaint-levels 0``, as before issue 24), so it is the path before as a whole; the
others use config/view.yaml's pyramid. Like a build's pool workers, the bench
has Mesa's llvmpipe rasterise in the calling thread (``LP_NUM_THREADS=0`` unless set).

``quality``: for ``--quality-frames`` steps of each episode, the view-aligned frame (decoded from the
episode's views video, what training reads) against the true robot view, rendered without the
human from the target camera at 1280x720 and reduced to 224x224: PSNR over all pixels and SSIM, and
the same for the unaligned head-camera frame (``gain_db`` = aligned - unaligned). ``same_actions``:
the aligned actions of every recording equal the baseline's, episode for episode. ``bytes``: the
episode folder's files per kind (raw recording, views video, aligned npz). Target (issue 24):
<= 12 CPU-s per Pillow Placement episode.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

TARGET_CPU_S = 12.0


def add_arguments(p) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--task", default="pillow_placement")
    p.add_argument("--episodes", type=int, default=3, help="episodes per recording (default 3)")
    p.add_argument("--recordings", default="full,steps", help="recordings to compare; the first is the baseline")
    p.add_argument("--quality-frames", type=int, default=8, help="steps per episode compared with the true view")
    p.add_argument(
        "--baseline-inpaint-levels",
        type=int,
        default=0,
        help="the baseline's inpainting pyramid levels (default 0: full resolution, as before issue 24; "
        "the others use config/view.yaml's)",
    )
    p.add_argument("--no-warmup", action="store_true", help="skip the untimed warm-up episode")
    p.add_argument("--out", type=Path, default=None, help="keep the episodes here (default: a temporary folder)")


def _folder_bytes(d: Path) -> dict:
    files = [p for p in d.rglob("*") if p.is_file()]
    raw = sum(p.stat().st_size for p in files if p.parent.name == "raw" and p.suffix in (".mp4", ".hdf5"))
    views = sum(p.stat().st_size for p in files if p.parent.name == "views")
    npz = sum(p.stat().st_size for p in files if p.suffix == ".npz")
    return {"raw_recording": raw, "views_video": views, "aligned_npz": npz, "total": raw + views + npz}


def _quality(job, outcomes: dict, n_frames: int) -> dict:
    """Per recording: PSNR (all pixels) and SSIM of its view-aligned frames and of the unaligned
    head-camera frames against the true robot view, at the same steps."""
    import cv2

    from egohumanoid.align.episode import AlignedEpisode
    from egohumanoid.align.view import load_view_config, psnr
    from egohumanoid.align.view.metrics import ssim
    from egohumanoid.demos.human_episode import HumanEpisodeConfig, generate_human_episode
    from egohumanoid.formats.video import open_video

    cfg = load_view_config()
    hw = cfg.out_hw
    with tempfile.TemporaryDirectory(prefix="bench-human-truth-") as d:
        ep = generate_human_episode(job.task, job.style, job.trial_seed, d, HumanEpisodeConfig(video=False))
        try:
            res = {}
            for kind, out in outcomes.items():
                al = AlignedEpisode.load(out.aligned_path)
                steps = np.unique(np.linspace(0, len(al) - 1, n_frames).round().astype(int))
                with open_video(al.meta["video"]) as v:
                    times = v.timestamps_ns[al.frame_index[steps]]
                    raw = list(v.frames(al.frame_index[steps]))
                with open_video(out.video_path, recording_t0_ns=0) as v:
                    views = list(v.frames(steps))
                # the simulated frame each step's video frame shows (the video's timestamps are the
                # simulation's frame times on the HDF5's clock)
                info = json.loads(Path(al.meta["video"]).with_suffix(".json").read_text())
                sim_ns = np.round(ep.record.frame_t * 1e9).astype(np.int64)
                ids = np.searchsorted(sim_ns, times - int(info["clock_t0_ns"]))
                if not np.array_equal(sim_ns[np.minimum(ids, len(sim_ns) - 1)], times - int(info["clock_t0_ns"])):
                    raise RuntimeError(f"{kind}: its video frames are not the simulation's frames")
                Ts = ep.target_transforms(ids, cfg)
                truth, _ = ep.render_frames(
                    ids, human=False, T_world_cam=ep.cam_T[ids] @ np.linalg.inv(Ts), hw=(720, 1280)
                )
                rows = []
                for t, a, r in zip(truth, views, raw):
                    t = cv2.resize(t, (hw[1], hw[0]), interpolation=cv2.INTER_AREA)
                    r = cv2.resize(r, (hw[1], hw[0]), interpolation=cv2.INTER_AREA)
                    rows.append((psnr(a, t), ssim(a, t), psnr(r, t), ssim(r, t)))
                m = np.mean(rows, axis=0)
                res[kind] = {
                    "frames": len(rows),
                    "psnr_db": float(m[0]),
                    "ssim": float(m[1]),
                    "unaligned_psnr_db": float(m[2]),
                    "unaligned_ssim": float(m[3]),
                    "gain_db": float(m[0] - m[2]),
                }
            return res
        finally:
            ep.close()


def measure(
    task: str,
    episodes: int,
    recordings: list[str],
    out: Path,
    quality_frames: int,
    warmup: bool,
    baseline_inpaint_levels: int | None = 0,
) -> dict:
    from egohumanoid.align.episode import AlignedEpisode
    from egohumanoid.align.view import load_view_config
    from egohumanoid.dataset.build import BuildPlan, plan_jobs
    from egohumanoid.dataset.human import build_human_episode

    os.environ.setdefault("LP_NUM_THREADS", "0")
    _, jobs = plan_jobs(BuildPlan(tasks=[task], robot_episodes=0, human_episodes=episodes, seed=0, out=out), task)
    load0 = os.getloadavg()[0]
    if warmup:
        w = jobs[0]
        build_human_episode(replace(w, out_dir=out / "warmup", recording=recordings[-1]))
    view = load_view_config()
    views = {k: view for k in recordings}
    if baseline_inpaint_levels is not None:
        views[recordings[0]] = replace(view, inpaint=replace(view.inpaint, pyramid_levels=baseline_inpaint_levels))
    per = {k: [] for k in recordings}
    outcomes = []
    for i, job in enumerate(jobs):
        order = recordings if i % 2 == 0 else recordings[::-1]
        mine = {}
        for kind in order:
            j = replace(job, out_dir=out / kind / job.out_dir.name, recording=kind)
            c = time.process_time()
            o = build_human_episode(j, views[kind])
            cpu = time.process_time() - c
            if not o.ok:
                raise RuntimeError(f"{kind} {job.style}-{job.trial_seed}: {o.reason}")
            info = json.loads((j.out_dir / "raw" / f"{o.aligned_path.stem}.json").read_text())
            per[kind].append(
                {
                    "style": job.style,
                    "trial_seed": job.trial_seed,
                    "steps": o.frames,
                    "frames_simulated": info.get("frames_simulated"),
                    "frames_rendered": info.get("frames_recorded"),
                    "video_hw": info["video_hw"],
                    "cpu_s": cpu,
                    "cpu_s_per_stage": {k[:-4]: v for k, v in o.seconds_per_stage.items() if k.endswith("_cpu")},
                    "bytes": _folder_bytes(j.out_dir),
                }
            )
            mine[kind] = o
        outcomes.append((job, mine))
    base = recordings[0]
    same = all(
        np.array_equal(
            AlignedEpisode.load(m[k].aligned_path).actions, AlignedEpisode.load(m[base].aligned_path).actions
        )
        for _, m in outcomes
        for k in recordings
    )
    quality = {}
    if quality_frames > 0:
        rows = [_quality(job, m, quality_frames) for job, m in outcomes]
        for k in recordings:
            quality[k] = {f: float(np.mean([r[k][f] for r in rows])) for f in rows[0][k] if f != "frames"}
            quality[k]["worst_gain_db"] = float(min(r[k]["gain_db"] for r in rows))
            quality[k]["frames"] = int(sum(r[k]["frames"] for r in rows))
    summary = {}
    for k, eps in per.items():
        stages = sorted({s for e in eps for s in e["cpu_s_per_stage"]})
        summary[k] = {
            "cpu_s_per_episode_median": float(np.median([e["cpu_s"] for e in eps])),
            "cpu_s_per_episode": [e["cpu_s"] for e in eps],
            "cpu_s_per_stage_median": {
                s: float(np.median([e["cpu_s_per_stage"].get(s, 0.0) for e in eps])) for s in stages
            },
            "frames_rendered_per_step": float(
                np.sum([e["frames_rendered"] or 0 for e in eps]) / np.sum([e["steps"] for e in eps])
            ),
            "bytes_per_episode_mean": {b: float(np.mean([e["bytes"][b] for e in eps])) for b in eps[0]["bytes"]},
        }
    b = summary[base]["cpu_s_per_episode_median"]
    return {
        "task": task,
        "baseline": base,
        "target_cpu_s": TARGET_CPU_S,
        "recordings": summary,
        "speedup_vs_baseline": {k: b / v["cpu_s_per_episode_median"] for k, v in summary.items()},
        "episodes": per,
        "quality": quality,
        "same_actions": bool(same),
        "inpaint_pyramid_levels": {k: v.inpaint.pyramid_levels for k, v in views.items()},
        "llvmpipe_threads": os.environ.get("LP_NUM_THREADS"),
        "load_average_start": load0,
        "load_average_end": os.getloadavg()[0],
        "cpus": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
    }


def main(args) -> int:
    from egohumanoid.dataset.human import RECORDINGS

    recs = [r.strip() for r in args.recordings.split(",") if r.strip()]
    if not recs or len(set(recs)) != len(recs) or any(r not in RECORDINGS for r in recs):
        print(
            f"bench human: --recordings wants distinct names of {', '.join(RECORDINGS)}, got {args.recordings!r}",
            file=sys.stderr,
        )
        return 2
    if args.episodes < 1:
        print("bench human: --episodes must be at least 1", file=sys.stderr)
        return 2
    run = (args.task, args.episodes, recs)
    if args.out is not None:
        res = measure(*run, args.out.resolve(), args.quality_frames, not args.no_warmup, args.baseline_inpaint_levels)
    else:
        with tempfile.TemporaryDirectory(prefix="bench-human-") as d:
            res = measure(*run, Path(d), args.quality_frames, not args.no_warmup, args.baseline_inpaint_levels)
    if args.json:
        print(json.dumps(res))
        return 0
    for k, v in res["recordings"].items():
        st = ", ".join(f"{s} {c:.1f}" for s, c in v["cpu_s_per_stage_median"].items())
        q = res["quality"].get(k, {})
        print(
            f"{k:6s} CPU {v['cpu_s_per_episode_median']:5.1f} s per episode ({st}); "
            f"{v['frames_rendered_per_step']:.2f} frames rendered per step; "
            f"{v['bytes_per_episode_mean']['total'] / 1e6:.1f} MB"
            + (
                f"; views vs the robot's: {q['psnr_db']:.2f} dB, SSIM {q['ssim']:.3f} (gain {q['gain_db']:.1f} dB)"
                if q
                else ""
            )
        )
    print(f"same actions: {res['same_actions']}; target {TARGET_CPU_S:.0f} CPU-s per episode")
    return 0
