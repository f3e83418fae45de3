"""The smoke plan end to end (config/experiments/smoke.yaml: a real dataset build of 2 robot + 2 human
Trash Disposal episodes, two tiny trainings, selection, 2 x 20 lab trials of 1 s), then the same
plan killed mid-training and mid-eval and run again: the same results.json (lock-step simulation,
fp32 training resumed exactly), with status and report on the partly finished plan in between.

About 300 CPU-s in all (docs/results/smoke/README.md), so slow and integration."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from egohumanoid.sim.config import load_sim_config
from egohumanoid.sim.scenes import model_path

pytestmark = [
    pytest.mark.slow,
    pytest.mark.integration,
    pytest.mark.skipif(not model_path(load_sim_config()).exists(), reason="robot model not generated"),
]

CMD = [sys.executable, "-m", "egohumanoid.cli", "experiment"]


def _cli(*args, check=True, timeout=3600):
    r = subprocess.run(
        [*CMD, *args], capture_output=True, text=True, timeout=timeout, env=dict(os.environ, MUJOCO_GL="egl")
    )
    if check:
        assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-4000:]
    return r


def _start(data: Path, *args) -> subprocess.Popen:
    return subprocess.Popen(
        [*CMD, "run", "smoke", "--data-dir", str(data), *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # its own process group: the kill takes every process it started
        env=dict(os.environ, MUJOCO_GL="egl"),
    )


def _kill_when(p: subprocess.Popen, cond, what: str, limit_s: float = 1800) -> None:
    t0 = time.monotonic()
    while not cond():
        assert p.poll() is None, f"the run ended (status {p.returncode}) before {what}"
        assert time.monotonic() - t0 < limit_s, f"no {what} after {limit_s} s"
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGKILL)  # the hardest interruption: nothing cleans up
    p.wait(timeout=60)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The smoke plan run once per test session: under pytest-xdist the workers share it (the folder
    above each worker's base temp, a lock; the pattern pytest-xdist documents), so it runs once."""
    import fcntl

    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent
    data, log = root / "experiment_smoke" / "A", root / "experiment_smoke" / "run.stderr"
    data.parent.mkdir(parents=True, exist_ok=True)
    with open(root / "experiment_smoke.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not log.exists():
            log.write_text(_cli("run", "smoke", "--data-dir", str(data), "--budget", "1").stderr)
    return data, json.loads((data / "plans" / "smoke" / "results.json").read_text()), log.read_text()


def test_the_smoke_plan_end_to_end(uninterrupted, tmp_path):
    data, res, err = uninterrupted
    assert err.index("estimated cost") < err.index("[1/7] dataset/trash"), "the estimate comes first"
    runs = {r["run"]: r for r in res["runs"]}
    assert set(runs) == {"robot_only-seed0", "cotrain-seed0"}
    ro, co = runs["robot_only-seed0"], runs["cotrain-seed0"]
    assert ro["train"]["steps"] == co["train"]["steps"] == 60
    assert ro["train"]["human_frames"] == 0 and co["train"]["human_frames"] > 0
    assert co["train"]["batch_robot_human"] == [4, 4] and ro["train"]["batch_robot_human"] == [8, 0]
    assert [c["step"] for c in ro["selection"]["candidates"]] == [40, 60], "the kept checkpoints, one rule"
    a, b = ro["evals"]["lab"], co["evals"]["lab"]
    assert a["trials"] == b["trials"] == 20 and a["time_limit_s"] == 1.0
    assert [t["trial_seed"] for t in a["per_trial"]] == [t["trial_seed"] for t in b["per_trial"]], "paired starts"
    cmp = res["comparisons"][0]["tasks"][0]
    assert cmp["pairs"] == 20 and cmp["verdict"] in ("reproduced", "contradicted", "inconclusive")
    assert 0 <= cmp["p"] <= cmp["p_holm"] <= 1
    cpu = res["compute"]["cpu_hours"]
    assert all(cpu[k] > 0 for k in ("dataset", "train", "select", "eval")) and cpu["total"] > 0
    rates = json.loads((data / "rates.json").read_text())
    assert set(rates) == {"robot_episode", "human_episode", "train_sample", "eval_trial_s"}
    st = json.loads(_cli("status", "smoke", "--data-dir", str(data), "--json").stdout)
    assert st["est_left_cpu_h"] == 0 and all(k["left"] == 0 for k in st["kinds"].values())
    out = tmp_path / "report"
    _cli("report", "smoke", "--data-dir", str(data), "--out", str(out))
    md = (out / "README.md").read_text()
    assert "## Claims" in md and "trash_disposal | robot_only | robot_only" in md and "0.59" in md
    assert (out / "fig4.png").stat().st_size > 5000 and (out / "table1.md").exists()
    assert json.loads((out / "results.json").read_text())["runs"] == res["runs"]
    again = _cli("run", "smoke", "--data-dir", str(data))  # all done: nothing runs again
    assert "[1/" not in again.stderr and "all 7 stages done" in again.stderr


def test_killed_mid_training_and_mid_eval_the_rerun_gives_the_same_results(uninterrupted, tmp_path):
    """Only the robot-only cell (``--cells``: the resume paths are the same for every cell, and the
    suite's time is short): its run, killed twice, ends with the uninterrupted run's results."""
    a_data, a_res, _ = uninterrupted
    data = tmp_path / "B"
    shutil.copytree(a_data / "datasets", data / "datasets")  # a finished dataset is reused, not rebuilt
    pd = data / "plans" / "smoke"
    train = pd / "runs" / "robot_only-seed0" / "train"
    p = _start(data, "--cells", "robot_only")
    _kill_when(p, lambda: (train / "checkpoints" / "step_000020").is_dir(), "the first checkpoint")
    assert not (train / "summary.json").exists(), "killed mid-training"
    st = json.loads(_cli("status", "smoke", "--data-dir", str(data), "--json").stdout)
    assert st["running"] is None and st["kinds"]["dataset"]["done"] == 1 and st["kinds"]["train"]["done"] == 0
    assert st["kinds"]["eval"]["left"] == 2 and st["est_left_cpu_h"] > 0
    part = tmp_path / "partial"
    _cli("report", "smoke", "--data-dir", str(data), "--out", str(part))
    assert "**Partly run**: 0 of 2 runs finished" in (part / "README.md").read_text()
    jsonl = pd / "runs" / "robot_only-seed0" / "eval" / "lab" / "trials.jsonl"
    p = _start(data, "--cells", "robot_only")
    _kill_when(p, lambda: jsonl.exists() and jsonl.read_text().count("\n") >= 1, "a finished eval trial")
    assert jsonl.read_text().count("\n") < 20, "killed mid-eval"
    _cli("run", "smoke", "--data-dir", str(data), "--cells", "robot_only")
    logs = pd / "logs"
    assert "--resume" in (logs / "train_robot_only-seed0.log").read_text(), "the cut-off training resumed"
    assert "resuming" in (logs / "eval_robot_only-seed0_lab.log").read_text(), "the cut-off eval resumed"
    stages = {r["stage"] for r in json.loads((pd / "results.json").read_text())["compute"]["stages"]}
    assert "dataset" not in stages, "the copied dataset was not rebuilt"
    b_res = json.loads((pd / "results.json").read_text())
    only = lambda res: [r for r in res["runs"] if r["run"] == "robot_only-seed0"]  # noqa: E731
    assert only(b_res) == only(a_res) and len(only(a_res)) == 1


def test_the_view_ablation_s_raw_frames_are_the_build_s_human_episodes_re_exported(uninterrupted, tmp_path):
    """A raw-view dataset (human_view: raw): the smoke build's kept human episodes exported again by
    `egohumanoid export lerobot --episode-tags`: same episodes, tags and actions, other frames."""
    import dataclasses

    import numpy as np

    from egohumanoid.experiment import cost
    from egohumanoid.experiment.plan import load_plan
    from egohumanoid.experiment.run import _run_one
    from egohumanoid.experiment.stages import RawHumanStage, dataset_dir
    from egohumanoid.learn.data import LeRobotSource

    data, _, _ = uninterrupted
    ds = load_plan("smoke").datasets["trash"]
    src = dataset_dir(data, ds)
    raw = RawHumanStage(
        "dataset", "dataset/raw", tmp_path / "raw", ds=dataclasses.replace(ds, human_view="raw"), source=src
    )
    assert not raw.done()
    _run_one(raw, tmp_path / "raw.log", cost.Rates(tmp_path), cost.Ledger(tmp_path / "ledger.jsonl"), "")
    assert raw.done()
    a = LeRobotSource(src / "trash_disposal" / "human", 32, cache_dir=tmp_path / "c")
    b = LeRobotSource(tmp_path / "raw" / "trash_disposal" / "human", 32, cache_dir=tmp_path / "c")
    tags = lambda s: [(e["scene_style"], e["trial_seed"], e["task_name"]) for e in s.episodes]  # noqa: E731
    assert tags(a) == tags(b) and len(tags(b)) == 2
    assert np.array_equal(a.actions, b.actions), "the same labels"
    assert not np.array_equal(np.asarray(a.frames), np.asarray(b.frames)), "the raw head camera, not the aligned view"
