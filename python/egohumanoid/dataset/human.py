"""The per-episode human job of ``egohumanoid dataset build``: ``build_human_episode(job)``.

One job = one human egocentric episode in the job's task scene (task, style, trial seed), made the
way a real one is and then processed the way a real one is:

1. the kinematic human performs the task (demos/human_episode.py), scored by the stage detectors;
2. it is written in the official format: ``out_dir/raw/<name>.hdf5`` and the head camera's
   ``out_dir/raw/<name>.mp4`` (+ frame timestamps, + ``<name>.json``: what was simulated);
3. both are read back with the project's human reader and aligned to the 18-D actions (align/);
4. the frames of the aligned steps are view-aligned to the robot's viewpoint (align/view) with
   depth from the simulator by default (the z-depth of the human's own camera rendered by MuJoCo,
   hands included), or ``file:DIR`` / ``moge`` as ``egohumanoid align view`` takes them;
5. ``out_dir/<name>.npz`` (the aligned episode, meta tagged with task, style, family, seed and
   instruction) and ``out_dir/views/<name>.mp4`` (one 224x224 frame per aligned step).

A human that fails the task gives ``ok=False`` with the detectors' reason (nothing aligned), as
does bad input (a held-out or unknown style, a task without a human plan). Arguments and result
are plain picklable dataclasses (dataset/jobs.py) and nothing is global, so jobs run in a process
pool or as Ray tasks.
"""

from __future__ import annotations

import itertools
import time
from pathlib import Path

import numpy as np

from egohumanoid.dataset.jobs import HUMAN_RECORDINGS, EpisodeOutcome, HumanJob
from egohumanoid.formats.video import open_video, write_mp4
from egohumanoid.tasks.config import default_config

#: Frames per view-alignment call (bounds the memory of decoded frames).
VIEW_BATCH = 32
#: How a generated episode's head camera is recorded (``HumanJob.recording``; docs/human_episodes.md
#: "Cost" has the measurements behind the default):
#: - ``steps`` (default): 320x180, and only the frames the aligner gives its 20 Hz steps are rendered
#:   and written (2 of every 3 at 30 fps); the view alignment reads them from memory. Its output
#:   (224x224, magnified 1.2-3x by the lower viewpoint) is as close to the robot camera's render
#:   from 320x180 as from 640x360.
#: - ``full``: the ZED-like 640x360 recording at 30 fps, every frame, decoded back for the view
#:   alignment (what a real take gives; the path before, kept as the benchmark's baseline).
RECORDINGS = {
    "steps": {"width_px": 320, "height_px": 180, "frames": "steps", "keep_frames": True},
    "full": {},
}
assert tuple(RECORDINGS) == HUMAN_RECORDINGS
#: Version of a human episode's labels (aligned .npz meta ``labels_version``). A kept episode aligned by
#: an older version is re-aligned from its raw recording when a build reuses it (nothing is generated or
#: view-aligned again). 3: delta height is a forward difference (step k -> k + 1), as the wrist deltas;
#: 2: delta height is the stand/squat primitive (align/locomotion.py ``height_commands``: no gait bob);
#: 1 (no ``labels_version``): plain differences of the pelvis height.
HUMAN_LABELS_VERSION = 3
#: What a human episode's aligned meta carries beside the aligner's own keys.
_EPISODE_META = ("task", "style", "family", "trial_seed", "instruction", "scene", "height_m", "stages", "recording")


def _outcome(job: HumanJob, ok: bool, reason: str | None, **kw) -> EpisodeOutcome:
    return EpisodeOutcome(
        kind="human", task=job.task, style=job.style, trial_seed=int(job.trial_seed), ok=ok, reason=reason, **kw
    )


def view_align_episode(ep, aligned, depth_spec: str, out_video: Path, view_cfg=None, K_src=None) -> int:
    """View-align the frames of ``aligned``'s steps and write them (one per step) to ``out_video``.

    ``ep``: what the frames come from: ``ep.video`` (its video), ``ep.target_transforms(frame_ids,
    view_cfg)`` and, for ``depth_spec`` "sim", ``ep.depth_frames(frame_ids)`` (a generated episode, or a
    recorded take: dataset/ingest_human.py). ``K_src``: the frames' intrinsics (default: the view
    config's camera at the frames' size)."""
    from egohumanoid.align.view import align_view, load_view_config, make_depth_provider

    vcfg = view_cfg or load_view_config()
    provider = None if depth_spec == "sim" else make_depth_provider(vcfg, depth_spec, K_src)
    idx = np.asarray(aligned.frame_index)
    if idx.min() < 0:
        raise ValueError("some aligned steps have no video frame")

    def source_frames():
        cache = getattr(ep, "frame_cache", None)  # the frames as written (generated episodes): no decode
        if cache is not None:
            yield from (cache[i] for i in idx)
            return
        with open_video(ep.video) as v:
            yield from v.frames(idx)  # one sequential decode of the whole video

    def batches():
        decoded = source_frames()
        for s in range(0, len(idx), VIEW_BATCH):
            ids = idx[s : s + VIEW_BATCH]
            frames = list(itertools.islice(decoded, len(ids)))
            if provider is None:
                depth = ep.depth_frames(ids)
            else:
                depth = [provider.depth(f, f"{i:06d}") for f, i in zip(frames, ids)]
            # the drop along gravity with each frame's pitch (the headset's IMU): the head tilts
            # down while manipulating, and a drop along the mount's fixed 30 deg would move the
            # target camera forward as well
            for f, dz, T in zip(frames, depth, ep.target_transforms(ids, vcfg)):
                yield align_view([f], [dz], vcfg, K_src=K_src, T_src_to_dst=T)[0]

    out_video.parent.mkdir(parents=True, exist_ok=True)
    return write_mp4(out_video, batches(), 20.0)


