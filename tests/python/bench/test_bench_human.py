"""``egohumanoid bench human --json`` on one Trash Disposal episode: both recordings of the same episode,
their stages' CPU seconds, frames rendered, bytes and view quality (the figures themselves are the
benchmark's business: nothing here depends on timing)."""

from __future__ import annotations

import json

import pytest

from egohumanoid.cli import main as cli_main


@pytest.mark.slow
def test_bench_human_compares_both_recordings_of_the_same_episode(tmp_path, capsys):
    argv = ["bench", "human", "--json", "--task", "trash_disposal", "--episodes", "1", "--quality-frames", "3"]
    argv += ["--no-warmup", "--out", str(tmp_path)]
    assert cli_main(argv) == 0
    rep = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rep["baseline"] == "full" and set(rep["recordings"]) == {"full", "steps"}
    assert rep["same_actions"] is True  # one HDF5, one aligner: the recordings differ only in pixels
    assert rep["inpaint_pyramid_levels"] == {"full": 0, "steps": 1} and rep["llvmpipe_threads"] is not None
    full, steps = rep["episodes"]["full"][0], rep["episodes"]["steps"][0]
    assert (full["style"], full["trial_seed"]) == (steps["style"], steps["trial_seed"])
    assert full["video_hw"] == [360, 640] and steps["video_hw"] == [180, 320]
    assert full["frames_rendered"] == full["frames_simulated"] > 1.4 * full["steps"]  # 30 fps for 20 Hz steps
    assert steps["frames_rendered"] <= steps["steps"] and steps["steps"] == full["steps"]
    for e in (full, steps):
        assert set(e["cpu_s_per_stage"]) == {"generate", "align_actions", "align_view"}
        assert e["cpu_s"] > 0 and e["bytes"]["views_video"] > 0 and e["bytes"]["raw_recording"] > 0
    assert steps["bytes"]["raw_recording"] < full["bytes"]["raw_recording"]
    for k in ("full", "steps"):
        q = rep["quality"][k]
        assert q["frames"] == 3 and q["gain_db"] > 0 and 0 < q["ssim"] <= 1  # closer to the robot's view
    assert rep["speedup_vs_baseline"]["full"] == 1.0
    assert cli_main(["bench", "human", "--recordings", "steps,raw"]) == 2
    assert "--recordings" in capsys.readouterr().err
