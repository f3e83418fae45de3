"""``egohumanoid train``: configs, an overfit that drives the loss down, exact resume, torchrun DDP."""

from __future__ import annotations

import csv
import os
import subprocess
import sys

import numpy as np
import pytest
from safetensors.torch import load_file

from egohumanoid import spec
from egohumanoid.cli import main as cli_main
from egohumanoid.learn.toy import toy_frames, write_toy_dataset
from egohumanoid.learn.train_cli import build_config


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp("learn_train")
    robot = write_toy_dataset(root / "robot", "robot", ["walk forward", "turn left"], 1, 30)
    human = write_toy_dataset(root / "human", "human", ["turn left", "walk forward"], 1, 30, seed=1)
    return robot, human, root / "cache"


def _rows(run) -> list[dict]:
    with open(run / "train_log.csv") as f:
        return list(csv.DictReader(f))


def _sets(data, *extra) -> list[str]:
    robot, human, cache = data
    args = ["--dataset", str(robot), "--dataset", str(human), "--set", f"cache_dir={cache}"]
    for e in extra:
        args += ["--set", e]
    return args


def test_config_registry_suggests_and_overrides():
    with pytest.raises(ValueError, match="did you mean 'cotrain'"):
        build_config("cotrian", [], [])
    cfg = build_config("cotrain", ["ratio=[2,1]", "batch_size=9", "model.image_size=64"], ["/data/a"])
    assert cfg.ratio == (2, 1) and cfg.batch_size == 9 and cfg.model.image_size == 64
    assert cfg.datasets == ("/data/a",)
    assert cfg.weight_decay == 1e-10 and cfg.clip_grad_norm == 1.0  # the paper's
    from egohumanoid.config import ConfigError

    with pytest.raises(ConfigError, match="did you mean 'batch_size'"):
        build_config("cotrain", ["batch_sise=4"], [])


def test_learning_rate_warms_up_then_decays_by_cosine():
    from egohumanoid.learn.configs import get_config
    from egohumanoid.learn.optim import lr_at

    cfg = get_config("cotrain")
    lrs = np.array([lr_at(cfg, k) for k in range(cfg.steps)])
    w = cfg.warmup_steps
    assert np.all(np.diff(lrs[:w]) > 0) and lrs[w - 1] == pytest.approx(cfg.lr)
    assert np.all(np.diff(lrs[w:]) <= 1e-15) and lrs[-1] == pytest.approx(cfg.lr * cfg.final_lr_ratio, rel=1e-3)
    mid = w + (cfg.steps - w) // 2
    assert lrs[mid] == pytest.approx(cfg.lr * (cfg.final_lr_ratio + 1) / 2, rel=1e-2)


def test_cli_errors_are_clear(data, tmp_path, capsys):
    assert cli_main(["train", "--config", "tiny", "--out", str(tmp_path / "r")]) == 2
    assert "no datasets" in capsys.readouterr().err
    assert (
        cli_main(
            ["train", "--config", "tiny", *_sets(data, "batch_size=7", "ratio=[1,1]"), "--out", str(tmp_path / "r")]
        )
        == 2
    )
    assert "cannot be split exactly 1:1" in capsys.readouterr().err


def test_overfit_drives_the_loss_down_and_the_policy_does_what_it_was_shown(data, tmp_path):
    run = tmp_path / "overfit"
    assert cli_main(["train", "--config", "tiny", *_sets(data, "ratio=[1,1]", "steps=80"), "--out", str(run)]) == 0
    rows = _rows(run)
    loss = np.array([float(r["loss"]) for r in rows])
    assert int(rows[-1]["step"]) == 80
    assert loss[-3:].mean() < 0.35 * loss[0], loss
    assert float(rows[-1]["robot_epochs"]) == pytest.approx(80 * 4 / 60, abs=1e-3)
    assert (run / "loss.png").stat().st_size > 1000
    ck = run / "checkpoints" / "step_000080"
    assert {p.name for p in ck.iterdir()} == {
        "model.safetensors",
        "train_state.safetensors",
        "config.json",
        "norm_stats.json",
        "meta.json",
    }

    from egohumanoid.policy.base import Observation
    from egohumanoid.policy.registry import make_policy

    pol = make_policy(f"vla:{run}")
    for task, dim in (("walk forward", spec.LOCOMOTION.start), ("turn left", spec.LOCOMOTION.start + 2)):
        img = toy_frames(task, 30, "robot", seed=0 if task == "walk forward" else 1)[0]
        chunk = pol.infer(Observation(timestamp_us=1, seq=0, image=img, instruction=task))
        spec.validate_actions(chunk)
        assert chunk.shape == (spec.CHUNK_LENGTH, spec.ACTION_DIM)
        assert (chunk[:30, dim] == 1).mean() > 0.9, task  # the 30 steps it was shown (the rest was padding)
        assert set(pol.last_timing_ms) >= {"preprocess", "vision_text", "flow", "discrete", "total"}


