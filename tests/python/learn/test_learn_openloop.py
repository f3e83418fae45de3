"""``python -m egohumanoid.learn.openloop``: a trained VLA against its training episodes, frame by frame."""

from __future__ import annotations

import json

import numpy as np
import pytest

from egohumanoid import spec
from egohumanoid.learn.openloop import integrate_path


def test_integrated_path_uses_the_spec_velocities():
    b = np.zeros((40, 3))
    b[:20, 0] = 1  # 1 s forward at 0.2 m/s
    b[20:, 2] = 1  # then 1 s turning left at 0.3 rad/s
    p = integrate_path(b)
    assert p.shape == (41, 3)
    assert p[20] == pytest.approx([0.2, 0.0, 0.0])
    assert p[-1] == pytest.approx([0.2, 0.0, 0.3])
    back = integrate_path(np.tile([-1.0, 0.0, 0.0], (20, 1)))
    assert back[-1][0] == pytest.approx(-0.1)  # backwards is slower (0.1 m/s)


def test_open_loop_report_of_an_overfit_policy(tmp_path, capsys):
    from egohumanoid.cli import main as cli_main
    from egohumanoid.learn.openloop import main
    from egohumanoid.learn.toy import write_toy_dataset

    ds = write_toy_dataset(tmp_path / "robot", "robot", ["walk forward", "turn left"], 1, 30)
    run = tmp_path / "run"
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
                "steps=60",
                "--out",
                str(run),
            ]
        )
        == 0
    )
    capsys.readouterr()
    assert main([str(run), str(ds), "--steps", "5", "--json", "--cache-dir", str(tmp_path / "c")]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["steps"] == 5 and len(rep["episodes"]) == 2
    walk, turn = rep["episodes"]
    assert walk["frames"] == turn["frames"] == 30
    assert walk["bins_exact"]["kept"] == turn["bins_exact"]["kept"] == 1.0, rep
    assert walk["bins_wrong_frames"] == [] and walk["gripper_exact"]["all"] == 1.0
    assert walk["path_end_pred_xy_yaw"] == pytest.approx([0.3, 0.0, 0.0], abs=1e-3)  # 30 steps at 0.2 m/s
    assert turn["path_end_pred_xy_yaw"][2] == pytest.approx(30 * 0.3 / spec.RATE_HZ, abs=1e-3)
    assert walk["path_max_gap_m"] < 1e-9
    # the summed deltas: the toy episodes do not move the arms or the height; demo and executed agree
    for e in (walk, turn):
        demo, run_ = e["integrated"]["delta_height_m"]
        assert demo == pytest.approx(0.0, abs=1e-6) and run_ == pytest.approx(demo, abs=0.02)
        assert len(e["integrated"]["left_xyz_m"][0]) == 3
    # --episodes: only that one, the same figures as in the whole report
    ep1 = turn["episode_index"]
    assert (
        main([str(run), str(ds), "--steps", "5", "--json", "--cache-dir", str(tmp_path / "c"), "--episodes", str(ep1)])
        == 0
    )
    (only,) = json.loads(capsys.readouterr().out)["episodes"]
    assert only == turn
    with pytest.raises(SystemExit):
        main([str(run), str(ds), "--cache-dir", str(tmp_path / "c"), "--episodes", "99"])
    assert "[99] not in" in capsys.readouterr().err


def test_executed_actions_are_what_the_blender_hands_out():
    """The open-loop check scores what the controller executes: a chunk's bins take over at overlap
    step 5 (the switch at the blend's midpoint) and its continuous dims blend in over 9 steps."""
    from egohumanoid.learn.openloop import executed_actions

    n, h = 30, spec.DELTA_HEIGHT
    chunks = np.zeros((n, spec.CHUNK_LENGTH, spec.ACTION_DIM), np.float32)
    chunks[:10, :, spec.LOCOMOTION.start] = 1.0  # walk forward ...
    chunks[:10, :, h] = -0.01  # ... while lowering 1 cm per step
    chunks[10:, :, h] = 0.01  # from frame 10 on every chunk says: stop, raise
    run = executed_actions(chunks)
    assert run.shape == (n, spec.ACTION_DIM)
    vx = run[:, spec.LOCOMOTION.start]
    assert np.all(vx[:15] == 1) and np.all(vx[15:] == 0)  # the stop is executed 5 steps after it is seen
    assert run[10, h] == pytest.approx(-0.01) and run[19, h] == pytest.approx(0.01)  # old, then new
    assert -0.01 < run[12, h] < 0.01 and np.all(np.diff(run[10:20, h]) >= -1e-7)  # a blend in between


def test_a_chunk_the_blender_rejects_is_dropped_as_the_controller_drops_it():
    """A chunk with a step beyond the chunk bounds (a wrist jump of 1 m) is rejected and counted; the plan
    before it goes on (the open-loop check ran into this with a trained model and stopped instead). A
    rejected first chunk leaves nothing to execute: a hold."""
    from egohumanoid.learn.openloop import executed_actions

    n, h = 12, spec.DELTA_HEIGHT
    chunks = np.zeros((n, spec.CHUNK_LENGTH, spec.ACTION_DIM), np.float32)
    chunks[:, :, h] = -0.01
    chunks[:, :, spec.GRIPPER] = 1.0
    bad = chunks.copy()
    bad[[0, 6], 3, spec.LEFT_WRIST.start] = 1.0  # 1 m in one step: far beyond the bound
    rejected: list = []
    run = executed_actions(bad, rejected=rejected)
    assert [t for t, _ in rejected] == [0, 6] and all(str(w) == "wrist_translation" for _, w in rejected)
    assert np.all(run[0] == 0), "no plan at step 0: a hold"
    np.testing.assert_array_equal(run[7:], executed_actions(chunks)[7:])  # chunk 6 dropped, chunk 5's plan went on
    assert np.all(np.abs(run[:, spec.LEFT_WRIST.start]) < 0.05)
