"""A robot episode is a function of its job (task, trial seed, tier) only, whatever runs beside it
(issue 10 §1): each dataset run has its own network namespace and lock-step waits that do not give
up on a loaded machine, the client pairs a frame only with its own state, and the log reader counts
a re-sent frame once. Through the real stack: the same job alone and beside another episode
records the same commands and gives byte-identical aligned actions."""

from __future__ import annotations

import json
import os
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from egohumanoid.dataset import robot

pytest.importorskip("lcm")
pytest.importorskip("egolcm", reason="LCM types not generated (make build)")


def test_reader_counts_a_resent_frame_once(tmp_path):
    import lcm

    from egohumanoid.formats.robot_lcm import read_robot_log
    from egohumanoid.formats.synthetic_robot import generate_robot_log

    (tmp_path / "a").mkdir()
    generate_robot_log(tmp_path / "a" / "lcm.log", suffix="")
    once = read_robot_log(tmp_path / "a")
    (tmp_path / "b").mkdir()
    out = lcm.EventLog(str(tmp_path / "b" / "lcm.log"), "w", overwrite=True)
    for ev in lcm.EventLog(str(tmp_path / "a" / "lcm.log"), "r"):
        for _ in range(2 if ev.channel.startswith("EGO_CAMERA_RGB") or ev.channel.startswith("EGO_ROBOT_STATE") else 1):
            out.write_event(ev.timestamp, ev.channel, ev.data)
    out.close()
    twice = read_robot_log(tmp_path / "b")
    np.testing.assert_array_equal(twice.camera_t_s, once.camera_t_s)
    np.testing.assert_array_equal(twice.state_t_s, once.state_t_s)
    a, b = (list(r.camera_frames(range(len(r.camera_t_s)))) for r in (once, twice))
    assert all(np.array_equal(x, y) for x, y in zip(a, b))


def test_a_dataset_run_has_its_own_namespace_and_refuses_a_timed_out_wait(tmp_path, monkeypatch):
    """``record_run``: the run's environment has no netns marker (so ``egohumanoid run`` makes its own
    namespace), its lock-step waits are ``LOCKSTEP_TIMEOUT_S``, and a run whose sim still gave up
    waiting is refused (``NotLockstep``), not kept as an episode."""
    from egohumanoid.deploy import netns

    calls = []

    def fake_cli(*args, env, timeout):  # the sim's summary of a run that timed out once
        calls.append((args, env))
        run_dir = Path(args[args.index("--record") + 1])
        run_dir.mkdir(parents=True)
        waits = {"command_timeouts": len(calls) - 1, "chunk_timeouts": 0}
        (run_dir / "sim_summary.json").write_text(json.dumps({"lockstep_waits": waits}))
        return subprocess.CompletedProcess(args, 0, stdout=json.dumps({"ok": True}) + "\n", stderr="")

    monkeypatch.setattr(robot, "_cli", fake_cli)
    monkeypatch.setenv(netns.ENV, "1")
    assert robot.record_run(tmp_path / "s.xml", tmp_path / "r1", "scripted:demo", 2.0, {"X": "1"}) == {"ok": True}
    args, env = calls[0]
    assert netns.ENV not in env and env["X"] == "1"
    sets = {args[i + 1] for i, a in enumerate(args) if a == "--sim-set"}
    t = f"{robot.LOCKSTEP_TIMEOUT_S:g}"
    assert sets == {
        f"lockstep.command_timeout_s={t}",
        f"lockstep.chunk_timeout_s={t}",
        f"lockstep.startup_timeout_s={t}",
    }
    with pytest.raises(robot.NotLockstep, match="gave up waiting for a process 1 times"):
        robot.record_run(tmp_path / "s.xml", tmp_path / "r2", "scripted:demo", 2.0, {})


def _commands(run_dir: Path) -> dict[str, list[bytes]]:
    """The controller's joint and locomotion commands in the run's log, one per stamp, in stamp order."""
    import lcm

    from egohumanoid.transport.channels import Channels, message_type

    ch = Channels("").all()
    out: dict[str, dict[int, bytes]] = {"joint_command": {}, "locomotion_command": {}}
    for ev in lcm.EventLog(str(run_dir / "lcm.log"), "r"):
        for kind, stamps in out.items():
            if ev.channel == ch[kind]:
                stamps.setdefault(int(message_type(kind).decode(ev.data).timestamp_us), ev.data)
    return {k: [v[t] for t in sorted(v)] for k, v in out.items()}


@pytest.mark.integration
@pytest.mark.slow
def test_a_robot_run_is_the_same_alone_and_beside_another_episode(tmp_path):
    """The same teleop job run alone, then at the same time as another episode (two lock-step stacks on
    two cores shared with the rest of the machine): the same commands, final poses and aligned actions.
    (Before each run had its own namespace, the two stacks of a ``--workers 2`` build shared one LCM bus
    and each sim stepped on the other's commands.)"""
    from egohumanoid.sim.config import load_sim_config
    from egohumanoid.sim.scenes import model_path

    if not model_path(load_sim_config()).exists():
        pytest.skip("robot model not generated (egohumanoid model generate)")
    from egohumanoid.align.actions import align_robot_episode
    from egohumanoid.demos.teleop import TELEOP_ENV
    from egohumanoid.tasks.scene import write_task_scene

    duration = 5.0
    scene = write_task_scene(tmp_path / "job", "pillow_placement", "lab", 5)
    other = write_task_scene(tmp_path / "other", "pillow_placement", "lab", 6)
    job = {TELEOP_ENV: "mixed:5"}
    assert os.environ.get("EGOHUMANOID_IN_NETNS") == "1", "the suite runs inside scripts/netns.sh, like a build"
    robot.record_run(scene, tmp_path / "alone", robot.TELEOP_POLICY, duration, job)
    with ThreadPoolExecutor(2) as ex:
        beside = ex.submit(robot.record_run, scene, tmp_path / "beside", robot.TELEOP_POLICY, duration, job)
        other_run = ex.submit(
            robot.record_run, other, tmp_path / "other_run", robot.TELEOP_POLICY, duration, {TELEOP_ENV: "proficient:6"}
        )
        beside.result(), other_run.result()
    a, b = _commands(tmp_path / "alone"), _commands(tmp_path / "beside")
    assert len(a["joint_command"]) >= 0.9 * duration * 500
    for kind in a:
        assert a[kind] == b[kind], f"{kind}: the run beside another episode commanded otherwise"
    sa, sb = (json.loads((tmp_path / d / "sim_summary.json").read_text()) for d in ("alone", "beside"))
    assert sa["final_base"] == sb["final_base"] and sa["objects_world"] == sb["objects_world"]
    ea, eb = align_robot_episode(tmp_path / "alone"), align_robot_episode(tmp_path / "beside")
    assert ea.actions.tobytes() == eb.actions.tobytes() and np.array_equal(ea.frame_index, eb.frame_index)
    assert np.any(ea.actions[:, :12] != 0), "the operator moved in these seconds (a real comparison)"
