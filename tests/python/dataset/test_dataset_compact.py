"""Kept robot episodes stored compact (dataset/robot.py ``compact_episode``, formats/lcm_compact.py), on
an episode of the older form made from a synthetic run's log (the real Pillow Placement episode:
test_dataset_build.py ``test_robot_episode_recorded_exported_and_reexecuted``): the same export byte
for byte, the same labels re-aligned, idempotent, and readable wherever a compaction stops."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("lcm")
pytest.importorskip("egolcm", reason="LCM types not generated (make build)")
pytest.importorskip("av")

from robot_log_helpers import textured_robot_log  # noqa: E402

from egohumanoid.dataset.jobs import VIDEO_FRAME_INDEX, EpisodeOutcome, load_outcome  # noqa: E402

TASK = "pillow_placement"
LABELS = ("actions", "timestamps_s", "frame_index", "wrist_poses", "flags", "velocities", "grasp_signal", "base_poses")


def _old_episode(out: Path, ok: bool = True) -> EpisodeOutcome:
    """A finished episode as builds stored them before runs were compacted: run/lcm.log, aligned.npz,
    ego.mp4 (one frame per step), outcome.json without ``video_index``, where build() plans seed 0."""
    from egohumanoid.align import align_robot_episode
    from egohumanoid.dataset.robot_labels import ROBOT_LABELS_VERSION
    from egohumanoid.dataset.robot_store import write_step_video
    from egohumanoid.formats.robot_lcm import read_robot_log
    from egohumanoid.native._lib import NativeLibraryMissing

    run = out / "run"
    run.mkdir(parents=True)
    textured_robot_log(run / "lcm.log")
    for f in ("sim_summary.json", "report.json"):
        (run / f).write_text("{}")
    base = dict(kind="robot", task=TASK, style="camp_bed_lab", trial_seed=0, tier="proficient")
    if not ok:
        o = EpisodeOutcome(ok=False, reason="stage carry failed: dropped at 3.0 s", **base)
        o.save(out)
        return o
    try:
        ep = align_robot_episode(run)
    except NativeLibraryMissing as e:
        pytest.skip(str(e))
    ep.meta.update(labels_version=ROBOT_LABELS_VERSION, task=TASK, stages={"carry": True, "place": True})
    aligned = ep.save(out / "aligned.npz")
    write_step_video(read_robot_log(run), ep, out / "ego.mp4")
    d = EpisodeOutcome(ok=True, aligned_path=aligned, video_path=out / "ego.mp4", frames=len(ep), **base).to_json()
    del d["video_index"]  # an outcome.json of the older code
    (out / "outcome.json").write_text(json.dumps(d))
    return load_outcome(out)


def _plan(out: Path, compact: bool = True):
    from egohumanoid.dataset.build import BuildPlan

    return BuildPlan(tasks=[TASK], robot_episodes=1, human_episodes=0, seed=0, out=out, plot=False, compact=compact)


def _job_dir(out: Path) -> Path:
    return out / TASK / "episodes" / "robot" / "proficient-0"


def _decoded(video: Path) -> list[np.ndarray]:
    import av

    with av.open(str(video)) as c:
        return [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]


def _export_of(out: Path) -> dict:
    """name -> bytes of every exported file but the videos, and the videos' decoded frames."""
    root = out / TASK / "robot"
    files = {str(p.relative_to(root)): p for p in sorted(root.rglob("*")) if p.is_file()}
    got = {k: p.read_bytes() for k, p in files.items() if p.suffix != ".mp4"}
    frames = {k: _decoded(p) for k, p in files.items() if p.suffix == ".mp4"}
    return {"files": got, "frames": frames}


def _same_export(new: dict, old: dict) -> None:
    """Every file the same, byte for byte, and the videos' decoded frames the same."""
    assert new["files"].keys() == old["files"].keys()
    assert all(new["files"][k] == v for k, v in old["files"].items()), [
        k for k, v in old["files"].items() if new["files"][k] != v
    ]
    assert new["frames"].keys() == old["frames"].keys() and new["frames"]
    for k, fr in old["frames"].items():
        assert len(fr) == len(new["frames"][k]) and all(np.array_equal(a, b) for a, b in zip(fr, new["frames"][k])), k


