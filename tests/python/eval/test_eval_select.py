"""Checkpoint selection by closed-loop validation score (eval/select.py): the rule and the export."""

from __future__ import annotations

import json

import pytest

from egohumanoid.eval.select import INFERENCE_FILES, choose, export, main


def _c(step, score, success):
    return {"step": step, "average_score": score, "success_rate": success}


def test_the_rule_score_then_success_then_the_later_step():
    assert choose([_c(2000, 0.6, 0.5), _c(4000, 0.8, 0.5), _c(6000, 0.7, 0.9)])["step"] == 4000
    assert choose([_c(2000, 0.8, 0.6), _c(4000, 0.8, 0.5)])["step"] == 2000
    assert choose([_c(2000, 0.8, 0.5), _c(4000, 0.8, 0.5)])["step"] == 4000
    with pytest.raises(ValueError):
        choose([])


def test_export_copies_the_inference_files_and_the_record(tmp_path):
    from egohumanoid.bench.policy import untrained_checkpoint
    from egohumanoid.learn.checkpoint import load_for_inference

    ck = untrained_checkpoint(tmp_path / "run")
    sel = {"seed": 9, "starts": [{"style": "camp_bed_lab", "trial_seed": 1, "index": 0}], "selected": {"step": 0}}
    out = export(ck, sel, tmp_path / "models" / "pillow_placement_robot_only")
    assert sorted(p.name for p in out.iterdir()) == sorted([*INFERENCE_FILES, "selection.json"])
    assert json.loads((out / "selection.json").read_text())["seed"] == 9
    load_for_inference(out)  # a checkpoint folder as good as the original for inference
    export(ck, {**sel, "seed": 10}, out)  # again: replaced whole
    assert json.loads((out / "selection.json").read_text())["seed"] == 10


def test_bad_input_is_refused(tmp_path, capsys):
    import argparse

    from egohumanoid.eval.select import add_arguments

    p = argparse.ArgumentParser()
    add_arguments(p)
    assert main(p.parse_args([str(tmp_path), "--task", "pillow_placement", "--seed", "1"])) == 2
    assert "no checkpoints" in capsys.readouterr().err
    from egohumanoid.bench.policy import untrained_checkpoint

    untrained_checkpoint(tmp_path / "run")
    assert (
        main(p.parse_args([str(tmp_path / "run"), "--task", "pillow_placement", "--seed", "1", "--trials", "11"])) == 2
    )
    assert "--trials must be 1..10" in capsys.readouterr().err


def test_chunk_every_is_passed_to_the_validation_eval(tmp_path, monkeypatch):
    """``select --chunk-every 5`` scores the candidates as ``eval --chunk-every 5`` would run them (its
    validation eval in a folder of its own: another setting is another eval)."""
    import argparse
    import subprocess

    from egohumanoid.bench.policy import untrained_checkpoint
    from egohumanoid.eval import select
    from egohumanoid.eval.select import add_arguments

    untrained_checkpoint(tmp_path / "run")
    seen = []
    monkeypatch.setattr(select.subprocess, "run", lambda cmd: seen.append(cmd) or subprocess.CompletedProcess(cmd, 3))
    p = argparse.ArgumentParser()
    add_arguments(p)
    args = [str(tmp_path / "run"), "--task", "pillow_placement", "--seed", "1", "--chunk-every", "5"]
    assert main(p.parse_args(args)) == 3, "the eval's failure is the selection's"
    (cmd,) = seen
    assert cmd[cmd.index("--chunk-every") + 1] == "5"
    assert cmd[cmd.index("--out") + 1].endswith("selection-eval-seed1-every5")
