"""Test-only stand-in for the human episode job (dataset/human.py ``build_human_episode``, written
elsewhere): a short synthetic human episode in the official HDF5 format with its rendered ego video
(formats/synthetic.py + demos/ego_video.py), aligned by the real aligner. Every 4th trial seed is
reported as failing its stage detectors and every 5th raises, so the build's yield counting and its
error path are exercised. Not a test module (no ``test_`` prefix); workers import it by name."""

from __future__ import annotations

import time

from egohumanoid.dataset.jobs import EpisodeOutcome, HumanJob

SCRIPT_S = (1.0, 1.5, 1.0)


def sample_human_episode(job: HumanJob) -> EpisodeOutcome:
    from egohumanoid.align.actions import align_human_episode
    from egohumanoid.demos.ego_video import EgoVideoConfig, write_ego_video
    from egohumanoid.formats.synthetic import Segment, SyntheticConfig, generate

    t0 = time.monotonic()

    if job.trial_seed % 5 == 4:
        raise ValueError(f"stand-in: trial seed {job.trial_seed} is a broken recording")
    base = dict(kind="human", task=job.task, style=job.style, trial_seed=job.trial_seed)
    if job.trial_seed % 4 == 3:
        return EpisodeOutcome(ok=False, reason="stand-in: stage place failed", stages={"place": False}, **base)
    script = (Segment(SCRIPT_S[0]), Segment(SCRIPT_S[1], vx=0.35), Segment(SCRIPT_S[2], grasp=(0.0, 1.0)))
    cfg = SyntheticConfig(seed=job.trial_seed, script=script)
    h5 = job.out_dir / "episode.hdf5"
    truth = generate(h5, cfg)
    video = job.out_dir / "episode.mp4"
    write_ego_video(truth, video, cfg.t0_ns, EgoVideoConfig(room_seed=job.trial_seed % 3))
    ep = align_human_episode(h5, video=video)
    ep.meta.update({"task": job.task, "style": job.style})
    aligned = job.out_dir / "aligned.npz"
    ep.save(aligned)
    return EpisodeOutcome(
        ok=True,
        stages={"place": True},
        aligned_path=aligned,
        video_path=video,
        frames=len(ep),
        seconds_per_stage={"generate": time.monotonic() - t0},
        **base,
    )
