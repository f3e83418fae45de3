"""``egohumanoid bench train --json`` on the tiny config: both paths timed per part, their losses
step by step, the FLOP count and the roofline fields (the figures themselves are the benchmark's
business, not a test's: nothing here depends on timing)."""

from __future__ import annotations

import json

from egohumanoid.cli import main as cli_main
from egohumanoid.learn.toy import write_toy_dataset


def test_bench_train_reports_both_paths_parts_flops_and_peak(tmp_path, capsys):
    robot = write_toy_dataset(tmp_path / "robot", "robot", ["walk forward", "turn left"], 1, 30)
    human = write_toy_dataset(tmp_path / "human", "human", ["turn left"], 1, 30, seed=1)
    argv = ["bench", "train", "--json", "--config", "tiny", "--steps", "2", "--warmup", "1"]
    argv += ["--dataset", str(robot), "--dataset", str(human), "--set", f"cache_dir={tmp_path / 'cache'}"]
    argv += ["--set", "ratio=[1,1]", "--set", "ema_decay=0.99"]
    assert cli_main(argv) == 0
    rep = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rep["benchmark"] == "train" and rep["config"] == "tiny" and rep["precision"] == "fp32"
    assert rep["batch_size"] == 8 and rep["torch_threads"] == 1
    for name in ("reference", "fast"):
        p = rep["paths"][name]
        assert p["steps_timed"] == 2
        assert set(p["breakdown_cpu_s"]) == {"data", "forward", "backward", "optimizer"}
        assert p["cpu_s_per_step"] > 0 and p["samples_per_s_per_core"] > 0
        assert p["gflops_achieved_step"] > 0 and p["fraction_of_conv_ceiling_step"] > 0
        pr = p["profile"]
        assert pr["top_ops"] and all(o["self_cpu_ms"] >= 0 for o in pr["top_ops"])
        assert 0 < pr["convolution_share"] < 1 and pr["convolution_gflops_in_step"] > 0
        assert len(rep["losses"][name]) == 3  # warm-up + timed steps
    assert rep["loss_max_relative_difference"] < 1e-4  # the same model on the same batches
    assert rep["speedup_cpu_s_per_step"] > 0
    assert rep["flops_counted_equal"] and rep["flops_per_step"] > 0
    for name in ("reference", "fast"):
        by_op = rep["paths"][name]["flops_per_step_by_op"]
        assert sum(by_op.values()) == rep["flops_per_step"]
        assert {"convolution", "convolution_backward"} <= set(by_op)
    pk = rep["peak_fp32"]
    assert pk["flop_per_cycle"] in (8, 16, 32, 64) and pk["assumption"]
    ce = rep["conv_ceiling"]
    assert ce["gflops"] >= ce["gflops_median"] > 0 and ce["before_steps"]["gflops"] > 0 and rep["compile"] is None
