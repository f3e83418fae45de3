"""``egohumanoid eval``: Wilson intervals, the fixed starts, the aggregate and report, the task
monitor inside the sim, and (integration) whole evals: oracle and zero side by side with a video,
determinism per seed, resume after an interruption, the in-process and LCM paths giving the same
trials, the in-process workers' trials independent of the trials before them."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from egohumanoid.eval.report import build_results, plot_results
from egohumanoid.eval.runner import read_records
from egohumanoid.eval.starts import trial_starts
from egohumanoid.eval.stats import aggregate, wilson
from egohumanoid.sim.config import load_sim_config
from egohumanoid.sim.scenes import model_path
from egohumanoid.tasks.config import default_config

needs_model = pytest.mark.skipif(not model_path(load_sim_config()).exists(), reason="robot model not generated")


@pytest.mark.parametrize(
    "k,n,lo,hi",
    [
        (81, 263, 0.2553, 0.3662),
        (15, 148, 0.0624, 0.1605),
        (0, 20, 0.0, 0.1611),
        (1, 29, 0.0061, 0.1718),
        (10, 10, 0.7225, 1.0),
        (5, 10, 0.2366, 0.7634),
    ],
)
def test_wilson_matches_newcombe_1998(k, n, lo, hi):
    """Newcombe (1998), Stat. Med. 17:857, Table I (method 3, the Wilson score interval); 5/10 and 10/10 by hand."""
    got = wilson(k, n)
    assert got == pytest.approx((lo, hi), abs=6e-5)


def test_wilson_interval_contains_the_rate_for_every_count():
    """At k = n (or 0) the bound equals k/n only in exact arithmetic: 19/19 once gave an upper bound
    below 1.0, a negative error bar, and matplotlib refused the eval's PNG."""
    for n in range(1, 80):
        for k in range(n + 1):
            lo, hi = wilson(k, n)
            assert 0.0 <= lo <= k / n <= hi <= 1.0, (k, n, lo, hi)


def test_wilson_rejects_bad_counts():
    assert wilson(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError, match="0 <= k <= n"):
        wilson(3, 2)


def test_starts_are_fixed_per_seed_prefix_stable_and_from_the_family():
    cfg = default_config()
    a = trial_starts("pillow_placement", "generalized", 7, 12)
    assert a == trial_starts("pillow_placement", "generalized", 7, 12)
    assert a[:5] == trial_starts("pillow_placement", "generalized", 7, 5), "a longer eval extends a shorter one"
    assert a != trial_starts("pillow_placement", "generalized", 8, 12)
    fam = cfg.family("pillow_placement")
    assert {s.style for s in a} == set(fam.styles("generalized")), "12 trials cover the 6 non-held-out styles"
    assert not {s.style for s in a} & set(fam.held_out)
    held = trial_starts("pillow_placement", "heldout", 7, 4)
    assert {s.style for s in held} == set(fam.held_out)
    assert {s.style for s in trial_starts("trash_disposal", "lab", 0, 3)} == {fam_lab("trash_disposal")}
    assert len({s.trial_seed for s in a}) == 12


def test_explicit_starts_take_given_seeds_and_styles():
    from egohumanoid.eval.starts import explicit_starts

    lab = explicit_starts("pillow_placement", "lab", ["0", "1", "7"])
    assert [(s.index, s.trial_seed, s.style) for s in lab] == [
        (i, t, fam_lab("pillow_placement")) for i, t in enumerate((0, 1, 7))
    ]
    gen = explicit_starts("pillow_placement", "generalized", ["bedroom_oak:5", "3"])
    assert gen[0].style == "bedroom_oak" and gen[0].trial_seed == 5 and gen[1].trial_seed == 3
    for bad, msg in (
        (["x"], "integer SEED"),
        (["-1"], ">= 0"),
        (["bedroom_attic:2"], "not a generalized style"),
        ([], "at least one"),
    ):
        with pytest.raises(ValueError, match=msg):
            explicit_starts("pillow_placement", "generalized", bad)


def fam_lab(task: str) -> str:
    return default_config().family(task).lab


def _rec(label, i, stages, ended="failure", **kw):
    names = ("carry", "place")
    return {
        "policy_label": label,
        "index": i,
        "trial_seed": 100 + i,
        "style": "s",
        "stages": dict(zip(names, stages)),
        "score": float(np.mean(stages)),
        "success": all(stages),
        "ended": ended,
        "failure": kw.get("failure"),
        "stage_times_s": {},
        "t_end_s": 1.0,
        "wall_s": 1.0,
        "video": None,
        "error": kw.get("error"),
    }


