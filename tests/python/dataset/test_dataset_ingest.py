"""``egohumanoid dataset ingest``: a simulated ``record human`` folder (the synthetic human through the
simulated headset, a file as the head camera) and official-layout robot HDF5 files become the task's
LeRobot datasets, which ``LeRobotSource`` (what ``train --dataset`` reads) loads with the actions
``align`` gives; bad takes and episodes are kept out with their reason, never dropped; a rerun reuses
everything; bad folders are refused in one line."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from egohumanoid.align import align_human_episode, align_robot_hdf5_episode
from egohumanoid.capture.camera import FileCamera
from egohumanoid.capture.record import Recorder, RecordOptions
from egohumanoid.capture.sim_source import SimBehaviour, SimSource, VirtualClock, stream_from_hdf5
from egohumanoid.cli import main as cli_main
from egohumanoid.formats.robot_hdf5 import write_robot_hdf5
from egohumanoid.formats.synthetic import DEFAULT_SCRIPT, SyntheticConfig, generate
from egohumanoid.formats.video import write_mp4
from egohumanoid.learn.data import LeRobotSource

TASK = "pillow_placement"


def _record(stream, out, duration_s, video=None, takes=1):
    clk = VirtualClock()
    cam = FileCamera(video, fovy_deg=60.0) if video else None
    opts = RecordOptions(out=out, duration_s=duration_s, takes=takes, poll_interval_s=0.005)
    return Recorder(SimSource(stream, clock=clk, behaviour=SimBehaviour()), clk, cam, opts, echo=lambda m: None).run()


def _robot_hdf5(path, n):
    """``n`` rows at 20 Hz: a forward walk, a left grasp, the wrists still; one JPEG per row."""
    t = 1_766_000_000.0 + np.arange(n) / 20.0
    eef = np.zeros((n, 2, 7))
    eef[:, 0, :3], eef[:, 1, :3] = (0.20, 0.15, 0.10), (0.20, -0.15, 0.10)
    eef[:, :, 3] = 1.0
    nav = np.zeros((n, 3))
    nav[n // 4 : n // 2, 0] = 0.2
    hands = np.zeros((n, 2), np.int32)
    hands[n // 2 :, 0] = 1
    frames = [np.full((48, 64, 3), (i % 256, 128, 64), np.uint8) for i in range(n)]
    write_robot_hdf5(
        path,
        t,
        eef,
        nav,
        np.full(n, 0.74),
        hands,
        q=np.zeros((n, 43)),
        joint_names=[f"j{i}" for i in range(43)],
        task_prompt="place",
        images=frames,
    )


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    """rec/: take 0 and 1 good (3 s each), take 2 with the trackers lost, take 3 recorded without a camera,
    a video whose take was never saved; official/: one 5 s robot episode and one of 1 s (too short)."""
    d = tmp_path_factory.mktemp("ingest")
    syn = d / "syn.hdf5"
    generate(syn, SyntheticConfig(seed=1, script=DEFAULT_SCRIPT[:2]))  # 6 s: stand, walk
    video = d / "cam.mp4"
    write_mp4(video, [np.full((48, 64, 3), (3 * i, 100, 200 - i), np.uint8) for i in range(200)], 30.0)
    rec = d / "rec"
    _record(stream_from_hdf5(syn), rec, 3.0, video, takes=2)
    lost = stream_from_hdf5(syn)
    lost.body[(lost.t_rel_s > 1.0) & (lost.t_rel_s < 1.4)] = 0.0
    _record(lost, rec, 2.5, video)
    _record(stream_from_hdf5(syn), rec, 2.5)
    shutil.copy(video, rec / "take_0004.mp4")
    off = d / "official"
    off.mkdir()
    _robot_hdf5(off / "episode_0.hdf5", 100)
    _robot_hdf5(off / "episode_1.hdf5", 20)
    return d


def _ingest(d, out, *extra):
    return cli_main(
        [
            "dataset",
            "ingest",
            "--task",
            TASK,
            "--robot",
            str(d / "official"),
            "--human",
            str(d / "rec"),
            "--out",
            str(out),
            *extra,
        ]
    )


def _episodes(ds):
    return [json.loads(x) for x in (ds / "meta" / "episodes.jsonl").read_text().splitlines()]


def test_recordings_become_the_task_datasets_with_align_s_actions(recordings, tmp_path, capsys):
    d, out = recordings, tmp_path / "ds"
    assert _ingest(d, out, "--view", "raw") == 1  # 1: the unsaved take's video is an error, reported
    err = capsys.readouterr().err
    assert "human pillow_placement/rec-0: kept" in err and "[6/6]" in err  # a line per episode
    human = LeRobotSource(out / TASK / "human", image_size=32, cache_dir=tmp_path / "cache")
    robot = LeRobotSource(out / TASK / "robot", image_size=32, cache_dir=tmp_path / "cache")
    direct = [
        align_human_episode(d / "rec" / f"take_000{i}.hdf5", video=d / "rec" / f"take_000{i}.mp4") for i in (0, 1)
    ]
    assert list(human.ep_len) == [len(e) for e in direct] and all(len(e) >= 55 for e in direct)
    np.testing.assert_array_equal(human.actions, np.concatenate([e.actions for e in direct]).astype(np.float32))
    assert set(human.source) == {"human"} and set(robot.source) == {"robot"}
    rows = _episodes(out / TASK / "human")
    assert [(r["scene_style"], r["trial_seed"], r["view"], r["depth"]) for r in rows] == [
        ("rec", 0, "raw", None),
        ("rec", 1, "raw", None),
    ]
    one = align_robot_hdf5_episode(d / "official" / "episode_0.hdf5")
    assert list(robot.ep_len) == [100]
    np.testing.assert_array_equal(robot.actions, one.actions.astype(np.float32))
    assert np.asarray(robot.frames).shape == (100, 32, 32, 3)
    summary = json.loads((out / "summary.json").read_text())["tasks"][TASK]
    assert summary["ok"] == {"robot": 1, "human": 2} and summary["frames"]["human"] == int(human.ep_len.sum())
    why = {f["episode"]: f["reason"] for f in summary["failures"]}
    assert "body_lost" in why["human/rec-2"] and "--allow-qa" in why["human/rec-2"]
    assert why["human/rec-3"].startswith("missing video") and why["robot/official-1"].startswith("too short")
    assert [e["episode"] for e in summary["errors"]] == ["human/rec-4"] and "not saved" in summary["errors"][0]["error"]
    info = (out / TASK / "human" / "meta" / "info.json").stat().st_mtime_ns

    assert _ingest(d, out, "--view", "raw") == 1  # the rerun reuses every episode and both exports
    err = capsys.readouterr().err
    assert err.count("already ingested") == 6 and "kept out (too short" in err
    assert (out / TASK / "human" / "meta" / "info.json").stat().st_mtime_ns == info
    assert json.loads((out / "summary.json").read_text())["tasks"][TASK]["ok"] == summary["ok"]

    # a take kept out for its QA is ingested once its problem is accepted
    assert _ingest(d, out, "--view", "raw", "--allow-qa", "body_lost") == 1
    assert len(_episodes(out / TASK / "human")) == 3


def test_view_aligned_with_recorded_depth_uses_the_take_s_camera(recordings, tmp_path, capsys):
    d, out = recordings, tmp_path / "ds"
    rec = tmp_path / "rec"
    rec.mkdir()
    for f in (
        "take_0000.hdf5",
        "take_0000.mp4",
        "take_0000.mp4.timestamps.txt",
        "take_0001.hdf5",
        "take_0001.mp4",
        "take_0001.mp4.timestamps.txt",
    ):
        shutil.copy(d / "rec" / f, rec / f)
    n = len(np.loadtxt(rec / "take_0000.mp4.timestamps.txt"))
    (rec / "take_0000.depth").mkdir()
    for i in range(n):  # a wall 2 m ahead
        np.save(rec / "take_0000.depth" / f"{i:06d}.npy", np.full((48, 64), 2.0, np.float32))
    rc = cli_main(["dataset", "ingest", "--task", TASK, "--human", str(rec), "--out", str(out), "--depth", "file"])
    assert rc == 1  # take 1 has no depth folder: an error, tried again by the next run
    summary = json.loads((out / "summary.json").read_text())["tasks"][TASK]
    assert summary["errors"][0]["episode"] == "human/rec-1" and "no depth folder" in summary["errors"][0]["error"]
    assert not (out / TASK / "episodes" / "human" / "rec-1" / "outcome.json").exists()
    rows = _episodes(out / TASK / "human")
    assert [(r["view"], r["depth"]) for r in rows] == [("aligned", "file")]
    direct = align_human_episode(rec / "take_0000.hdf5", video=rec / "take_0000.mp4")
    src = LeRobotSource(out / TASK / "human", image_size=32, cache_dir=tmp_path / "cache")
    np.testing.assert_array_equal(src.actions, direct.actions.astype(np.float32))
    # the same take raw: the view is part of the episode; ingesting it otherwise is reported, not mixed
    capsys.readouterr()
    assert cli_main(["dataset", "ingest", "--task", TASK, "--human", str(rec), "--out", str(out), "--view", "raw"]) == 1
    assert "ingested before with other settings (depth, view)" in capsys.readouterr().err


def test_bad_folders_and_names_are_refused_in_one_line(recordings, tmp_path, capsys):
    d = recordings
    (tmp_path / "empty").mkdir()
    cases = [
        (["--task", "pillow_placment", "--human", str(d / "rec")], "did you mean 'pillow_placement'"),
        (["--task", TASK, "--human", str(tmp_path / "empty"), "--view", "raw"], "the folder is empty"),
        (["--task", TASK, "--robot", str(d / "rec")], "holds human takes"),
        (["--task", TASK, "--human", str(d / "official"), "--view", "raw"], "pass its folder with --robot"),
        (["--task", TASK, "--robot", str(tmp_path)], "neither a teleop session"),
        (["--task", TASK, "--robot", str(tmp_path / "nope")], "no such folder"),
        (["--task", TASK], "nothing to ingest"),
    ]
    try:
        import moge  # noqa: F401
    except ImportError:
        cases.append((["--task", TASK, "--human", str(d / "rec")], "pip install git+https://github.com/microsoft/MoGe"))
    for argv, msg in cases:
        assert cli_main(["dataset", "ingest", *argv, "--out", str(tmp_path / "ds")]) == 2, argv
        err = capsys.readouterr().err.strip()
        assert msg in err and err.count("\n") == 0, (argv, err)
