"""scripts/eval_paths.py: where the robot went in an eval's trials, against the goal site of each
trial's own scene (a real task scene file; the trajectories are written here, with known walks)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from egohumanoid.paths import REPO_ROOT
from egohumanoid.tasks.scene import write_task_scene

SCRIPT = REPO_ROOT / "scripts" / "eval_paths.py"
sys.path.insert(0, str(REPO_ROOT / "scripts"))
import eval_paths  # noqa: E402


def _eval_dir(tmp_path, walks):
    """An eval folder whose trial k walks ``walks[k]`` of the way to its scene's bed_front, straight."""
    d = tmp_path / "eval"
    lines = []
    for k, frac in enumerate(walks):
        run = d / "runs" / "p" / f"{k:04d}"
        run.mkdir(parents=True)
        scene = write_task_scene(run, "pillow_placement", "lab", 11 + k)
        start, goal, _ = eval_paths.scene_goal(scene, None)
        t = np.arange(0, 20.0, 0.02)
        s = np.clip((t - 1.0) / 8.0, 0, 1) * frac  # walks from 1 s to 9 s
        xy = start[:2] + s[:, None] * (goal - start[:2])
        traj = np.zeros((len(t), 13))
        traj[:, 0], traj[:, 1:3] = t + 100.0, xy
        np.save(run / "trajectory.npy", traj)
        lines.append(
            json.dumps(
                {
                    "index": k,
                    "style": "lab_bed",
                    "success": frac == 1.0,
                    "ended": "success",
                    "scene_file": str(scene),
                    "run_dir": str(run),
                    "final_base": [*xy[-1], 0.0],
                    "t_end_s": 20.0,
                    "error": None,
                }
            )
        )
    (d / "trials.jsonl").write_text("\n".join(lines) + "\n")
    return d


def test_walks_towards_the_goal_are_measured_in_the_start_frame(tmp_path):
    d = _eval_dir(tmp_path, [1.0, 1.0, 0.25, 0.0])
    r = eval_paths.analyse(d)
    full, quarter, still = r["trials"][0], r["trials"][2], r["trials"][3]
    assert full["end_to_goal_m"] < 1e-6 and full["path_m"] == pytest.approx(full["start_to_goal_m"], rel=1e-6)
    np.testing.assert_allclose(full["displacement_in_start_frame"], full["goal_in_start_frame"], atol=1e-9)
    assert full["goal_in_start_frame"][0] > 1.0  # the bed is ahead of the robot's start
    assert quarter["path_m"] == pytest.approx(0.25 * quarter["start_to_goal_m"], rel=1e-6)
    assert full["first_move_s"] == pytest.approx(1.0, abs=0.05) and full["last_move_s"] == pytest.approx(9.0, abs=0.05)
    assert still["first_move_s"] is None and still["path_m"] == 0.0
    s = r["summary"]
    assert s["success"] == 2 and s["walked_over_1m"] == 2 and s["heading_cos_median"] == pytest.approx(1.0)

    out = subprocess.run(
        [sys.executable, str(SCRIPT), f"walk={d}", "--json", str(tmp_path / "p.json")], capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    assert "| walk | 2/4 |" in out.stdout and json.loads((tmp_path / "p.json").read_text())["walk"]["summary"] == s


def test_bad_input_says_what_to_fix(tmp_path):
    out = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path)], capture_output=True, text=True)
    assert out.returncode == 2 and "LABEL=EVAL_DIR" in out.stderr
    out = subprocess.run([sys.executable, str(SCRIPT), f"x={tmp_path}"], capture_output=True, text=True)
    assert out.returncode == 1 and "not an eval output folder" in out.stderr
    d = _eval_dir(tmp_path, [1.0])
    with pytest.raises(ValueError, match="no site nowhere"):
        eval_paths.analyse(d, site="nowhere")
