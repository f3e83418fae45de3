"""``--policy vla:CHECKPOINT`` drives the closed loop: a local VLA overfit on walking episodes,
run lock-step through the real controller and fake G1, walks, through the same chunk path as
every policy (chunks accepted, none rejected), with its inference time in the run's report."""

from __future__ import annotations

import time

import numpy as np
import pytest

from egohumanoid.deploy.launcher import Launcher
from egohumanoid.deploy.report import build_report

pytestmark = [pytest.mark.integration, pytest.mark.slow]


def test_overfit_walking_policy_walks_in_the_sim(run_spec, tmp_path):
    from egohumanoid.cli import main as cli_main
    from egohumanoid.learn.toy import write_toy_dataset

    ds = write_toy_dataset(tmp_path / "walk", "robot", ["walk forward"], 2, 40)
    train = tmp_path / "train"
    assert cli_main(["train", "--config", "tiny", "--dataset", str(ds), "--set", "steps=40", "--out", str(train)]) == 0

    run = run_spec(policy=f"vla:{train}", lockstep=True, duration_s=3.0, prompt="walk forward")
    with Launcher(run) as la:
        la.start()
        t0 = time.monotonic()
        while not la.sim_done():
            la.check()
            assert time.monotonic() - t0 < 180, "simulator not done in time"
            time.sleep(0.05)
    rep = build_report(run.run_dir, run.suffix, {"lockstep": True, "policy": run.policy})
    ctl = rep["controller"]
    assert ctl["chunks_accepted"] >= 40 and ctl["chunks_rejected"] == 0, ctl
    client = rep["client"][0]
    assert client["policy"].startswith("vla:") and client["chunks"] == ctl["chunks_accepted"]
    assert client["prompt"] == "walk forward" and client["rejected_total"] == 0
    assert rep["latency"]["inference_ms"][0]["n"] == client["chunks"]
    assert rep["latency"]["inference_ms"][0]["p50"] > 0
    # the training episodes walk forward (vx bin +1 = 0.2 m/s): the robot walked, straight
    base = rep["final_base"]
    assert base["pos"][0] > 0.25, base
    assert abs(base["pos"][1]) < 0.05 and abs(base["yaw_rad"]) < 0.05, base
    assert np.isfinite(client["inference_ms"]["max"])