def test_aggregate_consecutive_rates_average_score_and_failures(tmp_path):
    from egohumanoid.eval.starts import TrialStart

    recs = [
        _rec("a", 0, (True, True), "success"),
        _rec("a", 1, (True, False), failure={"stage": "place", "reason": "x", "t_s": 3.0}),
        _rec("a", 2, (False, False)),
        _rec("a", 3, (True, True), "success"),
        _rec("b", 0, (False, False)),
    ]
    agg = aggregate(recs[:4], [("carry", "L"), ("place", "M")])
    assert agg["trials"] == 4
    assert [s["rate"] for s in agg["stages"]] == [0.75, 0.5]
    assert agg["stages"][0]["ci95"] == pytest.approx(list(wilson(3, 4)))
    assert agg["success"]["k"] == 2 and agg["success"]["ci95"] == pytest.approx(list(wilson(2, 4)))
    assert agg["average_score"]["value"] == pytest.approx(np.mean([1, 0.5, 0, 1]))
    assert agg["average_score"]["ci95_stage_wilson"] == pytest.approx(list(wilson(5, 8)))
    # the headline interval resamples trials: trial scores 1, 0.5, 0, 1 -> means between 0 and 1
    lo, hi = agg["average_score"]["ci95"]
    assert (
        0.0 <= lo < 0.625 < hi <= 1.0
        and agg["average_score"]["ci95"]
        == aggregate(recs[:4], [("carry", "L"), ("place", "M")])["average_score"]["ci95"]
    )
    from egohumanoid.eval.stats import bootstrap_mean

    assert bootstrap_mean([0.5] * 10) == (0.5, 0.5) and bootstrap_mean([]) == (0.0, 1.0)
    wide, narrow = bootstrap_mean([0, 1] * 5), bootstrap_mean([0, 1] * 50)
    assert narrow[1] - narrow[0] < wide[1] - wide[0]  # more trials, a narrower interval
    assert agg["ended"] == {"success": 2, "failure": 2}
    starts = [TrialStart(i, 100 + i, "s") for i in range(4)]
    ident = {"task": "pillow_placement", "scene": "lab", "seed": 0, "prompt": "p", "time_limit_s": 40.0}
    res = build_results(ident, [("a", "spec-a"), ("b", "spec-b")], recs, starts)
    a, b = res["policies"]
    assert a["label"] == "a" and a["trials"] == 4 and a["trial_seeds"] == [100, 101, 102, 103]
    assert [f["index"] for f in a["failures"]] == [1, 2] and a["failures"][0]["reason"] == "x"
    assert b["trials"] == 1 and b["success"]["rate"] == 0.0
    assert [s["kind"] for s in res["stages"]] == ["L", "M"]
    json.dumps(res)
    png = plot_results(res, tmp_path / "r.png")
    from PIL import Image

    w, h = Image.open(png).size
    assert w >= 700 and h >= 500


def test_read_records_drops_only_a_torn_last_line(tmp_path):
    f = tmp_path / "t.jsonl"
    f.write_text(json.dumps({"a": 1}) + "\n" + json.dumps({"a": 2}) + "\n" + '{"a": 3, "b"')
    assert read_records(f) == [{"a": 1}, {"a": 2}]
    f.write_text('{"a": 1\n' + json.dumps({"a": 2}) + "\n")
    with pytest.raises(ValueError, match="line 1 is not JSON"):
        read_records(f)


def test_policy_aliases_and_bad_policies(monkeypatch):
    from egohumanoid.eval import cli
    from egohumanoid.tasks import oracle

    got = cli.resolve_policies(["oracle", "zero", "walk=scripted:walk"], "pillow_placement")
    assert got == [("oracle", cli.ALIASES["oracle"]), ("zero", cli.ALIASES["zero"]), ("walk", "scripted:walk")]
    with pytest.raises(ValueError, match="given twice"):
        cli.resolve_policies(["zero", "zero"], "pillow_placement")
    monkeypatch.setattr(oracle, "ORACLES", {"trash_disposal": oracle.ORACLES["trash_disposal"]})
    with pytest.raises(ValueError, match="no oracle for task 'pillow_placement'"):
        cli.resolve_policies(["oracle"], "pillow_placement")
    with pytest.raises(ValueError):
        cli.resolve_policies(["scripted:no_such_script"], "pillow_placement")


