"""A checkpoint's own deploy.json (deploy/settings.py): read and checked, used by eval and run
before config/policy.yaml and after the command line, and paired with a controller whose chunk
timeout suits it."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
import yaml

from egohumanoid.config import ConfigError
from egohumanoid.deploy.settings import (
    DEPLOY_FILE,
    chunk_every_for,
    paired_controller_config,
    read_deploy_settings,
)
from egohumanoid.sim.config import load_sim_config
from egohumanoid.sim.scenes import model_path


@pytest.fixture(scope="module")
def ckpt(tmp_path_factory):
    from egohumanoid.bench.policy import untrained_checkpoint

    return untrained_checkpoint(tmp_path_factory.mktemp("vla") / "ck")


def _write(ckpt, data):
    (ckpt / DEPLOY_FILE).write_text(json.dumps(data) if not isinstance(data, str) else data)


def test_without_a_file_the_config_default_and_the_command_line_first(ckpt, tmp_path):
    (ckpt / DEPLOY_FILE).unlink(missing_ok=True)
    assert read_deploy_settings(f"vla:{ckpt}") is None
    assert chunk_every_for(f"vla:{ckpt}") == (1, "config/policy.yaml")
    _write(ckpt, {"chunk_every_n_frames": 30, "chosen": {"seed": 230504}})
    d = read_deploy_settings(f"vla:{ckpt}")
    assert d.chunk_every_n_frames == 30 and d.chosen == {"seed": 230504} and d.path == ckpt / DEPLOY_FILE
    assert chunk_every_for(f"vla:{ckpt}") == (30, str(ckpt / DEPLOY_FILE))
    assert chunk_every_for(f"vla:{ckpt}", 4) == (4, "command line")
    assert chunk_every_for("oracle:pillow_placement") == (1, "config/policy.yaml"), "not a checkpoint: the default"
    # a run folder's file is found from its checkpoints
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    os.symlink(ckpt, run / "checkpoints" / "step_000010")
    (run / DEPLOY_FILE).write_text(json.dumps({"chunk_every_n_frames": 7}))
    (ckpt / DEPLOY_FILE).unlink()
    assert chunk_every_for(f"vla:{run}")[0] == 7


@pytest.mark.parametrize(
    "data, match",
    [
        ("{not json", "not readable JSON"),
        ([30], "expected an object"),
        ({"chunk_every_n_frames": 0}, "must be an integer >= 1"),
        ({"chunk_every_n_frames": 2.5}, "must be an integer >= 1"),
        ({"chunk_every_n_frames": True}, "must be an integer >= 1"),
        ({"chunk_every": 30}, r"unknown key\(s\) chunk_every"),
        ({"chunk_every_n_frames": 3, "chosen": "by hand"}, "chosen must be an object"),
    ],
)
def test_a_bad_file_is_refused_naming_it(ckpt, data, match):
    _write(ckpt, data)
    try:
        with pytest.raises(ConfigError, match=match) as e:
            read_deploy_settings(f"vla:{ckpt}")
        assert str(ckpt / DEPLOY_FILE) in str(e.value)
    finally:
        (ckpt / DEPLOY_FILE).unlink()


def test_the_default_controller_is_copied_with_its_timeout_raised_a_given_one_is_checked(ckpt, tmp_path):
    from egohumanoid.native.controller_config import DEFAULT_PATH

    _write(ckpt, {"chunk_every_n_frames": 30})
    try:
        every, cc, note = paired_controller_config(f"vla:{ckpt}", None, DEFAULT_PATH, tmp_path)
        assert every == 30 and cc == (tmp_path / "config" / "controller.yaml").resolve() and "every 30 frames" in note
        assert yaml.safe_load(cc.read_text())["timeouts"]["chunk_timeout_ms"] == 30 * 50 + 40
        assert paired_controller_config(f"vla:{ckpt}", 1, DEFAULT_PATH, tmp_path / "b") == (1, DEFAULT_PATH, None)
        mine = tmp_path / "mine.yaml"
        mine.write_text(DEFAULT_PATH.read_text())
        with pytest.raises(ValueError, match="set it to at least 1540 ms"):
            paired_controller_config(f"vla:{ckpt}", None, mine, tmp_path / "c")
    finally:
        (ckpt / DEPLOY_FILE).unlink()


@pytest.mark.integration
@pytest.mark.skipif(not model_path(load_sim_config()).exists(), reason="robot model not generated")
def test_eval_uses_each_checkpoint_s_own_setting(ckpt, tmp_path):
    """Two policies in one eval: the checkpoint with deploy.json infers on every 4th frame (its trial's
    controller runs with the raised timeout), the oracle on every frame; a resume that would change one
    of them is refused; --chunk-every sets both."""
    from egohumanoid.eval.runner import read_records

    _write(ckpt, {"chunk_every_n_frames": 4})
    try:
        args = ["--task", "pillow_placement", "--policy", "oracle", "--policy", f"vla=vla:{ckpt}"]
        args += ["--trial-seeds", "5", "--time-limit", "1.0", "--workers", "1"]

        def ev(out, *more):
            return subprocess.run(
                [sys.executable, "-m", "egohumanoid.cli", "eval", "--out", str(out), *args, *more],
                capture_output=True,
                text=True,
                env=dict(os.environ, MUJOCO_GL="egl"),
                timeout=900,
            )

        r = ev(tmp_path / "ev")
        assert r.returncode == 0, r.stderr[-3000:]
        assert f"vla infers on every 4 frame(s), from {ckpt / DEPLOY_FILE}" in r.stderr
        recs = {x["policy_label"]: x for x in read_records(tmp_path / "ev" / "trials.jsonl")}
        assert recs["vla"]["chunk_every"] == 4 and recs["oracle"]["chunk_every"] == 1
        sim = json.loads((tmp_path / "ev" / "runs" / "vla" / "0000" / "sim_summary.json").read_text())
        assert sim["chunks_seen"] == -(-sim["camera_frames"] // 4)
        res = json.loads((tmp_path / "ev" / "results.json").read_text())
        assert {p["label"]: p["chunk_every"] for p in res["policies"]} == {"oracle": 1, "vla": 4}
        assert json.loads((tmp_path / "ev" / "eval.json").read_text())["chunk_every"] == {"oracle": 1, "vla": 4}
        r = ev(tmp_path / "ev", "--chunk-every", "4")
        assert r.returncode == 2 and "other settings (chunk_every of oracle)" in r.stderr, r.stderr[-2000:]
    finally:
        (ckpt / DEPLOY_FILE).unlink()
