"""Training data from LeRobot v2.1 datasets: frame cache, action windows with padding, pools by source."""

from __future__ import annotations

import json

import numpy as np
import pytest

from egohumanoid import spec
from egohumanoid.learn.data import DatasetError, LeRobotSource, TrainingData, delta_timestamps
from egohumanoid.learn.toy import toy_actions, toy_frames, write_toy_dataset


@pytest.fixture(scope="module")
def datasets(tmp_path_factory):
    root = tmp_path_factory.mktemp("learn_data")
    robot = write_toy_dataset(root / "robot", "robot", ["walk forward", "reach and grasp with the left hand"], 1, 30)
    human = write_toy_dataset(root / "human", "human", ["turn left"], 2, 20, seed=1)
    return robot, human


def test_delta_timestamps_are_openpis_action_window():
    d = delta_timestamps(50, 20.0)
    assert list(d) == ["action"] and len(d["action"]) == 50
    assert d["action"][0] == 0.0 and d["action"][-1] == pytest.approx(49 / 20)


def test_windows_repeat_the_last_action_and_flag_the_padding(datasets, tmp_path):
    src = LeRobotSource(datasets[0], 32, cache_dir=tmp_path)
    assert len(src) == 60 and list(src.ep_len) == [30, 30]
    want = toy_actions("reach and grasp with the left hand", 30)
    i = 30 + 5  # episode 1, frame 5
    a, pad = src.window(i, 50)
    assert a.shape == (50, spec.ACTION_DIM) and pad.shape == (50,)
    assert np.allclose(a[:25], want[5:], atol=1e-7)  # its own episode only, never the next one
    assert not pad[:25].any() and pad[25:].all()
    assert np.allclose(a[25:], want[-1], atol=1e-7)  # the last action repeated
    a0, pad0 = src.window(0, 50)
    assert np.allclose(a0[:30], toy_actions("walk forward", 30)) and pad0.sum() == 20


def test_frames_decoded_once_into_a_memory_map(datasets, tmp_path):
    first = LeRobotSource(datasets[0], 32, cache_dir=tmp_path)
    cache = sorted(tmp_path.glob("frames_32_*.u8"))
    assert len(cache) == 1 and cache[0].stat().st_size == 60 * 32 * 32 * 3
    assert isinstance(first.frames, np.memmap) and first.frames.shape == (60, 32, 32, 3)
    mtime = cache[0].stat().st_mtime_ns
    again = LeRobotSource(datasets[0], 32, cache_dir=tmp_path)
    assert cache[0].stat().st_mtime_ns == mtime  # not rebuilt
    assert np.array_equal(np.asarray(again.frames), np.asarray(first.frames))
    # the cached frame is the stored frame at training resolution, exactly (the export is lossless)
    import cv2

    truth = cv2.resize(toy_frames("walk forward", 30, "robot", seed=0)[10], (32, 32), interpolation=cv2.INTER_AREA)
    assert np.array_equal(first.frames[10], truth)
    LeRobotSource(datasets[0], 48, cache_dir=tmp_path)
    assert len(list(tmp_path.glob("frames_*.u8"))) == 2  # another resolution, another cache


def test_pools_by_source_and_batches(datasets, tmp_path):
    d = TrainingData(list(datasets), 32, 50, 512, 16, cache_dir=tmp_path)
    assert len(d.pools["robot"]) == 60 and len(d.pools["human"]) == 40
    assert d.tasks == sorted(["walk forward", "reach and grasp with the left hand", "turn left"])
    b = d.batch([("robot", np.array([0, 35])), ("human", np.array([3]))])
    assert b["images"].shape == (3, 32, 32, 3) and b["images"].dtype == np.uint8
    assert b["actions"].shape == (3, 50, 18) and b["action_is_pad"].shape == (3, 50)
    assert b["actions"][2, 0, spec.LOCOMOTION.start + 2] == 1  # the human sample turns
    assert not np.array_equal(b["tokens"][0], b["tokens"][2])  # different instructions


def test_not_a_dataset_says_what_to_give(tmp_path, datasets):
    with pytest.raises(DatasetError, match="export lerobot"):
        LeRobotSource(tmp_path, 32)
    bad = tmp_path / "v3"
    import shutil

    shutil.copytree(datasets[1], bad)
    info = json.loads((bad / "meta" / "info.json").read_text())
    (bad / "meta" / "info.json").write_text(json.dumps({**info, "codebase_version": "v3.0"}))
    with pytest.raises(DatasetError, match="need v2.1"):
        LeRobotSource(bad, 32)
    with pytest.raises(DatasetError, match="no datasets"):
        TrainingData([], 32, 50, 512, 16)


def test_perturbed_steps_are_never_samples_and_masked_in_every_window(tmp_path):
    """The operator's marked mistakes (the export's ``perturbed`` column): no sample starts on one,
    and every window that holds one masks it as it masks padding, so the loss learns the correction
    and never the mistake."""
    from egohumanoid.formats.lerobot import ExportItem, write_lerobot

    a = toy_actions("walk forward", 40)
    pert = np.zeros(40, bool)
    pert[10:15] = True
    frames = toy_frames("walk forward", 40, "robot", seed=0)
    item = ExportItem(
        actions=a, task="walk forward", source="robot", frames=lambda: iter(frames), name="p", perturbed=pert
    )
    root = write_lerobot([item], tmp_path / "ds")
    d = TrainingData([root], 32, 50, 512, 16, cache_dir=tmp_path / "c")
    assert d.perturbed_dropped["robot"] == 5
    assert not set(range(10, 15)) & set(d.pools["robot"].frame.tolist()) and len(d.pools["robot"]) == 35
    _, mask = d.sources[0].window(8, 50)
    assert not mask[:2].any() and mask[2:7].all() and not mask[7:32].any() and mask[32:].all()
    b = d.batch([("robot", np.array([8]))])
    assert b["action_is_pad"][0, 2:7].all()
    with pytest.raises(Exception, match="perturbed"):
        write_lerobot(
            [ExportItem(actions=a, task="t", source="robot", frames=lambda: iter(frames), perturbed=pert[:3])],
            tmp_path / "bad",
        )
