"""``egohumanoid dataset build`` and its parts: the simulated teleoperator (demos/teleop.py), the
LeRobot v3.0 writer, the build's plumbing (plan, resume, yield, errors, tags, Ray), and, through
the real stack, one robot episode recorded, scored, aligned, exported and re-executed."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from egohumanoid import spec
from egohumanoid.cli import main as cli_main
from egohumanoid.demos.teleop import TeleopPolicy, TeleopWalk, get_tier, perturb_script
from egohumanoid.policy.base import Observation
from egohumanoid.policy.scripted import Script
from egohumanoid.tasks.oracle_steps import ScriptStep, Walk

HERE = Path(__file__).resolve().parent
HELPERS = HERE.parent  # tests/python: the shared test helpers (dataset_sample_human.py)
SAMPLE_HUMAN = "dataset_sample_human:sample_human_episode"


def _place_script() -> np.ndarray:
    sc = Script(np.eye(3), np.eye(3))
    sc.grip[:] = 1
    sc.hold(0.3).height(3.0, -0.2).move(2.0, (0.08, 0, -0.1), (0.08, 0, -0.1)).hold(0.5)
    sc.gripper(left=0, right=0, seconds=1.0)
    return sc.move(1.0, (-0.05, 0.06, 0.15), (-0.05, -0.06, 0.15)).height(3.0, 0.2).hold(1.0).actions()


def _wrist_sum(a: np.ndarray) -> np.ndarray:
    return np.stack([a[:, sl.start : sl.start + 3].sum(0) for sl in spec.WRISTS])


def test_perturbed_script_slower_within_bounds_and_near_the_goal():
    a = _place_script()
    lengths = {}
    for tier in ("proficient", "mixed"):
        t = get_tier(tier)
        lengths[tier] = []
        for seed in range(12):
            b = perturb_script(a, t, np.random.default_rng(seed), 0.9, (0.05, 0.35, 0.03))
            lengths[tier].append(len(b))
            assert len(b) > len(a) + int(t.reaction_s[0] / spec.STEP_PERIOD_S)  # a reaction hold, slower moves
            # the operator ends each move near its goal: overshoot corrected to within a few sigma
            assert np.allclose(_wrist_sum(b), _wrist_sum(a), atol=5 * t.wrist_stop_sigma_m + 1e-6)
            assert b[:, spec.DELTA_HEIGHT].sum() == pytest.approx(a[:, spec.DELTA_HEIGHT].sum(), abs=1e-6)
            assert np.linalg.norm(b[:, 0:3], axis=1).max() <= 0.9 * 0.05 + 1e-7
            assert np.abs(b[:, spec.DELTA_HEIGHT]).max() <= 0.9 * 0.03 + 1e-7
            # grippers change in the same order, each after a still reaction hold
            changes = np.flatnonzero(np.any(np.diff(b[:, spec.GRIPPER], axis=0) != 0, axis=1)) + 1
            assert len(changes) == 1 and np.all(b[changes[0] - 4 : changes[0], :12] == 0)
        again = perturb_script(a, t, np.random.default_rng(3), 0.9, (0.05, 0.35, 0.03))
        assert np.array_equal(again, perturb_script(a, t, np.random.default_rng(3), 0.9, (0.05, 0.35, 0.03)))
    assert np.mean(lengths["mixed"]) > np.mean(lengths["proficient"])
    # a move that would exceed the controller's per-step bound is spread over more steps
    fast = np.zeros((4, spec.ACTION_DIM), np.float32)
    fast[:, 0] = 0.049
    fast_b = perturb_script(fast, get_tier("mixed"), np.random.default_rng(0), 0.5, (0.05, 0.35, 0.03))
    assert np.linalg.norm(fast_b[:, 0:3], axis=1).max() <= 0.025 + 1e-7


def test_two_hand_holds_keep_the_palms_apart_as_they_were():
    """While both hands hold one thing (a toy between the palms, the cart's bar) the operator's overshoot,
    correction and stop error move both palms alike: their distance never changes (a two-hand hold lets
    go when the palms part by 4 cm; independent 8 mm stop errors per hand drifted them apart)."""
    sc = Script(np.eye(3), np.eye(3))
    sc.grip[:] = 1
    for _ in range(6):
        sc.move(1.0, (0.05, 0.02, 0.08), (0.05, 0.02, 0.08)).hold(0.3).move(1.2, (-0.04, 0, -0.06), (-0.04, 0, -0.06))
    a = sc.actions()
    t = get_tier("mixed")
    for seed in range(10):
        b = perturb_script(a, t, np.random.default_rng(seed), 0.9, (0.05, 0.35, 0.03))
        rel = np.cumsum(
            b[:, spec.LEFT_WRIST.start : spec.LEFT_WRIST.start + 3].astype(float)
            - b[:, spec.RIGHT_WRIST.start : spec.RIGHT_WRIST.start + 3],
            axis=0,
        )
        assert np.abs(rel).max() < 1e-6, f"seed {seed}: the palms parted by {np.abs(rel).max() * 1e3:.1f} mm"
        assert not np.allclose(_wrist_sum(b), _wrist_sum(a), atol=1e-4), "the stop error is still there"


def _walk_sim(step, seconds: float = 20.0):
    """A first-order base under the walk's bins (no stack): returns times [s], positions, bins."""
    v = spec.LocomotionVelocity()
    pos, vel, yaw = np.zeros(2), np.zeros(2), 0.0
    ts, ps, bs = [], [], []
    for k in range(int(seconds * 20)):
        t_us = 1_000_000 + k * 50_000
        obs = Observation(
            timestamp_us=t_us,
            seq=k,
            image=None,
            base_pos=np.array([pos[0], pos[1], 0.75]),
            base_quat=np.array([math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]),
            ee_poses_base=np.tile(np.eye(4), (2, 1, 1)),
        )
        row = step.row(obs)
        if row is None:
            break
        b = row[spec.LOCOMOTION]
        target = np.array([b[0] * v.vx_forward_m_s, b[1] * v.vy_m_s])
        vel += (target - vel) * (0.05 / 0.3)
        pos += vel * 0.05
        ts.append(k * 0.05), ps.append(pos.copy()), bs.append(b.copy())
    return np.array(ts), np.array(ps), np.array(bs)


def test_teleop_walk_reacts_coasts_and_corrects():
    from dataclasses import replace

    tier = get_tier("mixed")
    ends, past = [], []
    plain_ts, plain_ps, plain_bs = _walk_sim(Walk((1.0, 0.0), 0.0))
    assert plain_ts[np.flatnonzero(np.any(plain_bs != 0, axis=1))[0]] == 0.0
    for seed in range(6):
        w = TeleopWalk.wrap(Walk((1.0, 0.0), 0.0), tier, np.random.default_rng(seed))
        ts, ps, bs = _walk_sim(w)
        first = ts[np.flatnonzero(np.any(bs != 0, axis=1))[0]]
        assert tier.reaction_s[0] - 1e-9 <= first <= tier.reaction_s[1] + 0.05, "reacts 0.2-0.5 s after the cue"
        goal = np.array([1.0, 0.0]) + w.offset_xy
        assert np.linalg.norm(ps[-1] - goal) < 0.1, "the closed loop still brings it to (its) stop pose"
        ends.append(ps[-1].copy())
        past.append(ps[:, 0].max() - w.offset_xy[0] - plain_ps[:, 0].max())
    assert np.std(np.array(ends)[:, 0]) > 1e-3, "stop poses vary between trials"
    assert np.mean(np.array(past) > 0.005) >= 0.5, f"walks coast past the plain walk's stop: {past}"
    # an operator who coasts far past the stop walks back: overshoot and correction
    slow = replace(tier, walk_overshoot_s=(0.8, 0.8), stop_sigma_frac=0.0, walk_pause_rate_hz=0.0)
    w = TeleopWalk.wrap(Walk((1.0, 0.0), 0.0), slow, np.random.default_rng(0))
    ts, ps, bs = _walk_sim(w)
    assert ps[:, 0].max() > 1.08 and np.any(bs[:, 0] < 0) and abs(ps[-1, 0] - 1.0) < 0.08


def test_dart_perturbations_are_marked_and_corrected():
    """DART mistakes mid-walk (a wrong lateral / yaw bin, a held forward bin, an early stop): each is
    written to the marks list with its kind and interval, the bins during it are the mistake's, and the
    closed loop still brings the base to its stop pose afterwards."""
    from dataclasses import replace

    from egohumanoid.demos.teleop import PERTURBATION_KINDS

    tier = replace(get_tier("proficient"), dart_rate_hz=1.5, dart_s=(0.3, 0.5), walk_pause_rate_hz=0.0)
    kinds = set()
    for seed in range(4):
        w = TeleopWalk.wrap(Walk((2.0, 0.5), 0.0), tier, np.random.default_rng(seed))
        w.marks = []
        ts, ps, bs = _walk_sim(w, seconds=40.0)
        assert w.marks, "no perturbation in a 2 m walk at 1.5 per second"
        goal = np.array([2.0, 0.5]) + w.offset_xy
        assert np.linalg.norm(ps[-1] - goal) < 0.1, f"seed {seed}: not corrected, ended at {ps[-1]}"
        for m in w.marks:
            assert m["kind"] in PERTURBATION_KINDS + ("coast",) and m["t1_us"] > m["t0_us"]
            kinds.add(m["kind"])
            if m["kind"] == "stop":  # the bins of the frames inside an early stop are all zero
                inside = (ts * 1e6 + 1_000_000 > m["t0_us"]) & (ts * 1e6 + 1_000_000 < m["t1_us"])
                assert np.all(bs[inside] == 0)
    assert len(kinds - {"coast"}) >= 3, kinds
    # off (the default rate 0 for a tier without it): no draws, so earlier episodes replay unchanged
    plain = replace(tier, dart_rate_hz=0.0)
    a = TeleopWalk.wrap(Walk((2.0, 0.5), 0.0), plain, np.random.default_rng(0))
    a.marks = []
    _, _, bs_a = _walk_sim(a)
    assert not [m for m in a.marks if m["kind"] != "coast"]


def test_marked_mistakes_flag_the_steps_they_drove(tmp_path):
    from egohumanoid.align.episode import AlignedEpisode, Flag
    from egohumanoid.dataset.robot_labels import executed_lag_s, mark_perturbed

    n = 40
    t = 1.0 + np.arange(n) * 0.05
    ep = AlignedEpisode(
        source="robot",
        actions=spec.empty_actions(n),
        timestamps_s=t,
        frame_index=np.arange(n),
        wrist_poses=np.tile(np.eye(4), (n, 2, 1, 1)),
        flags=np.zeros(n, np.uint8),
        meta={},
    )
    assert mark_perturbed(ep, tmp_path / "none.jsonl") == 0
    marks = tmp_path / "m.jsonl"
    marks.write_text(json.dumps({"t0_us": 1_300_000, "t1_us": 1_500_000, "kind": "lateral"}) + "\n")
    lag = executed_lag_s()
    assert lag == pytest.approx(0.25)  # max_overlap 10: the switch at overlap step 5
    k = mark_perturbed(ep, marks)
    hit = (ep.flags & Flag.PERTURBED) != 0
    assert k == hit.sum() == 5 and np.all(np.flatnonzero(hit) == np.arange(11, 16))  # 1.55-1.75 s
    assert ep.flagged_share == 0.0  # a mistake is not a recording-quality flag


def test_teleop_stops_vary_inside_the_walks_tolerance():
    """The stop-pose variance stays near the band the oracle's step tolerates: the operator's stops
    spread, and end within 1.5x the step's tolerance of its goal (offsets of up to 1.2x the tolerance,
    yaw unbounded, on top of it left the cart askew and the toy beside the basket)."""
    from dataclasses import replace

    tier = replace(get_tier("mixed"), walk_overshoot_s=(0.0, 0.0), walk_pause_rate_hz=0.0)
    ends = []
    for seed in range(16):
        w = TeleopWalk.wrap(Walk((1.0, 0.0), 0.0, tol_m=0.04, tol_y_m=0.06), tier, np.random.default_rng(seed))
        assert np.all(np.abs(w.offset_fs) <= [0.02, 0.03]) and abs(w.offset_yaw) <= 0.5 * math.radians(5.0)
        _, ps, _ = _walk_sim(w)
        ends.append(ps[-1])
    err = np.abs(np.array(ends) - [1.0, 0.0])
    assert np.all(err[:, 0] <= 1.5 * 0.04 + 0.005) and np.all(err[:, 1] <= 1.5 * 0.06 + 0.005), err.max(axis=0)
    assert np.std(np.array(ends)[:, 0]) > 3e-3, "stop poses still vary"
    # the offset is forward/sideways of the goal's heading
    w = TeleopWalk.wrap(Walk((0.0, 0.0), math.pi / 2, tol_m=0.04), tier, np.random.default_rng(1))
    here = Observation(
        timestamp_us=0,
        seq=0,
        image=None,
        base_pos=np.zeros(3),
        base_quat=np.array([1.0, 0, 0, 0]),
        ee_poses_base=np.tile(np.eye(4), (2, 1, 1)),
    )
    xy, _ = w.goal(here)
    np.testing.assert_allclose(xy, [-w.offset_fs[1], w.offset_fs[0]], atol=1e-12)


def test_teleop_walk_nudges_near_the_goal_without_a_reaction_each_time():
    """Near its goal a walk alternates bin and stop (its stop-early lead): one correction, which the
    operator makes without a new reaction delay before every 50 ms nudge (that left the base creeping
    for the rest of a Toy Transfer episode: one nudge per 0.4 s). A real stop still gets one."""
    from dataclasses import replace

    tier = replace(get_tier("mixed"), stop_sigma_frac=0.0, walk_overshoot_s=(0.0, 0.0), walk_pause_rate_hz=0.0)
    plain = Walk((0.05, 0.0), 0.0, tol_m=0.03, lead_m=0.03, settle_frames=200)
    w = TeleopWalk.wrap(
        Walk((0.05, 0.0), 0.0, tol_m=0.03, lead_m=0.03, settle_frames=200), tier, np.random.default_rng(0)
    )

    def obs(k):  # a base that does not move: the walk keeps correcting
        return Observation(
            timestamp_us=1_000_000 + k * 50_000,
            seq=k,
            image=None,
            base_pos=np.array([0.0, 0, 0.75]),
            base_quat=np.array([1.0, 0, 0, 0]),
            ee_poses_base=np.tile(np.eye(4), (2, 1, 1)),
        )

    duty = [np.mean([step.row(obs(k))[spec.LOCOMOTION][0] != 0 for k in range(60)]) for step in (plain, w)]
    assert duty[0] == pytest.approx(0.5, abs=0.05), "the plain walk alternates nudge and stop"
    assert duty[1] >= duty[0] - 0.1, f"the operator nudges as often (after one reaction at the start): {duty}"


def test_teleop_wraps_every_oracle_step(tmp_path):
    from egohumanoid.tasks.oracle import ORACLES
    from egohumanoid.tasks.scene import write_task_scene

    for task, cls in ORACLES.items():
        pol = TeleopPolicy(cls(write_task_scene(tmp_path, task, "lab", 2)), "proficient", 5)
        kinds = [type(s) for s in pol.oracle.queue]
        plain = [type(s) for s in cls(write_task_scene(tmp_path, task, "lab", 2)).queue]
        assert len(kinds) == len(plain)
        for k, p in zip(kinds, plain):
            if issubclass(p, Walk):  # the operator mixed in above the step's own class (e.g. a LazyWalk)
                assert issubclass(k, TeleopWalk) and issubclass(k, p) and (k is TeleopWalk) == (p is Walk), (k, p)
            else:
                assert k is ScriptStep
    # a Walk subclass that plans its goal on its first frame keeps planning it; the operator's offset on top
    from egohumanoid.tasks.oracle_cart import LazyWalk

    lazy = TeleopWalk.wrap(
        LazyWalk(lambda obs: ((obs.base_pos[0] + 2.0, 0.5), 0.3)), get_tier("mixed"), np.random.default_rng(3)
    )
    here = Observation(
        timestamp_us=0,
        seq=0,
        image=None,
        base_pos=np.array([1.0, 0, 0.75]),
        base_quat=np.array([1.0, 0, 0, 0]),
        ee_poses_base=np.tile(np.eye(4), (2, 1, 1)),
    )
    xy, yaw = lazy.goal(here)
    assert np.allclose(xy, np.array([3.0, 0.5]) + lazy.offset_xy) and yaw == pytest.approx(0.3 + lazy.offset_yaw)
    assert np.any(lazy.offset_xy != 0) and type(lazy).__name__ == "TeleopLazyWalk"
    # a frame without a fresh robot state: the previous chunk goes on from this frame's time
    pol = TeleopPolicy(
        ORACLES["pillow_placement"](write_task_scene(tmp_path, "pillow_placement", "lab", 2)), "mixed", 1
    )
    obs = Observation(
        timestamp_us=1_000_000,
        seq=0,
        image=None,
        base_pos=np.array([0, 0, 0.75]),
        base_quat=np.array([1.0, 0, 0, 0]),
        ee_poses_base=np.tile(np.eye(4), (2, 1, 1)),
    )
    first = pol.infer(obs)
    stale = pol.infer(Observation(timestamp_us=1_150_000, seq=3, image=None))
    assert stale.shape == first.shape and np.array_equal(stale[:-3], first[3:]) and pol.stale_frames == 1
    with pytest.raises(ValueError, match="unknown operator tier 'expert'"):
        get_tier("expert")


def test_demo_monitor_ends_the_run_a_tail_after_success_and_at_once_otherwise(tmp_path):
    """The sim's monitor of a recorded episode: a trial that is not won ends the run at once (here the
    time limit, the robot standing still); a won one ``tail_s`` later, so the episode keeps its last second."""
    from egohumanoid.dataset.robot import DemoMonitor
    from egohumanoid.sim.config import load_sim_config
    from egohumanoid.sim.fake_robot import FakeRobot
    from egohumanoid.sim.scenes import get_scene, model_path
    from egohumanoid.tasks.scene import write_task_scene

    cfg = load_sim_config()
    if not model_path(cfg).exists():
        pytest.skip("robot model not generated (egohumanoid model generate)")
    scene = get_scene(f"file:{write_task_scene(tmp_path, 'pillow_placement', 'lab', 1)}", cfg)

    def frames_until_stop(mon, robot, most=200):
        for i in range(most):
            if mon.on_frame():
                return i
            for _ in range(cfg.camera_every_n_steps):
                robot.step()
            robot.forward_kinematics()
        return None

    robot = FakeRobot(scene, cfg)
    mon = DemoMonitor(robot, time_limit_s="0.5", tail_s="1.0")
    assert frames_until_stop(mon, robot) == 10 and mon.tracker.result.ended == "time_limit"
    robot = FakeRobot(scene, cfg)
    mon = DemoMonitor(robot, tail_s="1.0")
    assert frames_until_stop(mon, robot, most=5) is None
    r = mon.tracker.result  # as the tracker leaves a won trial
    r.stages, r.ended, r.t_end_s = [True] * len(r.stages), "success", robot.time_s
    assert frames_until_stop(mon, robot) == 20
    with pytest.raises(ValueError, match="tail_s must be >= 0"):
        DemoMonitor(robot, tail_s="-1")


# ---------------------------------------------------------------- LeRobot v3.0


def _items(n_eps=3):
    from egohumanoid.formats.lerobot import ExportItem

    out = []
    for e in range(n_eps):
        n = 20 + 7 * e
        a = spec.empty_actions(n)
        a[:, 0] = np.linspace(0, 0.01 * (e + 1), n)
        a[:, 12] = (np.arange(n) % 3) - 1
        out.append(
            ExportItem(
                actions=a,
                task="carry it" if e != 1 else "place it",
                source="robot",
                frames=lambda n=n, e=e: (np.full((48, 64, 3), 40 * e + 10, np.uint8) for _ in range(n)),
                name=f"ep{e}",
                tags={"scene_style": f"s{e}", "operator_tier": "mixed"},
            )
        )
    return out


def test_v3_layout_and_verification(tmp_path, monkeypatch):
    import pyarrow.parquet as pq

    from egohumanoid.formats import lerobot_v3 as v3
    from egohumanoid.formats.video import VideoFrames

    monkeypatch.setattr(v3, "EPISODES_PER_VIDEO_FILE", 2)
    root = v3.write_lerobot_v3(_items(), tmp_path / "ds")
    info = json.loads((root / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["total_episodes"] == 3 and info["total_frames"] == 20 + 27 + 34
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    assert info["video_path"] == "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
    assert (root / "data/chunk-000/file-000.parquet").exists()
    assert (root / "meta/episodes/chunk-000/file-000.parquet").exists() and (root / "meta/stats.json").exists()
    tasks = pq.read_table(root / "meta/tasks.parquet")
    assert tasks.to_pylist() == [{"task_index": 0, "task": "carry it"}, {"task_index": 1, "task": "place it"}]
    assert json.loads(tasks.schema.metadata[b"pandas"])["index_columns"] == ["task"]  # pandas: index = task
    eps = v3.read_episodes_v3(root)
    assert [e["length"] for e in eps] == [20, 27, 34]
    assert [e["dataset_from_index"] for e in eps] == [0, 20, 47]
    assert [e["videos/observation.images.ego/file_index"] for e in eps] == [0, 0, 1]
    assert eps[1]["videos/observation.images.ego/from_timestamp"] == pytest.approx(1.0)
    assert eps[2]["videos/observation.images.ego/from_timestamp"] == 0.0
    assert [e["scene_style"] for e in eps] == ["s0", "s1", "s2"] and eps[0]["tasks"] == ["carry it"]
    # the second episode's frames sit in file-000 after the first's
    with VideoFrames(root / "videos/observation.images.ego/chunk-000/file-000.mp4", recording_t0_ns=0) as v:
        assert len(v) == 47
        f = list(v.frames([25]))[0]
        assert f.shape == (224, 224, 3) and abs(float(f.mean()) - 50) < 4
    data = pq.read_table(root / "data/chunk-000/file-000.parquet")
    acts = np.asarray(data.column("action").to_pylist())[20:47]
    assert np.allclose(acts, _items()[1].actions)
    # the verifier catches a broken episode window
    bad = [dict(e) for e in eps]
    bad[1]["dataset_to_index"] += 1
    import pyarrow as pa

    pq.write_table(pa.Table.from_pylist(bad), root / "meta/episodes/chunk-000/file-000.parquet")
    with pytest.raises(v3.ExportError, match="episode 1"):
        v3.verify_lerobot_v3(root)


def _lerobot_python() -> str | None:
    """The optional LeRobot environment (scripts/lerobot_venv.sh: LeRobot 0.4.4 and the torch it
    supports, beside the project's venv, whose torch LeRobot's pins exclude)."""
    for p in (os.environ.get("EGOHUMANOID_LEROBOT_PYTHON"), str(HERE.parents[2] / ".venv-lerobot" / "bin" / "python")):
        if p and Path(p).exists():
            return p
    return None


@pytest.mark.parametrize("fmt", ["v2.1", "v3.0"])
def test_export_loads_with_lerobot_itself(tmp_path, fmt):
    """LeRobot's own reader (v3.0: LeRobotDataset; v2.1: LeRobot's v2.1 -> v3.0 converter, which reads
    it with its v2.1 loaders, then LeRobotDataset) gives back our episodes, tasks, actions and frames."""
    py = _lerobot_python()
    if py is None:
        pytest.skip(
            "optional: LeRobot is not installed beside the project (scripts/lerobot_venv.sh makes "
            ".venv-lerobot, ~8 GB; or set EGOHUMANOID_LEROBOT_PYTHON)"
        )
    from egohumanoid.formats.lerobot import write_lerobot
    from egohumanoid.formats.lerobot_v3 import write_lerobot_v3

    items = _items()
    root = (write_lerobot_v3 if fmt == "v3.0" else write_lerobot)(items, tmp_path / "ds")
    r = subprocess.run(
        [
            py,
            str(HERE.parents[2] / "scripts" / "lerobot_load.py"),
            str(root),
            "--index",
            "0",
            "--index",
            "25",
            "--index",
            "80",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    got = json.loads(r.stdout.strip().splitlines()[-1])
    assert got["exported_as"] == fmt and got["codebase_version"] == "v3.0"
    assert got["num_episodes"] == 3 and got["num_frames"] == 81 and got["fps"] == 20
    assert {"action", "observation.images.ego", "task_index", "timestamp"} <= set(got["features"])
    f0, f25, f80 = got["frames"]
    assert (f0["task"], f25["task"], f80["task"]) == ("carry it", "place it", "carry it")
    assert (f0["episode_index"], f25["episode_index"], f80["episode_index"]) == (0, 1, 2)
    np.testing.assert_allclose(f25["action"], items[1].actions[5], atol=1e-6)
    np.testing.assert_allclose(f80["action"], items[2].actions[-1], atol=1e-6)
    for f, grey in ((f0, 10), (f25, 50), (f80, 90)):  # each episode's frames, in order
        assert f["observation.images.ego"]["shape"] == [3, 224, 224]
        assert abs(f["observation.images.ego"]["mean"] * 255 - grey) < 4


# ---------------------------------------------------------------- the build's plumbing


def _plan(out, **kw):
    from egohumanoid.dataset.build import BuildPlan

    base = dict(
        tasks=["pillow_placement"],
        robot_episodes=0,
        human_episodes=5,
        human_styles=2,
        out=out,
        human_fn=SAMPLE_HUMAN,
        plot=True,
    )
    return BuildPlan(**{**base, **kw})


@pytest.mark.slow
def test_build_human_plumbing_yield_errors_tags_and_resume(tmp_path):
    from egohumanoid.dataset.build import build
    from egohumanoid.tasks.config import default_config

    out = tmp_path / "b"
    r = build(_plan(out), "local", 1)["pillow_placement"]
    # seeds 50000..50004: 50003 fails its detectors (kept out), 50004 raises (an error; the others go on)
    assert r.ok["human"] == 3 and r.failed["human"] == 1 and r.yield_("human") == 0.75
    assert [e["episode"] for e in r.errors] == ["human/bedroom_oak-50004"] and "broken recording" in r.errors[0][
        "error"
    ]
    styles = default_config().family("pillow_placement").styles("generalized")[:2]
    ds = out / "pillow_placement" / "human"
    eps = [json.loads(x) for x in (ds / "meta" / "episodes.jsonl").read_text().splitlines()]
    assert [e["scene_style"] for e in eps] == [styles[0], styles[1], styles[0]]
    assert all(e["source"] == "human" and e["task_name"] == "pillow_placement" for e in eps)
    assert [json.loads(x)["task"] for x in (ds / "meta" / "tasks.jsonl").read_text().splitlines()] == [
        default_config().task("pillow_placement").instruction
    ]
    assert (out / "pillow_placement" / "dataset.png").stat().st_size > 10_000
    assert not (out / "pillow_placement" / "robot").exists()
    # resume: finished episodes (kept and failed) are reused, the export is not redone
    marks = {p: p.stat().st_mtime_ns for p in (out / "pillow_placement" / "episodes").rglob("outcome.json")}
    info_mtime = (ds / "meta" / "info.json").stat().st_mtime_ns
    r2 = build(_plan(out, plot=False), "local", 1)["pillow_placement"]
    assert r2.ok == r.ok and r2.failed == r.failed and len(r2.errors) == 1  # only the broken one is retried
    assert {p: p.stat().st_mtime_ns for p in marks} == marks
    assert (ds / "meta" / "info.json").stat().st_mtime_ns == info_mtime
    # a missing human generator is reported, not a crash; the robot side would go on
    r3 = build(_plan(tmp_path / "c", human_fn="egohumanoid.dataset.no_such_module:build_human_episode"), "local", 1)[
        "pillow_placement"
    ]
    assert r3.ok["human"] == 0 and "not installed" in r3.skipped[0]


@pytest.mark.slow
def test_build_on_ray_gives_the_local_episodes(tmp_path, monkeypatch):
    import ray  # noqa: F401  (requirements.txt installs it)

    from egohumanoid.dataset.build import build

    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(HELPERS), os.environ.get("PYTHONPATH", "")]))
    r = build(_plan(tmp_path / "ray", human_episodes=4, fmt="v3.0", plot=False), "ray", 2)["pillow_placement"]
    assert r.ok["human"] == 3 and r.failed["human"] == 1 and not r.errors
    from egohumanoid.formats.lerobot_v3 import read_episodes_v3

    assert len(read_episodes_v3(tmp_path / "ray" / "pillow_placement" / "human")) == 3


@pytest.mark.slow
def test_bench_dataset_reports_rates_per_stage(tmp_path):
    from egohumanoid.bench.dataset import measure

    res = measure("pillow_placement", 0, 2, "v2.1", tmp_path / "bench", human_fn=SAMPLE_HUMAN)
    assert res["wall_s"] > 0 and res["cpu_s"] > 0 and not res["errors"]
    assert res["per_kind"]["human"]["episodes"] == 2 and res["per_kind"]["human"]["kept"] == 2
    for stage in ("human_generate", "export_human"):
        st = res["stages"][stage]
        assert st["wall_s_per_episode"] > 0 and st["episodes_per_hour_one_worker"] == pytest.approx(
            3600.0 / st["wall_s_per_episode"]
        )
    assert res["stages"]["export_human"]["episodes_per_hour_all_cores"] > 0
    assert res["per_kind"]["human"]["wall_s_per_episode"] < res["wall_s"]  # the whole build, not one stage
    # no robot episode: nothing to store compact (the real figures: docs/measured_figures.md, Dataset disk)
    assert res["disk"]["bytes_per_kept_episode"] is None and res["disk"]["labels_identical"] is None


def test_cli_rejects_bad_input(tmp_path, capsys):
    assert cli_main(["dataset", "build", "--task", "pilow_placement", "--out", str(tmp_path / "x")]) == 2
    assert "did you mean 'pillow_placement'" in capsys.readouterr().err
    assert (
        cli_main(
            ["dataset", "build", "--task", "pillow_placement", "--human-styles", "9", "--out", str(tmp_path / "x")]
        )
        == 2
    )
    assert "--human-styles must be 1..6" in capsys.readouterr().err
    (tmp_path / "f").write_text("")
    assert cli_main(["dataset", "build", "--task", "all", "--out", str(tmp_path / "f")]) == 2
    assert "is a file" in capsys.readouterr().err
    assert (
        cli_main(
            [
                "dataset",
                "build",
                "--task",
                "all",
                "--robot-episodes",
                "0",
                "--human-episodes",
                "0",
                "--out",
                str(tmp_path / "y"),
            ]
        )
        == 2
    )
    assert cli_main(["dataset", "build", "--task", "all", "--tiers", "expert", "--out", str(tmp_path / "y")]) == 2
    assert "unknown operator tier" in capsys.readouterr().err


def test_summary_keeps_the_tasks_earlier_runs_built(tmp_path, capsys):
    from egohumanoid.dataset.build import TaskReport
    from egohumanoid.dataset.build_cli import write_summary

    path = tmp_path / "summary.json"
    # a summary written before per-task "build" entries existed: its run is the file's top level
    path.write_text(
        json.dumps(
            {
                "plan": {"tasks": ["toy_transfer"]},
                "wall_time_s": 7.0,
                "tasks": {"toy_transfer": TaskReport("toy_transfer").as_dict()},
            }
        )
    )
    first = TaskReport("trash_disposal", ok={"robot": 3, "human": 0})
    write_summary(path, {"plan": {"tasks": ["trash_disposal"]}, "wall_time_s": 5.0}, {"trash_disposal": first})
    redo = TaskReport("toy_transfer", ok={"robot": 0, "human": 2})
    s = write_summary(
        path,
        {"plan": {"tasks": ["pillow_placement", "toy_transfer"]}, "wall_time_s": 9.0},
        {"pillow_placement": TaskReport("pillow_placement"), "toy_transfer": redo},
    )
    assert json.loads(path.read_text()) == s
    assert list(s["tasks"]) == ["pillow_placement", "trash_disposal", "toy_transfer"]  # the suite's order
    assert s["wall_time_s"] == 9.0 and s["plan"]["tasks"] == ["pillow_placement", "toy_transfer"]
    assert (
        s["tasks"]["trash_disposal"]["ok"]["robot"] == 3 and s["tasks"]["trash_disposal"]["build"]["wall_time_s"] == 5.0
    )
    assert s["tasks"]["toy_transfer"]["ok"]["human"] == 2 and s["tasks"]["toy_transfer"]["build"]["wall_time_s"] == 9.0
    path.write_text("{not json")  # a broken file is replaced, and said so
    s = write_summary(path, {"wall_time_s": 1.0}, {"cart_stowing": TaskReport("cart_stowing")})
    assert list(s["tasks"]) == ["cart_stowing"] and "replacing the unreadable" in capsys.readouterr().err
    old = {"plan": {}, "tasks": {"trash_disposal": TaskReport("trash_disposal").as_dict()}}
    path.write_text(json.dumps(old))
    s = write_summary(path, {"wall_time_s": 2.0}, {"cart_stowing": TaskReport("cart_stowing")})
    assert s["tasks"]["trash_disposal"]["build"] == {"plan": {}}


# ---------------------------------------------------------------- through the real stack


def _build_one_pillow_episode(out: Path, *extra: str) -> subprocess.CompletedProcess:
    """``dataset build`` of one proficient Pillow Placement episode (seed 3) into ``out``."""
    env = dict(os.environ, MUJOCO_GL="egl")
    args = ["--task", "pillow_placement", "--robot-episodes", "1", "--human-episodes", "0", "--seed", "3"]
    r = subprocess.run(
        [sys.executable, "-m", "egohumanoid.cli", "dataset", "build", *args, *extra, "--out", str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=1500,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return r


def _folder_bytes(p: Path) -> int:
    return sum(f.stat().st_size for f in p.rglob("*") if f.is_file())


def _dataset_files(root: Path) -> tuple[dict, dict]:
    """A LeRobot export: {name: bytes} of its files but the videos, {name: decoded frames} of those."""
    import av

    files = {str(p.relative_to(root)): p for p in sorted(root.rglob("*")) if p.is_file()}
    frames = {}
    for k, p in files.items():
        if p.suffix == ".mp4":
            with av.open(str(p)) as c:
                frames[k] = [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
    return {k: p.read_bytes() for k, p in files.items() if p.suffix != ".mp4"}, frames


#: The disk target of a kept robot episode (issue 24), its run stored compact (dataset/robot.py).
EPISODE_BYTES_MAX = 20_000_000


@pytest.mark.integration
@pytest.mark.slow
def test_robot_episode_recorded_exported_and_reexecuted(tmp_path):
    """One proficient teleop episode of Pillow Placement through `dataset build` (lock-step run ended by the
    sim's monitor after success, referee, aligner, its run stored compact, export v2.1), then (--replay-check
    1) its recorded actions replayed open loop in the same scene reproduce the episode's stage success. The
    same episode built with --keep-raw-logs (the older form: raw LCM log, ego.mp4) and then stored compact
    by a build reusing it exports the same dataset, gives its log back byte for byte and its labels
    re-aligned bit for bit."""
    from egohumanoid.sim.config import load_sim_config
    from egohumanoid.sim.scenes import model_path

    if not model_path(load_sim_config()).exists():
        pytest.skip("robot model not generated (egohumanoid model generate)")
    from egohumanoid.align.episode import AlignedEpisode

    out = tmp_path / "b"
    r = _build_one_pillow_episode(out, "--replay-check", "1")
    task = json.loads((out / "summary.json").read_text())["tasks"]["pillow_placement"]
    assert task["ok"]["robot"] == 1 and task["yield"]["robot"] == 1.0, task
    job = out / "pillow_placement" / "episodes" / "robot" / "proficient-300000"
    # issue 24: the run is stored compact (its log xz-compressed, every camera frame in a lossless video)
    runfiles = sorted(p.name for p in (job / "run").iterdir())
    assert "lcm.log" not in runfiles and {"lcm.log.xz", "lcm.log.camera.mp4"} <= set(runfiles), runfiles
    assert not (job / "ego.mp4").exists() and not (job / "replay" / "lcm.log").exists()
    assert _folder_bytes(job) <= EPISODE_BYTES_MAX, _folder_bytes(job)
    outcome = json.loads((job / "outcome.json").read_text())
    assert outcome["stages"] == {"carry": True, "place": True} and outcome["tier"] == "proficient"
    ep = AlignedEpisode.load(job / "aligned.npz")
    assert ep.source == "robot" and len(ep) == outcome["frames"] and ep.meta["referee_max_error_m"] < 1e-4
    # the sim's monitor ended the run RUN_TAIL_S after the last stage; the episode is cut TAIL_S after it
    from egohumanoid.dataset.robot import RUN_TAIL_S, TAIL_S

    sim = json.loads((job / "run" / "sim_summary.json").read_text())
    t_end = sim["monitor"]["t_end_s"]
    assert sim["monitor"]["stopped_run"] and sim["monitor"]["success"]
    assert sim["sim_time_s"] == pytest.approx(t_end + RUN_TAIL_S, abs=0.06) and sim["sim_time_s"] < 39.0
    t0 = load_sim_config().lockstep.start_time_us * 1e-6
    assert ep.timestamps_s[-1] - t0 == pytest.approx(t_end + TAIL_S, abs=0.06)
    assert set(np.unique(ep.actions[:, spec.LOCOMOTION.start])) <= {-1.0, 0.0, 1.0}
    assert np.any(ep.actions[:, spec.LOCOMOTION.start] == 1) and np.any(ep.actions[:, spec.GRIPPER] == 0)
    eps = [
        json.loads(x) for x in (out / "pillow_placement" / "robot" / "meta" / "episodes.jsonl").read_text().splitlines()
    ]
    assert eps[0]["operator_tier"] == "proficient" and eps[0]["source"] == "robot" and eps[0]["length"] == len(ep)
    # issue 23 item 1: the frames training reads are the frames the policy sees live, bit for bit: the
    # export's video decodes to the raw rendered camera frames, and the training cache at the model's
    # size is what the live policy's preprocessing makes of them
    from egohumanoid.formats.robot_lcm import read_robot_log
    from egohumanoid.learn.data import LeRobotSource
    from egohumanoid.policy.vla import VlaPolicy

    raw = list(read_robot_log(job / "run").camera_frames(ep.frame_index[[0, len(ep) // 2, len(ep) - 1]]))
    src = LeRobotSource(out / "pillow_placement" / "robot", 96, cache_dir=tmp_path / "cache")
    pre = VlaPolicy.__new__(VlaPolicy)  # its preprocessing alone (no checkpoint needed)
    from types import SimpleNamespace

    import torch

    pre.torch, pre.cfg = torch, SimpleNamespace(model=SimpleNamespace(image_size=96))
    for k, i in enumerate([0, len(ep) // 2, len(ep) - 1]):
        np.testing.assert_array_equal(src.frames[i], pre.preprocess(raw[k])[0].numpy())
    # §4: re-executing the recorded actions reproduces the episode's stage success
    replay = task["replay"]
    assert replay["episodes"] == 1 and replay["reproduced"] == 1, replay
    assert replay["per_episode"][0]["stages"] == outcome["stages"]
    from egohumanoid.dataset.robot import time_limit_s

    # scored with the demonstration's time limit (an operator's), not the shorter one a policy gets
    assert replay["per_episode"][0]["time_limit_s"] == time_limit_s("pillow_placement") > 40.0
    assert "replay check: 1/1" in r.stdout
    # the labels are the locomotion bins the controller executed, so the replay walks the same path
    # (thresholding the jerk-limited velocity instead left this episode's replay 6.6 cm off)
    assert replay["per_episode"][0]["final_base_distance_m"] < 0.01, replay
    # labels made by an older aligner are re-derived from the kept log when a build reuses the
    # episode (nothing re-simulated), and the dataset is exported again
    from egohumanoid.dataset.robot_labels import ROBOT_LABELS_VERSION

    assert ep.meta["labels_version"] == ROBOT_LABELS_VERSION
    stale = AlignedEpisode.load(job / "aligned.npz")
    stale.actions[:, spec.LOCOMOTION] = 0.0
    stale.meta["labels_version"] = 1
    stale.save(job / "aligned.npz")
    from egohumanoid.dataset.build import BuildPlan, build

    rep = build(BuildPlan(tasks=["pillow_placement"], robot_episodes=1, human_episodes=0, seed=3, out=out, plot=False))[
        "pillow_placement"
    ]
    assert not rep.errors and rep.ok["robot"] == 1, rep.as_dict()
    again = AlignedEpisode.load(job / "aligned.npz")
    np.testing.assert_array_equal(again.actions, ep.actions)
    assert again.meta["labels_version"] == ROBOT_LABELS_VERSION and again.meta["stages"] == ep.meta["stages"]
    import hashlib

    manifest = json.loads((out / "pillow_placement" / "robot.export.json").read_text())
    assert manifest["sha1"] == [hashlib.sha1((job / "aligned.npz").read_bytes()).hexdigest()]
    # the same episode in the older form (raw LCM log ~100 MB, a step video), then stored compact by a
    # build that reuses it: the same export, byte for byte but the videos, whose decoded frames are the
    # same (the same episode: two runs of one job may differ in the last bits of a double)
    old = tmp_path / "old"
    _build_one_pillow_episode(old, "--keep-raw-logs")
    oldjob = old / "pillow_placement" / "episodes" / "robot" / "proficient-300000"
    assert (oldjob / "run" / "lcm.log").exists() and (oldjob / "ego.mp4").exists()
    before = _folder_bytes(oldjob)
    assert before > 5 * EPISODE_BYTES_MAX, before
    old_files, old_frames = _dataset_files(old / "pillow_placement" / "robot")
    raw_sha = hashlib.sha1((oldjob / "run" / "lcm.log").read_bytes()).hexdigest()
    kept = AlignedEpisode.load(oldjob / "aligned.npz")
    import shutil

    (old / "pillow_placement" / "robot.export.json").unlink()  # exported again, from the compact form
    shutil.rmtree(old / "pillow_placement" / "robot")
    rep = build(BuildPlan(tasks=["pillow_placement"], robot_episodes=1, human_episodes=0, seed=3, out=old, plot=False))[
        "pillow_placement"
    ]
    assert not rep.errors and rep.ok["robot"] == 1, rep.as_dict()
    assert not (oldjob / "run" / "lcm.log").exists() and not (oldjob / "ego.mp4").exists()
    assert _folder_bytes(oldjob) <= EPISODE_BYTES_MAX, _folder_bytes(oldjob)
    files, frames = _dataset_files(old / "pillow_placement" / "robot")
    assert files.keys() == old_files.keys() and all(files[k] == old_files[k] for k in files), [
        k for k in files if files[k] != old_files.get(k)
    ]
    assert frames.keys() == old_frames.keys() and frames
    for k, fr in frames.items():
        assert len(fr) == len(old_frames[k]) and all(np.array_equal(a, b) for a, b in zip(fr, old_frames[k])), k
    # the original log back byte for byte, the same labels re-aligned from the compact one
    from egohumanoid.align.actions import align_robot_episode
    from egohumanoid.formats.lcm_compact import restore_log

    restore_log(oldjob / "run" / "lcm.log.xz", tmp_path / "restored.log")
    assert hashlib.sha1((tmp_path / "restored.log").read_bytes()).hexdigest() == raw_sha
    realigned = align_robot_episode(oldjob / "run")
    end = len(kept)  # the episode is the aligned run cut 1 s after its last stage
    for k in ("actions", "timestamps_s", "frame_index", "wrist_poses", "velocities", "grasp_signal", "base_poses"):
        np.testing.assert_array_equal(getattr(realigned, k)[:end], getattr(kept, k), err_msg=k)


@pytest.mark.integration
def test_a_failed_robot_episode_keeps_what_explains_it_not_its_log(tmp_path):
    """A robot episode kept out (here: out of time after 0.5 s) keeps its outcome, the run's report, sim
    summary and trajectory, not the run's LCM log (issue 24)."""
    from egohumanoid.sim.config import load_sim_config
    from egohumanoid.sim.scenes import model_path

    if not model_path(load_sim_config()).exists():
        pytest.skip("robot model not generated (egohumanoid model generate)")
    from egohumanoid.dataset.jobs import RobotJob, load_outcome
    from egohumanoid.dataset.robot import build_robot_episode

    job = RobotJob("pillow_placement", 1, "proficient", tmp_path / "ep", path="inproc", referee=False)
    o = build_robot_episode(job, time_limit=0.5)
    assert not o.ok and "time" in o.reason and load_outcome(job.out_dir) == o
    run = {p.name for p in (job.out_dir / "run").iterdir()}
    assert {"sim_summary.json", "report.json", "trajectory.npy"} <= run, run
    assert not run & {"lcm.log", "lcm.log.xz", "lcm.log.camera.mp4"}, run


def test_dataset_status_counts_kept_left_and_time(tmp_path, capsys):
    from egohumanoid.cli import main as cli_main
    from egohumanoid.dataset.jobs import EpisodeOutcome
    from egohumanoid.dataset.status_cli import status

    root = tmp_path / "toy_transfer" / "episodes"
    for i in range(4):
        d = root / "robot" / f"proficient-{i}"
        d.mkdir(parents=True)
        EpisodeOutcome(
            kind="robot",
            task="toy_transfer",
            style="lab_stand",
            trial_seed=i,
            ok=i != 3,
            frames=100,
            reason=None if i != 3 else "stage place failed: timeout",
            tier="proficient",
            seconds_per_stage={"generate": 50.0, "generate_cpu": 40.0, "score": 5.0},
        ).save(d)
    (root / "robot" / "mixed-4").mkdir()  # started, not finished
    r = status(tmp_path, {"robot": 10, "human": 150}, cores=2)["tasks"]["toy_transfer"]["robot"]
    assert (r["finished"], r["kept"], r["kept_out"], r["unfinished"], r["frames"], r["left"]) == (4, 3, 1, 1, 300, 6)
    assert r["cpu_s_per_episode"] == pytest.approx(45.0)  # CPU where measured, wall where not
    assert r["hours_left_on_cores"] == pytest.approx(6 * 45.0 / 2 / 3600)
    assert r["reasons"] == {"stage place failed: timeout": 1}
    assert cli_main(["dataset", "status", str(tmp_path), "--robot-episodes", "10"]) == 0
    assert "toy_transfer" in capsys.readouterr().out
    assert cli_main(["dataset", "status", str(tmp_path / "nowhere")]) == 2


def test_demonstrations_get_longer_than_an_eval_trial(tmp_path):
    from egohumanoid.dataset.robot import time_limit_s
    from egohumanoid.demos.teleop import load_teleop_config
    from egohumanoid.tasks.config import default_config

    f = load_teleop_config().episode_time_limit_factor
    assert f >= 1.0
    assert time_limit_s("toy_transfer") == pytest.approx(default_config().task("toy_transfer").time_limit_s * f)
    from egohumanoid.config import ConfigError

    bad = (
        (Path(__file__).parents[3] / "config" / "teleop.yaml")
        .read_text()
        .replace("episode_time_limit_factor: 1.5", "episode_time_limit_factor: 0.5")
    )
    (tmp_path / "teleop.yaml").write_text(bad)
    with pytest.raises(ConfigError, match="episode_time_limit_factor must be a number >= 1"):
        load_teleop_config(str(tmp_path / "teleop.yaml"))


def test_a_replay_that_cannot_run_is_said_at_once_and_kept_in_the_summary(tmp_path, capsys):
    """The replay check of an episode whose files are gone: an error line on stderr naming it, an
    entry in the task's errors, no replay figures (nothing was checked), and the build goes on."""
    from egohumanoid.dataset.build import BuildPlan, TaskReport, replay_check
    from egohumanoid.dataset.jobs import EpisodeOutcome

    gone = tmp_path / "robot" / "proficient-7"
    o = EpisodeOutcome(ok=True, kind="robot", task="trash_disposal", style="lab_bin", trial_seed=7,
                       aligned_path=gone / "aligned.npz", frames=10)  # fmt: skip
    plan = BuildPlan(tasks=["trash_disposal"], robot_episodes=1, human_episodes=0, out=tmp_path, replay_check=-1)
    reports = {"trash_disposal": TaskReport("trash_disposal")}
    replay_check(plan, {"trash_disposal": [o]}, "local", 1, reports)
    err = capsys.readouterr().err
    assert "replay check trash_disposal/proficient-7: error:" in err, err
    (e,) = reports["trash_disposal"].errors
    assert e["episode"] == "robot replay proficient-7" and reports["trash_disposal"].replay == {}


def test_the_human_recording_reaches_every_human_job(tmp_path):
    """``--human-recording`` (``BuildPlan.human_recording``) is each human job's; a name it does not know is
    refused by the CLI before any work and by the job itself."""
    from egohumanoid.dataset.build import BuildPlan, plan_jobs
    from egohumanoid.dataset.human import build_human_episode
    from egohumanoid.dataset.jobs import HUMAN_RECORDINGS, HumanJob

    assert HUMAN_RECORDINGS[0] == "steps"  # the default
    for rec in HUMAN_RECORDINGS:
        plan = BuildPlan(
            tasks=["pillow_placement"], robot_episodes=0, human_episodes=3, out=tmp_path, human_recording=rec
        )
        _, humans = plan_jobs(plan, "pillow_placement")
        assert len(humans) == 3 and {h.recording for h in humans} == {rec}
    with pytest.raises(SystemExit):
        cli_main(["dataset", "build", "--task", "pillow_placement", "--human-recording", "raw", "--out", str(tmp_path)])
    bad = build_human_episode(HumanJob("pillow_placement", "bedroom_oak", 0, tmp_path / "j", recording="raw"))
    assert not bad.ok and "unknown recording 'raw'" in bad.reason and not (tmp_path / "j").exists()