def test_an_old_episode_is_stored_compact_and_exports_the_same(tmp_path):
    from egohumanoid.align import align_robot_episode
    from egohumanoid.align.episode import AlignedEpisode
    from egohumanoid.dataset.build import build
    from egohumanoid.dataset.robot_store import compact_episode

    out = tmp_path / "out"
    job = _job_dir(out)
    _old_episode(job)
    raw_sha = hashlib.sha1((job / "run" / "lcm.log").read_bytes()).hexdigest()
    before = sum(p.stat().st_size for p in job.rglob("*") if p.is_file())
    r = build(_plan(out, compact=False))[TASK]  # --keep-raw-logs: the old form is read and left as it is
    assert not r.errors and r.ok["robot"] == 1, r.as_dict()
    assert (job / "run" / "lcm.log").exists() and (job / "ego.mp4").exists()
    old_export = _export_of(out)
    from egohumanoid.cli import main as cli_main

    export = ["export", "lerobot", str(job / "aligned.npz"), "--task", "x", "--out"]  # frames from the log
    assert cli_main([*export, str(tmp_path / "cli_old" / TASK / "robot")]) == 0
    r = build(_plan(out))[TASK]  # a build reusing it stores it compact
    assert not r.errors and r.ok["robot"] == 1, r.as_dict()
    o = load_outcome(job)
    assert o.video_index == VIDEO_FRAME_INDEX and o.video_path == job / "run" / "lcm.log.camera.mp4"
    assert o.seconds_per_stage["compact_cpu"] > 0
    assert sorted(p.name for p in (job / "run").iterdir()) == [
        "lcm.log.camera.mp4",
        "lcm.log.xz",
        "report.json",
        "sim_summary.json",
    ]
    assert not (job / "ego.mp4").exists()
    after = sum(p.stat().st_size for p in job.rglob("*") if p.is_file())
    assert after < before / 2, (before, after)
    # the export from the compact episode: every file the same, byte for byte, and the same frames
    (out / TASK / "robot.export.json").unlink()  # the labels did not change, so force the export again
    shutil.rmtree(out / TASK / "robot")
    r = build(_plan(out))[TASK]
    assert not r.errors and r.datasets.get("robot")
    _same_export(_export_of(out), old_export)
    assert cli_main([*export, str(tmp_path / "cli_new" / TASK / "robot")]) == 0  # its meta names lcm.log
    _same_export(_export_of(tmp_path / "cli_new"), _export_of(tmp_path / "cli_old"))
    # re-aligned from the compact log: the same labels, bit for bit
    kept = AlignedEpisode.load(job / "aligned.npz")
    again = align_robot_episode(job / "run")
    for k in LABELS:
        np.testing.assert_array_equal(getattr(again, k), getattr(kept, k), err_msg=k)
    # the original log comes back byte for byte
    from egohumanoid.formats.lcm_compact import restore_log

    restore_log(job / "run" / "lcm.log.xz", tmp_path / "back.log")
    assert hashlib.sha1((tmp_path / "back.log").read_bytes()).hexdigest() == raw_sha
    # idempotent: nothing changes a second time
    stamp = {p: (p.stat().st_mtime_ns, p.stat().st_size) for p in job.rglob("*") if p.is_file()}
    assert compact_episode(job) == o
    assert stamp == {p: (p.stat().st_mtime_ns, p.stat().st_size) for p in job.rglob("*") if p.is_file()}


def test_a_compaction_stopped_part_way_leaves_a_readable_episode(tmp_path, monkeypatch):
    from egohumanoid.dataset import robot_store
    from egohumanoid.dataset.build import _frames
    from egohumanoid.formats import lcm_compact
    from egohumanoid.formats.robot_lcm import read_robot_log

    job = tmp_path / "ep"
    old = _old_episode(job)
    run = job / "run"

    def readable() -> int:
        """The episode as the build reads it: its outcome, its frames per step and its log."""
        from egohumanoid.align.episode import AlignedEpisode

        o = load_outcome(job)
        ep = AlignedEpisode.load(o.aligned_path)
        frames = list(_frames(o, ep)())
        assert len(frames) == len(ep) and len(read_robot_log(run).state_t_s) > 100
        return len(frames)

    n = readable()

    def stop(*a, **k):
        raise OSError("stopped")

    # 1. in the middle of the compaction (the video written, not yet checked): nothing moved
    monkeypatch.setattr(lcm_compact, "_check_video", stop)
    with pytest.raises(OSError, match="stopped"):
        robot_store.compact_episode(job)
    monkeypatch.undo()
    assert load_outcome(job) == old and sorted(p.name for p in run.iterdir()) == [
        "lcm.log",
        "report.json",
        "sim_summary.json",
    ]
    assert readable() == n
    # 2. the compact form written, the outcome not yet: the raw log is still the log
    monkeypatch.setattr(EpisodeOutcome, "save", stop)
    with pytest.raises(OSError, match="stopped"):
        robot_store.compact_episode(job)
    monkeypatch.undo()
    assert load_outcome(job) == old and (run / "lcm.log.xz").exists() and (run / "lcm.log").exists()
    assert readable() == n
    # 3. the outcome points at the compact form, the raw log and ego.mp4 not yet removed
    real_unlink = Path.unlink

    def unlink(self, missing_ok=False):
        if self.name in ("lcm.log", "ego.mp4"):
            raise OSError("stopped")
        return real_unlink(self, missing_ok=missing_ok)

    monkeypatch.setattr(Path, "unlink", unlink)
    with pytest.raises(OSError, match="stopped"):
        robot_store.compact_episode(job)
    monkeypatch.undo()
    assert load_outcome(job).video_index == VIDEO_FRAME_INDEX and (run / "lcm.log").exists()
    assert readable() == n
    # ... and the next build's pass finishes it
    done = robot_store.compact_episode(job)
    assert done.video_index == VIDEO_FRAME_INDEX and not (run / "lcm.log").exists()
    assert not (job / "ego.mp4").exists() and readable() == n


def test_a_failed_episode_keeps_what_explains_it_and_labels_refresh_from_a_compact_log(tmp_path):
    from egohumanoid.align.episode import AlignedEpisode
    from egohumanoid.dataset.robot_labels import refresh_labels
    from egohumanoid.dataset.robot_store import compact_episode

    bad = tmp_path / "bad"
    _old_episode(bad, ok=False)
    assert compact_episode(bad).reason.startswith("stage carry failed")
    assert sorted(p.name for p in (bad / "run").iterdir()) == ["report.json", "sim_summary.json"]
    assert (bad / "outcome.json").exists()
    job = tmp_path / "ep"
    _old_episode(job)
    o = compact_episode(job)
    kept = AlignedEpisode.load(job / "aligned.npz")
    stale = AlignedEpisode.load(job / "aligned.npz")
    stale.actions[:] = 0.0
    stale.meta["labels_version"] = 1
    stale.save(job / "aligned.npz")
    assert refresh_labels(o)  # from run/lcm.log.xz, nothing re-simulated
    again = AlignedEpisode.load(job / "aligned.npz")
    for k in LABELS:
        np.testing.assert_array_equal(getattr(again, k), getattr(kept, k), err_msg=k)
    assert again.meta["path"] == str(job / "run" / "lcm.log.xz")