def build_human_episode(job: HumanJob, view_cfg=None) -> EpisodeOutcome:
    """Generate, score, write, read back, align (actions and views) one human episode; ``view_cfg``: a
    ViewConfig for the view alignment (default config/view.yaml)."""
    from egohumanoid.align import align_human_episode
    from egohumanoid.demos.human_episode import HumanEpisodeConfig, generate_human_episode

    if job.depth != "sim" and not (job.depth.startswith("file:") or job.depth.startswith("moge")):
        return _outcome(job, False, f"unknown depth '{job.depth}' (sim, file:DIR or moge)")
    if job.recording not in RECORDINGS:
        return _outcome(job, False, f"unknown recording '{job.recording}' ({' or '.join(RECORDINGS)})")
    out = Path(job.out_dir)
    times: dict[str, float] = {}
    t0, c0 = time.perf_counter(), time.process_time()

    def done(stage: str, t: float, c: float) -> tuple[float, float]:
        # wall and CPU seconds (the process's: its rendering threads included), as the robot job reports
        times[stage], times[f"{stage}_cpu"] = time.perf_counter() - t, time.process_time() - c
        return time.perf_counter(), time.process_time()

    try:
        ep = generate_human_episode(
            job.task,
            job.style,
            job.trial_seed,
            out / "raw",
            HumanEpisodeConfig(keep_depth=job.depth == "sim", **RECORDINGS[job.recording]),
        )
    except (ValueError, FileNotFoundError) as e:
        return _outcome(job, False, f"bad input: {e}")
    t1, c1 = done("generate", t0, c0)
    try:
        stages = dict(ep.trial["stages"])
        if not ep.ok:
            return _outcome(
                job, False, f"the human failed the task: {ep.reason}", stages=stages, seconds_per_stage=times
            )
        aligned = align_human_episode(ep.hdf5, video=ep.video)
        t2, c2 = done("align_actions", t1, c1)
        aligned.meta.update(
            {
                "task": job.task,
                "style": job.style,
                "family": ep.info["family"],
                "trial_seed": int(job.trial_seed),
                "instruction": default_config().task(job.task).instruction,
                "scene": str(ep.scene_path),
                "height_m": ep.info["height_m"],
                "stages": stages,
                "labels_version": HUMAN_LABELS_VERSION,
                "recording": {"kind": job.recording, "video_hw": ep.info["video_hw"], "fps": ep.info["fps"]},
            }
        )
        video = out / "views" / f"{ep.name}.mp4"
        n = view_align_episode(ep, aligned, job.depth, video, view_cfg)
        done("align_view", t2, c2)
        if n != len(aligned):
            return _outcome(
                job,
                False,
                f"view alignment wrote {n} frames for {len(aligned)} steps",
                stages=stages,
                seconds_per_stage=times,
            )
        path = aligned.save(out / f"{ep.name}.npz")
        return _outcome(
            job,
            True,
            None,
            stages=stages,
            aligned_path=path,
            video_path=video,
            frames=len(aligned),
            seconds_per_stage=times,
        )
    except (ValueError, OSError) as e:
        return _outcome(job, False, f"processing failed: {e}", stages=dict(ep.trial["stages"]), seconds_per_stage=times)
    finally:
        ep.close()


def refresh_human_labels(outcome: EpisodeOutcome) -> bool:
    """Re-derive ``outcome``'s aligned actions from its raw recording (``raw/<name>.hdf5`` and the video's
    frame times) by today's aligner when they were made by an older labels version. True when it did.
    The steps and their video frames must stay the same (the view-aligned video is one frame per step
    and is kept); otherwise the episode has to be built again. Failed episodes and current ones are
    left as they are."""
    from egohumanoid.align import align_human_episode
    from egohumanoid.align.episode import AlignedEpisode

    if outcome.kind != "human" or not outcome.ok or outcome.aligned_path is None:
        return False
    path = Path(outcome.aligned_path)
    old = AlignedEpisode.load(path)
    if old.meta.get("labels_version", 1) == HUMAN_LABELS_VERSION:
        return False
    raw = path.parent / "raw" / f"{path.stem}.hdf5"
    video = path.parent / "raw" / f"{path.stem}.mp4"
    again = f"delete {path.parent} to build the episode again"
    if not raw.exists() or not video.exists():
        raise FileNotFoundError(
            f"{path} has labels version {old.meta.get('labels_version', 1)} (today's: "
            f"{HUMAN_LABELS_VERSION}) and its recording {raw} or {video} is gone: {again}"
        )
    ep = align_human_episode(raw, video=video)
    if len(ep) != len(old) or not np.array_equal(ep.frame_index, old.frame_index):
        raise ValueError(
            f"{path}: re-aligned to {len(ep)} steps (was {len(old)}) or other video frames, so its "
            f"view-aligned video no longer matches: {again}"
        )
    ep.meta.update({k: old.meta[k] for k in _EPISODE_META if k in old.meta})
    ep.meta["labels_version"] = HUMAN_LABELS_VERSION
    ep.save(path)
    return True