@needs_model
def test_task_monitor_in_a_sim_ends_the_trial_when_the_pillow_drops(tmp_path):
    from egohumanoid.sim.fake_robot import FakeRobot
    from egohumanoid.sim.scenes import get_scene
    from egohumanoid.sim.sim_node import load_monitor
    from egohumanoid.tasks.scene import write_task_scene

    cfg = load_sim_config()
    path = write_task_scene(tmp_path, "pillow_placement", "lab", 2)
    robot = FakeRobot(get_scene(f"file:{path}", cfg), cfg)
    mon = load_monitor("egohumanoid.tasks.monitor:TaskMonitor", robot, time_limit_s="5")
    q = robot.state()
    robot.set_joint_command(
        q["q"],
        np.zeros_like(q["q"]),
        np.full_like(q["q"], 100.0),
        np.full_like(q["q"], 5.0),
        np.zeros(14),
        np.full(14, 2.0),
        np.full(14, 0.1),
    )  # hands open: the pillow falls
    done, k = False, 0
    while not done and k < 3000:
        if k % cfg.camera_every_n_steps == 0:
            robot.forward_kinematics()
            done = mon.on_frame()
        robot.step()
        k += 1
    s = mon.summary()
    assert done and s["ended"] == "failure" and s["failure"]["stage"] == "carry" and "dropped" in s["failure"]["reason"]
    assert s["time_limit_s"] == 5.0 and s["stages"] == {"carry": False, "place": False}
    with pytest.raises(ValueError, match="MODULE:ATTR"):
        load_monitor("egohumanoid.tasks.monitor", robot)
    with pytest.raises(ValueError, match="no attribute"):
        load_monitor("egohumanoid.tasks.monitor:Nope", robot)
    empty = FakeRobot(get_scene("empty", cfg), cfg)
    with pytest.raises(ValueError, match="not a task scene"):
        load_monitor("egohumanoid.tasks.monitor:TaskMonitor", empty)


