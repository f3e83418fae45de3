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
