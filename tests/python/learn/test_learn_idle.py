"""Waiting frames are left out of the training samples (learn/idle.py), and why it matters: a policy
trained on a demonstration that waits at its start learns to wait there for ever."""

from __future__ import annotations

import numpy as np
import pytest

from egohumanoid import spec
from egohumanoid.learn.idle import IdleFilter, idle_actions, sample_mask

VX = spec.LOCOMOTION.start


def _episode() -> np.ndarray:
    """10 waiting, 20 walking, 15 standing, a gripper opening, 9 of arm motion, 5 at rest."""
    a = spec.empty_actions(60)
    a[:, spec.GRIPPER] = 1.0
    a[10:30, VX] = 1.0
    a[45:, spec.GRIPPER] = 0.0  # frame 45 opens the hands: a change
    a[46:55, spec.LEFT_WRIST.start] = 0.002  # 2 mm per step
    a[:10, spec.LEFT_WRIST.start] = 5e-5  # below eps: still idle (FK noise of a standing arm)
    return a


def test_idle_actions_move_nothing():
    idle = idle_actions(_episode(), 1e-4)
    assert idle[:10].all() and not idle[10:30].any() and idle[30:45].all()
    assert not idle[45] and not idle[46:55].any() and idle[55:].all()


def test_a_waiting_start_is_dropped_whole_other_waits_keep_their_first_frames():
    a = _episode()
    keep = sample_mask(np.concatenate([a, a]), np.array([0, 60]), np.array([60, 60]), IdleFilter(1e-4, 6))
    for s in (0, 60):  # per episode: the second starts waiting again
        k = keep[s : s + 60]
        assert not k[:10].any()  # the start: all of it
        assert k[10:36].all() and not k[36:45].any()  # walking + 6 coasting frames kept, the wait dropped
        assert k[45:61].all() if s else k[45:55].all()
        assert k[55:60].all()  # a 5-frame rest at the end is under keep_frames
    with pytest.raises(ValueError, match=">= 0"):
        sample_mask(a, np.array([0]), np.array([60]), IdleFilter(1e-4, -1))


def _waiting_dataset(root, wait: int = 12, walk: int = 30, go: bool = True):
    """Episodes that wait ``wait`` frames on a static image, then walk (the image changes from the
    second walking frame on: the base lags the command), as the sim's demonstrations do; with
    ``go=False`` they never move at all."""
    from egohumanoid.formats.lerobot import ExportItem, write_lerobot
    from egohumanoid.learn.toy import toy_frames

    items = []
    for e in range(2):
        moving = toy_frames("walk forward", walk, "robot", seed=e)
        frames = np.concatenate([np.repeat(moving[:1], wait, axis=0), moving])
        a = spec.empty_actions(wait + walk)
        a[wait:, VX] = 1.0 if go else 0.0
        items.append(
            ExportItem(
                actions=a, task="walk forward", source="robot", frames=lambda f=frames: iter(f), name=f"wait-{e}"
            )
        )
    return write_lerobot(items, root, force=True)


def _first_step_vx(run, ds, cache) -> list[float]:
    from egohumanoid.learn.data import LeRobotSource
    from egohumanoid.policy.base import Observation
    from egohumanoid.policy.vla import VlaPolicy

    pol = VlaPolicy(str(run))
    src = LeRobotSource(ds, 224, cache_dir=cache)
    out = []
    for e in range(2):
        img = np.asarray(src.frames[int(src.ep_start[e])])
        chunk = pol.infer(Observation(timestamp_us=0, seq=e, image=img, instruction="walk forward"))
        out.append(float(chunk[0, VX]))
    return out


@pytest.mark.parametrize("idle_filter, want", [(True, 1.0), (False, 0.0)])
def test_a_policy_trained_on_a_waiting_start_starts_only_without_the_wait(tmp_path, idle_filter, want):
    from egohumanoid.cli import main as cli_main

    ds = _waiting_dataset(tmp_path / "wait")
    run = tmp_path / f"run-{idle_filter}"
    assert (
        cli_main(
            [
                "train",
                "--config",
                "tiny",
                "--dataset",
                str(ds),
                "--set",
                f"cache_dir={tmp_path / 'c'}",
                "--set",
                "steps=200",
                "--set",
                f"idle_filter={str(idle_filter).lower()}",
                "--out",
                str(run),
            ]
        )
        == 0
    )
    import json

    summary = json.loads((run / "summary.json").read_text())
    assert summary["idle_frames_dropped"]["robot"] == (24 if idle_filter else 0)
    assert summary["robot_frames"] == 84 - summary["idle_frames_dropped"]["robot"]
    # on the start image: with the wait in the samples 12 of its 13 frames say "keep still"
    assert _first_step_vx(run, ds, tmp_path / "c224") == [want, want]


def test_a_dataset_that_only_waits_says_so(tmp_path):
    from egohumanoid.learn.data import DatasetError, TrainingData

    ds = _waiting_dataset(tmp_path / "still", wait=5, walk=5, go=False)
    with pytest.raises(DatasetError, match="idle_filter=false"):
        TrainingData([ds], 32, 50, 512, 16, cache_dir=tmp_path / "c", idle=IdleFilter())
    d = TrainingData([ds], 32, 50, 512, 16, cache_dir=tmp_path / "c")  # no filter: every frame a sample
    assert len(d.pools["robot"]) == 20 and d.idle_dropped == {"robot": 0, "human": 0}


def test_compressed_windows_skip_the_waits(tmp_path):
    """With idle_compress the dropped idle frames also leave the windows: the frame where the robot
    has come to rest (the last kept coasting frame) is labelled with the motion that follows the wait,
    never with the wait, so a policy that sees that image acts instead of standing for ever."""
    from egohumanoid.formats.lerobot import ExportItem, write_lerobot
    from egohumanoid.learn.data import TrainingData
    from egohumanoid.learn.toy import toy_frames

    a = _episode()
    frames = toy_frames("walk forward", len(a), "robot", seed=0)
    item = ExportItem(actions=a, task="walk forward", source="robot", frames=lambda: iter(frames), name="e")
    root = write_lerobot([item], tmp_path / "ds")
    filt = IdleFilter(1e-4, 6)
    plain = TrainingData([root], 32, 50, 512, 16, cache_dir=tmp_path / "c1", idle=filt)
    comp = TrainingData([root], 32, 50, 512, 16, cache_dir=tmp_path / "c2", idle=filt, idle_compress=True)
    assert np.array_equal(plain.pools["robot"].frame, comp.pools["robot"].frame)  # the same samples
    src_p, src_c = plain.sources[0], comp.sources[0]
    w_p, _ = src_p.window(35, 50)  # the 6th coasting frame (frames 30-35 kept, 36-44 dropped)
    w_c, pad = src_c.window(35, 50)
    assert np.array_equal(w_p[:10], a[35:45])  # uncompressed: nine more frames of waiting first
    assert np.array_equal(w_c[0], a[35]) and np.array_equal(w_c[1:11], a[45:55])  # then the hands open
    assert not pad[:16].any() and pad[16:].all()  # frame 35 and the 15 frames 45-59, then padding
    # before the wait: the walk's windows run on past it the same way
    w_c, _ = src_c.window(28, 50)
    assert np.array_equal(w_c[:8], a[28:36]) and np.array_equal(w_c[8:18], a[45:55])
    # the start run (dropped whole) is not in any kept frame's window: windows only look ahead
    assert np.array_equal(src_c.window(10, 50)[0][:26], a[10:36])
