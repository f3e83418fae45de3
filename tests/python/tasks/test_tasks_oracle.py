"""The Pillow Placement oracle and the zero policy through the real stack (C++ controller + fake
G1 + policy client, lock-step), scored by the referee's re-simulation of the recorded run."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from lockstep_waits import sim_set_args

from egohumanoid.sim.config import load_sim_config
from egohumanoid.sim.scenes import model_path
from egohumanoid.tasks.config import load_tasks_config
from egohumanoid.tasks.oracle import CartOracle, PillowOracle, from_env, scene_sites_world
from egohumanoid.tasks.scene import build_task_scene, write_task_scene

pytestmark = pytest.mark.skipif(not model_path(load_sim_config()).exists(), reason="robot model not generated")


def test_oracle_stop_pose_faces_the_head_region(tmp_path):
    path = write_task_scene(tmp_path, "pillow_placement", "generalized", 4)
    o = PillowOracle(path)
    meta, sites = scene_sites_world(path)
    face_p, face_r = sites[meta["faces"]["bed"]]
    region = sites[meta["regions"]["target"]][0]
    n = face_r[:, 0]
    # 0.33 m out: the stop band is 0.05-0.60 m, so the teleoperator's stops (0.22-0.30 m after its
    # coast) keep 17-25 cm to the nearer edge (issue 23 item 6)
    assert np.dot(o.stop_xy - face_p[:2], n[:2]) == pytest.approx(PillowOracle.stand_off_m, abs=1e-6)
    assert PillowOracle.stand_off_m == pytest.approx(0.33)
    assert np.hypot(*(o.stop_xy - region[:2])) < 0.75
    assert abs(math.cos(o.stop_yaw) * n[0] + math.sin(o.stop_yaw) * n[1] + 1) < 1e-9, "faces the bed"
    bad = tmp_path / "trash.xml"
    bad.write_text(build_task_scene("trash_disposal", "lab", 0).spec.to_xml())
    with pytest.raises(ValueError, match="oracle needs a pillow_placement scene"):
        PillowOracle(bad)


def _run(tmp_path, name: str, policy: str, duration: float, scene) -> dict:
    """One lock-step run of ``policy`` in ``scene`` with the in-sim task monitor (the run ends when the
    trial is decided, as in `egohumanoid eval`), scored again by the referee's re-simulation."""
    env = dict(os.environ, EGOHUMANOID_TASK_SCENE=str(scene), MUJOCO_GL="egl")
    d = tmp_path / name
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "egohumanoid.cli",
            "run",
            "--scene",
            f"file:{scene}",
            "--lockstep",
            "--duration",
            str(duration),
            "--policy",
            policy,
            "--record",
            str(d),
            "--monitor",
            "egohumanoid.tasks.monitor:TaskMonitor",
            *sim_set_args(),  # the outcome is the lock-step run's: no wait gives up on a slow process
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    f = subprocess.run(
        [sys.executable, "-m", "egohumanoid.cli", "tasks", "referee", str(d)],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert f.returncode == 0, f.stderr[-3000:]
    return json.loads(f.stdout)


@pytest.mark.integration
@pytest.mark.slow
def test_oracle_places_the_pillow_and_zero_policy_scores_zero(tmp_path):
    scene = write_task_scene(tmp_path, "pillow_placement", "lab", 1)
    res = _run(tmp_path, "oracle", "python:egohumanoid.tasks.oracle:from_env", 25.0, scene)
    assert res["check"]["reproduced"] and res["check"]["max_error_m"] < 1e-6 and res["check"]["monitor_agrees"]
    assert res["success"] and res["stages"] == {"carry": True, "place": True}, res
    # scored against another time limit (a replay of a slow demonstration is scored with the
    # demonstration's, dataset/robot.py): the stage that ends after it fails on time, the one before holds
    from egohumanoid.tasks.referee import referee

    t_place, t_carry = res["stage_times_s"]["place"], res["stage_times_s"]["carry"]
    short, _ = referee(tmp_path / "oracle", time_limit_s=(t_carry + t_place) / 2)
    assert short.as_dict()["stages"] == {"carry": True, "place": False} and short.ended == "time_limit"
    assert referee(tmp_path / "oracle", time_limit_s=t_place + 5.0)[0].success
    zero = _run(tmp_path, "zero", "python:egohumanoid.tasks.oracle:ZeroPolicy", 3.0, scene)
    assert zero["score"] == 0.0 and zero["stages"] == {"carry": False, "place": False}
    assert "dropped" in zero["failure"]["reason"]
    # a run the re-simulation does not reproduce is refused, not scored
    summ = tmp_path / "zero" / "sim_summary.json"
    s = json.loads(summ.read_text())
    s["objects_world"]["pillow"][0] += 0.05
    summ.write_text(json.dumps(s))
    f = subprocess.run(
        [sys.executable, "-m", "egohumanoid.cli", "tasks", "referee", str(tmp_path / "zero")],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert f.returncode == 2 and "does not reproduce" in f.stderr


@pytest.mark.integration
@pytest.mark.slow
def test_trash_oracle_inserts_through_the_opening(tmp_path):
    scene = write_task_scene(tmp_path, "trash_disposal", "lab", 0)
    res = _run(tmp_path, "trash", "python:egohumanoid.tasks.oracle:from_env", 25.0, scene)
    assert res["check"]["reproduced"] and res["check"]["monitor_agrees"] and res["success"], res
    assert res["stages"] == {"approach": True, "insert": True}


@pytest.mark.parametrize("family,seed", [("lab", 0), ("generalized", 1), ("generalized", 2)])
def test_cart_oracle_parks_the_cart_clear_of_the_support_with_the_toy_in_reach(tmp_path, family, seed, monkeypatch):
    path = write_task_scene(tmp_path, "cart_stowing", family, seed)
    monkeypatch.setenv("EGOHUMANOID_TASK_SCENE", str(path))
    o = from_env()
    assert isinstance(o, CartOracle)
    meta, sites = scene_sites_world(path)
    edge, rot = sites[meta["faces"]["support"]]
    n = rot[:, 0]  # outward: from the support towards the cart's path
    park = o.queue[3]  # the push (after the turn in place): its stop pose
    pelvis = np.array([*park.xy, 0.0])
    # the parked cart (centred on the pelvis' line, facing the support's edge) keeps its casters clear
    assert np.dot(pelvis - edge, n) == pytest.approx(meta["cart_half_width_m"] + CartOracle.caster_clear_m, abs=1e-6)
    shoulder = pelvis + 0.15 * np.array([-math.sin(park.yaw), math.cos(park.yaw), 0.0])
    toy = sites["toy_grip"][0]
    assert np.hypot(*(toy - shoulder)[:2]) < load_tasks_config().task("cart_stowing").left_reach_m - 0.05
    assert abs(math.cos(park.yaw) * n[0] + math.sin(park.yaw) * n[1]) < 1e-9, "pushes along the edge"


def test_toy_oracle_plans_a_two_hand_grasp_and_a_place_inside_the_table_region(tmp_path):
    from egohumanoid.tasks.oracle import ToyOracle
    from egohumanoid.tasks.oracle_steps import Walk

    for seed in (0, 7):
        path = write_task_scene(tmp_path, "toy_transfer", "generalized", seed)
        o = ToyOracle(path)
        meta, sites = scene_sites_world(path)
        toy_p, toy_r = sites["toy_grip"]
        walks = [s for s in o.queue if isinstance(s, Walk)]
        grasp, last = walks[1], walks[-1]
        f = toy_r[:2, 0] / np.linalg.norm(toy_r[:2, 0])
        assert np.allclose(grasp.xy, toy_p[:2] - o.grasp_m * f) and abs(grasp.yaw - math.atan2(f[1], f[0])) < 1e-9
        # the toy, 0.281 m ahead of the pelvis at the table stop, lands inside the target region, on the table
        ahead = last.xy + 0.281 * np.array([math.cos(last.yaw), math.sin(last.yaw)])
        region_p, region_r = sites[meta["regions"]["target"]]
        local = region_r.T @ (np.append(ahead, region_p[2]) - region_p)
        half = meta["objects"]["toy"]["box_half"]
        assert abs(local[0]) < 0.45 - half[0] and abs(local[1]) < 0.18 - half[0], local
    bad = tmp_path / "trash.xml"
    bad.write_text(build_task_scene("trash_disposal", "lab", 0).spec.to_xml())
    with pytest.raises(ValueError, match="oracle needs a toy_transfer scene"):
        ToyOracle(bad)


@pytest.mark.integration
@pytest.mark.slow
def test_cart_oracle_stows_the_toy_and_pushes_on(tmp_path):
    # a store with a high shelf and a start turned against the shelf's edge: before the oracle turned
    # in place ahead of the push, the cart's caster caught the shelf's end and the cart swung round
    # (the toy then fell outside the basket); before the left hand was tucked in for the strafe, it
    # caught on the front of the shelf board, which lies above the palm's standing height
    scene = write_task_scene(tmp_path, "cart_stowing", "generalized", 70669706, "store_household")
    res = _run(tmp_path, "cart", "python:egohumanoid.tasks.oracle:from_env", 60.0, scene)  # the time limit
    assert res["check"]["reproduced"] and res["check"]["monitor_agrees"] and res["success"], res
    assert res["stages"] == {"push_to_table": True, "grasp": True, "stow": True, "push_on": True}


def test_toy_oracle_transfers_the_toy_with_both_hands(tmp_path):
    scene = write_task_scene(tmp_path, "toy_transfer", "lab", 0)
    res = _run(tmp_path, "toy", "python:egohumanoid.tasks.oracle:from_env", 60.0, scene)
    assert res["check"]["reproduced"] and res["check"]["monitor_agrees"] and res["success"], res
    assert res["stages"] == {"reach": True, "grasp": True, "carry": True, "place": True}
    events = json.loads((tmp_path / "toy" / "sim_summary.json").read_text())["grasp_events"]
    assert [(e["hand"], e["event"]) for e in events] == [("both", "attach"), ("both", "detach")], events