def test_n_steps_plus_resume_n_steps_equals_2n_steps(data, tmp_path):
    common = _sets(data, "ratio=[1,1]", "steps=16", "save_every=100", "ema_decay=0.99")
    full, split = tmp_path / "full", tmp_path / "split"
    assert cli_main(["train", "--config", "tiny", *common, "--out", str(full)]) == 0
    assert cli_main(["train", "--config", "tiny", *common, "--out", str(split), "--until", "8"]) == 0
    assert sorted(p.name for p in (split / "checkpoints").iterdir()) == ["step_000008"]
    assert cli_main(["train", "--config", "tiny", *common, "--out", str(split)]) == 2  # refuses to overwrite
    assert cli_main(["train", "--config", "tiny", *common, "--out", str(split), "--resume"]) == 0
    a = load_file(str(full / "checkpoints" / "step_000016" / "train_state.safetensors"))
    b = load_file(str(split / "checkpoints" / "step_000016" / "train_state.safetensors"))
    assert a.keys() == b.keys() and any(k.startswith("ema.") for k in a) and any(k.startswith("opt.") for k in a)
    diff = [k for k in a if not (a[k] == b[k]).all()]
    assert not diff, diff[:5]
    assert [r["loss"] for r in _rows(full)] == [r["loss"] for r in _rows(split)]


def test_the_fast_step_follows_the_reference_loss_curve(data, tmp_path):
    """fast_step (learn/kernels.py, fused AdamW, foreach EMA) against the code it replaced: the same
    run, the same losses to float rounding (which grows a little over the steps, as any change of
    summation order does)."""
    common = _sets(data, "ratio=[1,1]", "steps=12", "log_every=1", "precision=fp32", "ema_decay=0.99")
    fast, ref = tmp_path / "fast", tmp_path / "ref"
    assert cli_main(["train", "--config", "tiny", *common, "--out", str(fast)]) == 0
    assert cli_main(["train", "--config", "tiny", *common, "--set", "fast_step=false", "--out", str(ref)]) == 0
    a = np.array([float(r["loss"]) for r in _rows(fast)])
    b = np.array([float(r["loss"]) for r in _rows(ref)])
    assert len(a) == len(b) == 12 and b[-1] < 0.8 * b[0]
    np.testing.assert_allclose(a, b, rtol=1e-3)


@pytest.mark.slow
def test_torchrun_two_processes_follow_the_one_process_loss_curve(data, tmp_path):
    common = [
        "--config",
        "tiny",
        *_sets(data, "ratio=[1,1]", "steps=12", "log_every=1", "precision=fp32", "batch_size=8"),
    ]
    one, two = tmp_path / "one", tmp_path / "two"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    for k in ("WORLD_SIZE", "RANK", "LOCAL_RANK", "MASTER_ADDR", "MASTER_PORT"):
        env.pop(k, None)
    r1 = subprocess.run(
        [sys.executable, "-m", "egohumanoid.cli", "train", *common, "--out", str(one)],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r1.returncode == 0, r1.stderr[-2000:]
    r2 = subprocess.run(
        [
            sys.executable,
            "-m",
            "torch.distributed.run",
            "--standalone",
            "--nproc_per_node",
            "2",
            "-m",
            "egohumanoid.cli",
            "train",
            *common,
            "--out",
            str(two),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r2.returncode == 0, r2.stderr[-3000:]
    import json

    assert json.loads((two / "summary.json").read_text())["processes"] == 2
    l1 = np.array([float(r["loss"]) for r in _rows(one)])
    l2 = np.array([float(r["loss"]) for r in _rows(two)])
    assert len(l1) == len(l2) == 12
    assert np.allclose(l1, l2, rtol=2e-3, atol=1e-4), np.c_[l1, l2]
    assert l1[-1] < l1[0]