def _eval(out, *args, timeout=900, check=True):
    env = dict(os.environ, MUJOCO_GL="egl")
    r = subprocess.run(
        [sys.executable, "-m", "egohumanoid.cli", "eval", "--out", str(out), *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout,
    )
    if check:
        assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return r


@pytest.mark.integration
def test_eval_rejects_bad_arguments(tmp_path):
    r = _eval(tmp_path / "x", "--task", "pilow_placement", "--policy", "zero", check=False)
    assert r.returncode == 2 and "did you mean 'pillow_placement'" in r.stderr
    r = _eval(tmp_path / "x", "--task", "pillow_placement", "--policy", "zero", "--trials", "0", check=False)
    assert r.returncode == 2 and "--trials" in r.stderr
    r = _eval(tmp_path / "x", "--task", "pillow_placement", "--policy", "zero", "--path", "inprocess", check=False)
    assert r.returncode == 2 and "--path: invalid choice: 'inprocess'" in r.stderr and "'inproc', 'lcm'" in r.stderr
    r = _eval(tmp_path / "x", "--task", "pillow_placement", "--policy", "zero", "--path", check=False)
    assert r.returncode == 2 and "--path: expected one argument" in r.stderr
    assert not (tmp_path / "x").exists(), "nothing is written for refused arguments"
    r = _eval(
        tmp_path / "y",
        "--task",
        "pillow_placement",
        "--policy",
        "zero",
        "--trials",
        "1",
        "--seed",
        "1",
        "--time-limit",
        "0.5",
    )
    r = _eval(
        tmp_path / "y",
        "--task",
        "pillow_placement",
        "--policy",
        "zero",
        "--trials",
        "1",
        "--seed",
        "2",
        "--time-limit",
        "0.5",
        check=False,
    )
    assert r.returncode == 2 and "other settings (seed)" in r.stderr


@needs_model
@pytest.mark.integration
@pytest.mark.slow
def test_oracle_and_zero_side_by_side_with_a_video(tmp_path):
    out = tmp_path / "ev"
    _eval(
        out,
        "--task",
        "pillow_placement",
        "--scene",
        "lab",
        "--policy",
        "oracle",
        "--policy",
        "zero",
        "--trials",
        "2",
        "--seed",
        "0",
        "--workers",
        "2",
        "--video",
        "1",
    )
    res = json.loads((out / "results.json").read_text())
    assert [p["label"] for p in res["policies"]] == ["oracle", "zero"]
    oracle, zero = res["policies"]
    assert oracle["trial_seeds"] == zero["trial_seeds"] == [s["trial_seed"] for s in res["starts"]]
    assert oracle["success"]["k"] == 2 and oracle["average_score"]["value"] == 1.0, oracle["failures"]
    assert oracle["success"]["ci95"] == pytest.approx(list(wilson(2, 2)))
    assert zero["average_score"]["value"] == 0.0 and all(s["rate"] == 0.0 for s in zero["stages"])
    assert all(f["stage"] == "carry" and "dropped" in f["reason"] and f["t_s"] > 0 for f in zero["failures"])
    assert res["prompt"] == default_config().task("pillow_placement").instruction
    recs = read_records(out / "trials.jsonl")
    assert len(recs) == 4
    for r in recs:  # trials end when decided, well before the 40 s limit
        assert r["sim_time_s"] < 30.0 and r["ended"] in ("success", "failure")
    vids = [r for r in recs if r["video"]]
    assert sorted(r["policy_label"] for r in vids) == ["oracle", "zero"] and all(r["index"] == 0 for r in vids)
    import cv2

    for r in vids:
        assert r["referee"]["reproduced"] and r["referee"]["monitor_agrees"], r["referee"]
        cap = cv2.VideoCapture(r["video"])
        n, w, h = (
            int(cap.get(p)) for p in (cv2.CAP_PROP_FRAME_COUNT, cv2.CAP_PROP_FRAME_WIDTH, cv2.CAP_PROP_FRAME_HEIGHT)
        )
        cap.release()
        assert (w, h) == (448, 224)
        assert n == r["video_frames"] == int(np.ceil(r["steps"] / load_sim_config().camera_every_n_steps))
    from PIL import Image

    assert Image.open(out / "results.png").size[0] >= 700


@needs_model
@pytest.mark.integration
@pytest.mark.slow
def test_same_seed_same_result(tmp_path):
    """Lock-step: two evals with the same seed give the same trials (the oracle walking, stopped by a 3 s limit)."""
    args = (
        "--task",
        "trash_disposal",
        "--scene",
        "generalized",
        "--policy",
        "oracle",
        "--trials",
        "1",
        "--seed",
        "5",
        "--time-limit",
        "3",
        "--workers",
        "1",
    )
    _eval(tmp_path / "a", *args)
    _eval(tmp_path / "b", *args)
    a, b = (read_records(tmp_path / d / "trials.jsonl")[0] for d in "ab")
    assert a["ended"] == "time_limit" and a["t_end_s"] == pytest.approx(3.0, abs=0.051)
    assert np.linalg.norm(np.subtract(a["final_base"][:2], [0, 0])) > 0.1, "the oracle walked"
    for k in ("trial_seed", "style", "stages", "ended", "failure", "t_end_s", "steps", "final_base", "final_objects"):
        assert a[k] == b[k], k


#: What a trial's record says about the trial itself (not how it was run: path, timing, CPU).
TRIAL_KEYS = (
    "trial_seed",
    "style",
    "stages",
    "score",
    "success",
    "ended",
    "failure",
    "stage_times_s",
    "t_end_s",
    "steps",
    "sim_time_s",
    "final_base",
    "final_objects",
)


def _assert_same_trial(a: dict, b: dict, label: str) -> None:
    """Two records of one start agree to the bit: every TRIAL_KEYS entry and the 50 Hz base and wrist
    trajectory (both paths are lock-step and deterministic; a last-bit difference once came from an
    uninitialised ruckig input, see tests/cpp/test_smoother.cpp)."""
    for k in TRIAL_KEYS:
        assert a[k] == b[k], (label, k, a[k], b[k])
    ta, tb = (np.load(Path(r["run_dir"]) / "trajectory.npy") for r in (a, b))
    assert np.array_equal(ta, tb), f"{label}: the 50 Hz trajectories differ"


@needs_model
@pytest.mark.integration
@pytest.mark.slow
def test_inproc_and_lcm_trials_of_a_start_agree(tmp_path):
    """The same eval through both paths: the trash oracle walks to the bin (approach passes at ~10.8 s)
    and runs out of the 11.5 s limit before the insert; the zero floor drops the trash. Stage results,
    scores, how and when each trial ended, the failure and the final poses are the same."""
    args = (
        "--task",
        "trash_disposal",
        "--policy",
        "oracle",
        "--policy",
        "zero",
        "--trials",
        "1",
        "--time-limit",
        "11.5",
        "--workers",
        "2",
    )
    recs = {}
    for path in ("lcm", "inproc"):
        _eval(tmp_path / path, *args, "--path", path)
        recs[path] = {r["policy_label"]: r for r in read_records(tmp_path / path / "trials.jsonl")}
    for label in ("oracle", "zero"):
        a, b = recs["lcm"][label], recs["inproc"][label]
        assert a["path"] == "lcm" and b["path"] == "inproc" and not a["error"] and not b["error"]
        _assert_same_trial(a, b, label)
    oracle, zero = recs["inproc"]["oracle"], recs["inproc"]["zero"]
    assert oracle["stages"] == {"approach": True, "insert": False} and oracle["score"] == 0.5
    assert oracle["ended"] == "time_limit" and oracle["failure"]["stage"] == "insert"
    assert zero["ended"] == "failure" and "dropped" in zero["failure"]["reason"]
    # the in-process record has the parts of its one process, the LCM one the processes' transport
    assert {"physics", "controller", "policy", "startup", "loop_and_other"} <= set(oracle["cpu_breakdown_s"])
    assert oracle["cpu_breakdown_s"]["rendering"] == 0.0, "the oracle reads no image: nothing rendered"
    assert "transport" in recs["lcm"]["oracle"]["cpu_breakdown_s"]
    assert recs["lcm"]["oracle"]["cpu_breakdown_s"]["rendering"] > 0


@needs_model
@pytest.mark.integration
@pytest.mark.slow
def test_a_worker_s_trials_do_not_depend_on_the_trials_before_them(tmp_path):
    """One worker runs starts 3, 7, 3 (trash, lab) of the oracle and of a VLA (an untrained
    checkpoint, which reads the camera): the second run of start 3 equals its first, and both equal
    start 3 run alone in a fresh worker, to the bit (the 50 Hz trajectory too)."""
    from egohumanoid.bench.policy import untrained_checkpoint

    ckpt = untrained_checkpoint(tmp_path / "vla")
    args = ["--task", "trash_disposal", "--scene", "lab", "--policy", "oracle"]
    args += ["--policy", f"vla=vla:{ckpt}", "--time-limit", "1.5", "--workers", "1"]
    _eval(tmp_path / "seq", *args, "--trial-seeds", "3,7,3")
    _eval(tmp_path / "alone", *args, "--trial-seeds", "3")
    seq = {(r["policy_label"], r["index"]): r for r in read_records(tmp_path / "seq" / "trials.jsonl")}
    alone = {r["policy_label"]: r for r in read_records(tmp_path / "alone" / "trials.jsonl")}
    assert seq[("oracle", 0)]["cpu_breakdown_s"]["rendering"] == 0.0
    for label in ("oracle", "vla"):
        assert seq[(label, 1)]["final_objects"] != seq[(label, 0)]["final_objects"], "another start"
        for a, b in ((seq[(label, 0)], seq[(label, 2)]), (seq[(label, 0)], alone[label])):
            _assert_same_trial(a, b, label)
    vla = seq[("vla", 0)]
    assert vla["cpu_breakdown_s"]["rendering"] > 0 and vla["cpu_breakdown_s"]["policy"] > 0
    assert sum("worker_startup" in r["cpu_s"] for r in seq.values()) == 1, "one worker, started once"


@needs_model
@pytest.mark.integration
def test_a_worker_that_dies_is_an_errored_trial_and_is_replaced(tmp_path):
    """A policy that kills its own process (inproc: the worker) errors that trial; the next trial gets a
    new worker (it errors the same way, so both records say how the process ended)."""
    (tmp_path / "dying_policy.py").write_text(
        "import os, signal\nclass Die:\n    name = 'die'\n    def reset(self):\n        pass\n"
        "    def infer(self, observation):\n        os.kill(os.getpid(), signal.SIGKILL)\n"
    )
    env = dict(
        os.environ, MUJOCO_GL="egl", PYTHONPATH=os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])
    )
    argv = [sys.executable, "-m", "egohumanoid.cli", "eval", "--out", str(tmp_path / "ev"), "--task"]
    argv += ["pillow_placement", "--policy", "python:dying_policy:Die", "--trials", "2", "--time-limit", "2"]
    r = subprocess.run(argv + ["--workers", "1"], capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 1, r.stderr[-2000:]
    recs = read_records(tmp_path / "ev" / "trials.jsonl")
    assert sorted(x["index"] for x in recs) == [0, 1]
    for x in recs:
        assert x["ended"] == "error" and "exited with status -9" in x["error"], x["error"]


def _processes_of_eval(pid: int) -> list[int]:
    """Live processes started by the eval ``pid`` (their environment names it)."""
    tag = f"EGOHUMANOID_EVAL_PID={pid}".encode()
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                env = Path(f"/proc/{d}/environ").read_bytes().split(b"\0")
                stat = Path(f"/proc/{d}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if tag in env and stat[0] != "Z":
                out.append(int(d))
    return out


@needs_model
@pytest.mark.integration
@pytest.mark.slow
def test_interrupted_eval_resumes_and_skips_finished_trials(tmp_path):
    out = tmp_path / "ev"
    args = ["--task", "pillow_placement", "--policy", "zero", "--trials", "3", "--seed", "1", "--workers", "1"]
    p = subprocess.Popen(
        [sys.executable, "-m", "egohumanoid.cli", "eval", "--out", str(out), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=dict(os.environ, MUJOCO_GL="egl"),
    )
    jsonl = out / "trials.jsonl"
    t0 = time.monotonic()
    while not (jsonl.exists() and jsonl.read_text().count("\n") >= 1):
        assert p.poll() is None, p.communicate()
        assert time.monotonic() - t0 < 300
        time.sleep(0.1)
    p.send_signal(signal.SIGKILL)  # the hardest interruption: no clean-up by the eval itself
    p.communicate(timeout=60)
    first = read_records(jsonl)
    assert 1 <= len(first) <= 3
    r = _eval(out, *args)
    recs = read_records(jsonl)
    assert sorted(x["index"] for x in recs) == [0, 1, 2], "each trial once"
    assert recs[: len(first)] == first, "finished trials are kept, not re-run"
    if len(first) < 3:
        assert "resuming" in r.stderr
    assert json.loads((out / "results.json").read_text())["policies"][0]["trials"] == 3


@needs_model
@pytest.mark.integration
@pytest.mark.parametrize("path", ["inproc", "lcm"])
def test_a_policy_that_crashes_is_an_errored_trial_run_again_on_resume(tmp_path, path):
    (tmp_path / "crashing_policy.py").write_text(
        "class Crash:\n    name = 'crash'\n    def reset(self):\n        pass\n"
        "    def infer(self, observation):\n        raise RuntimeError('boom in infer')\n"
    )
    env = dict(
        os.environ, MUJOCO_GL="egl", PYTHONPATH=os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])
    )
    argv = [
        sys.executable,
        "-m",
        "egohumanoid.cli",
        "eval",
        "--out",
        str(tmp_path / "ev"),
        "--task",
        "pillow_placement",
        "--policy",
        "python:crashing_policy:Crash",
        "--trials",
        "1",
        "--time-limit",
        "2",
        "--path",
        path,
    ]
    r = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 1, r.stderr[-2000:]
    rec = read_records(tmp_path / "ev" / "trials.jsonl")[0]
    assert rec["ended"] == "error" and "boom in infer" in rec["error"]
    # who failed: the client process (lcm), the policy inside the one process (inproc)
    assert ("client" if path == "lcm" else "the in-process trial failed") in rec["error"], rec["error"]
    res = json.loads((tmp_path / "ev" / "results.json").read_text())["policies"][0]
    assert res["errors"] == 1 and res["success"]["k"] == 0 and res["failures"][0]["ended"] == "error"
    r = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 1 and "1 that errored run again" in r.stderr
    assert len(read_records(tmp_path / "ev" / "trials.jsonl")) == 1


def test_cpu_breakdown_splits_the_processes_cpu():
    from egohumanoid.eval.trial import _breakdown

    sim = {"cpu_s": 10.0, "cpu_startup_s": 1.0, "cpu_parts_s": {"physics": 3.0, "rendering": 2.5, "monitor": 0.5}}
    client = {"inference_ms": {"n": 100, "mean": 5.0}}
    b = _breakdown(sim, client, {"sim": 10.0, "client": 2.0, "controller": 1.2})
    assert b["physics"] == 3.0 and b["rendering"] == 2.5 and b["task_monitor"] == 0.5 and b["sim_startup"] == 1.0
    assert b["policy"] == pytest.approx(0.5) and b["controller"] == 1.2
    assert b["sim_transport_and_loop"] == pytest.approx(3.0) and b["client_transport_and_other"] == pytest.approx(1.5)
    assert b["transport"] == pytest.approx(4.5)
    assert "transport" not in _breakdown(sim, None, {"sim": 10.0})
    # a client that measured its inference's CPU time: that, not the wall time
    b = _breakdown(sim, {"inference_ms": {"n": 100, "mean": 5.0}, "inference_cpu_s": 0.3}, {"sim": 10.0, "client": 2.0})
    assert b["policy"] == pytest.approx(0.3) and b["client_transport_and_other"] == pytest.approx(1.7)


def test_cpu_breakdown_of_an_in_process_trial():
    """One process: the parts are its CPU timers inside the run, counted from the trial's start (c0), so a
    worker's earlier trials are not in them; the rest of the run is loop_and_other."""
    from egohumanoid.eval.trial import _breakdown_inproc

    sim = {
        "cpu_s": 107.0,  # the process's CPU time when the sim wrote its summary
        "cpu_startup_s": 100.5,  # ... when the first step began
        "cpu_parts_s": {"physics": 2.0, "rendering": 1.0, "monitor": 0.25, "controller": 0.5, "policy": 1.5},
    }
    b = _breakdown_inproc(sim, c0=100.0)
    assert b == pytest.approx(
        {
            "physics": 2.0,
            "rendering": 1.0,
            "task_monitor": 0.25,
            "controller": 0.5,
            "policy": 1.5,
            "startup": 0.5,
            "loop_and_other": 1.25,
        }
    )
    assert sum(b.values()) == pytest.approx(7.0)
    assert _breakdown_inproc(None) == {}


@needs_model
@pytest.mark.integration
def test_chunk_every_n_frames_infers_on_every_nth_frame_without_holding(tmp_path):
    """``--chunk-every 3``: the oracle's chunks come on every third camera frame, the controller runs with
    a chunk timeout raised to match (a copy of its config beside the trial), and the oracle still walks
    (with the 90 ms default the robot would HOLD between chunks). The setting is part of the eval's
    identity: a resume with another is refused."""
    args = ["--task", "pillow_placement", "--policy", "oracle", "--trials", "1", "--seed", "5", "--time-limit", "3"]
    _eval(tmp_path / "ev", *args, "--chunk-every", "3", "--workers", "1")
    (rec,) = read_records(tmp_path / "ev" / "trials.jsonl")
    sim = json.loads((Path(rec["run_dir"]) / "sim_summary.json").read_text())
    assert rec["chunk_every"] == 3 and not rec["error"]
    assert sim["chunks_seen"] == -(-sim["camera_frames"] // 3), (sim["chunks_seen"], sim["camera_frames"])
    cfg = yaml.safe_load((Path(rec["run_dir"]) / "config" / "controller.yaml").read_text())
    assert cfg["timeouts"]["chunk_timeout_ms"] == 190.0
    assert np.linalg.norm(rec["final_base"][:2]) > 0.4, "the oracle walked (no HOLD between chunks)"
    r = _eval(tmp_path / "ev", *args, "--chunk-every", "2", check=False)
    assert r.returncode == 2 and "other settings (chunk_every of oracle)" in r.stderr
    r = _eval(tmp_path / "x", *args, "--chunk-every", "0", check=False)
    assert r.returncode == 2 and "--chunk-every must be >= 1" in r.stderr


@needs_model
@pytest.mark.integration
def test_an_in_process_run_without_camera_frames_in_its_log_renders_only_the_policys_frames(tmp_path):
    """A camera-reading policy (an untrained VLA) inferring on every 3rd frame: without camera frames in
    the log only those frames are rendered, and the run is the same, to the bit, as one that renders
    (and logs) every frame."""
    from egohumanoid.bench.policy import untrained_checkpoint
    from egohumanoid.deploy.inproc import run_inproc
    from egohumanoid.native.controller_config import config_for_chunk_every
    from egohumanoid.tasks.scene import write_task_scene

    scene = write_task_scene(tmp_path, "pillow_placement", "lab", 3)
    pol = f"vla:{untrained_checkpoint(tmp_path / 'vla')}"
    cc = config_for_chunk_every(3, tmp_path / "cfg")
    sims = {}
    for rec in ("all", "none"):
        run_inproc(tmp_path / rec, f"file:{scene}", pol, 1.5, record=rec, chunk_every_n_frames=3, controller_config=cc)
        sims[rec] = json.loads((tmp_path / rec / "sim_summary.json").read_text())
    frames = sims["all"]["camera_frames"]
    assert sims["all"]["render_ms"]["n"] == frames and sims["none"]["render_ms"]["n"] == -(-frames // 3)
    assert sims["none"]["chunks_seen"] == sims["all"]["chunks_seen"] == -(-frames // 3)
    for k in ("final_base", "final_wrists_base", "objects_world", "joint_commands"):
        assert sims["all"][k] == sims["none"][k], k
    ta, tb = (np.load(tmp_path / r / "trajectory.npy") for r in ("all", "none"))
    assert np.array_equal(ta, tb)


@pytest.mark.integration
@pytest.mark.parametrize("path", ["inproc", "lcm"])
def test_eval_without_the_cpp_build_stops_before_any_trial(tmp_path, path):
    """A missing C++ build is one clear error up front (exit 2, what to build), not N trials that each
    error with it."""
    env = dict(os.environ, EGOHUMANOID_BUILD_DIR=str(tmp_path / "no_build"))
    env.pop("EGOHUMANOID_LIB", None)
    args = ["--task", "pillow_placement", "--policy", "zero", "--trials", "3", "--path", path]
    r = subprocess.run(
        [sys.executable, "-m", "egohumanoid.cli", "eval", "--out", str(tmp_path / "ev"), *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    want = "libegohumanoid_c.so not found" if path == "inproc" else "ego_controller not found"
    assert r.returncode == 2 and want in r.stderr and "make build" in r.stderr, r.stderr[-2000:]
    assert not (tmp_path / "ev").exists(), "no trial ran"


def test_an_in_process_run_refuses_an_unknown_record_level(tmp_path):
    from egohumanoid.deploy.inproc import run_inproc

    with pytest.raises(ValueError, match="record must be one of all, no_camera, none, got 'camera'"):
        run_inproc(tmp_path / "r", "empty", "scripted:demo", 1.0, record="camera")
    assert not (tmp_path / "r").exists()


def test_a_trial_request_with_an_unknown_path_is_refused(tmp_path):
    from egohumanoid.eval.trial import run_trial

    with pytest.raises(ValueError, match="trial path must be one of inproc, lcm, got 'udp'"):
        run_trial({"path": "udp", "task": "pillow_placement", "run_dir": str(tmp_path)})


def test_bench_eval_refuses_a_task_without_an_oracle_and_unknown_paths():
    def bench(*args):
        return subprocess.run(
            [sys.executable, "-m", "egohumanoid.cli", "bench", "eval", *args],
            capture_output=True,
            text=True,
            timeout=120,
        )

    r = bench("--tasks", "no_such_task")
    assert r.returncode == 2 and "no oracle for no_such_task" in r.stderr
    r = bench("--tasks", "pillow_placement", "--paths", "inproc,tcp")
    assert r.returncode == 2 and "--paths takes inproc, lcm" in r.stderr
    r = bench("--tasks", "pillow_placement", "--chunk-every", "0")
    assert r.returncode == 2 and "--chunk-every must be >= 1" in r.stderr


@needs_model
@pytest.mark.integration
@pytest.mark.slow
@pytest.mark.parametrize("path", ["inproc", "lcm"])
def test_a_killed_eval_takes_its_running_trials_with_it(tmp_path, path):
    """SIGKILL the eval 0.5 s into an oracle trial of Toy Transfer (~48 sim s: >= 6 s of wall time even
    in process; a Pillow trial in process sometimes ended before a kill 2 s in): the trial's processes
    (lcm: controller, sim, client in their namespace; inproc: the worker) stop within seconds instead of
    running the trial to its end."""
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "egohumanoid.cli",
            "eval",
            "--out",
            str(tmp_path / "ev"),
            "--task",
            "toy_transfer",
            "--policy",
            "oracle",
            "--trials",
            "1",
            "--workers",
            "1",
            "--path",
            path,
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=dict(os.environ, MUJOCO_GL="egl"),
    )
    run = tmp_path / "ev" / "runs" / "oracle" / "0000"
    # lcm: the sim's log, and trial, controller, client and sim processes; inproc: the trial's scene file
    # (the worker has begun the trial) and the worker process
    started, procs = (run / "sim.log", 4) if path == "lcm" else (run, 1)
    t0 = time.monotonic()
    while not (
        started.exists() and (path == "lcm" or any(run.glob("*.xml"))) and len(_processes_of_eval(p.pid)) >= procs
    ):
        assert p.poll() is None and time.monotonic() - t0 < 300
        time.sleep(0.2)
    time.sleep(0.5)
    p.kill()
    p.wait(timeout=30)
    t0 = time.monotonic()
    try:
        while _processes_of_eval(p.pid):
            assert time.monotonic() - t0 < 20, f"processes of the killed eval still run: {_processes_of_eval(p.pid)}"
            time.sleep(0.2)
    finally:
        for pid in _processes_of_eval(p.pid):  # do not leave them running when the test fails
            os.kill(pid, signal.SIGKILL)
    assert not (run / "result.json").exists(), "the trial was cut short"
