"""Task scenes in the real fake robot: every task and family builds and loads, objects rest where
they should under physics, per-trial perturbations are seeded and within config, held-out styles
stay out of the generalized family, distractors do not overlap, the container's opening is real,
the bed supports the pillow, the cart slides, and the sim node runs a scene file."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from egohumanoid.config import ConfigError
from egohumanoid.sim.config import load_sim_config
from egohumanoid.sim.fake_robot import FakeRobot
from egohumanoid.sim.scenes import get_scene, model_path
from egohumanoid.tasks import stages
from egohumanoid.tasks.config import TASKS, default_config, load_tasks_config
from egohumanoid.tasks.scene import build_task_scene, resolve_style, write_task_scene
from egohumanoid.tasks.state import StateReader

SIM = load_sim_config()
pytestmark = pytest.mark.skipif(not model_path(SIM).exists(), reason="robot model not generated")


def load(tmp_path, task, family="lab", seed=0, style=None):
    path = write_task_scene(tmp_path, task, family, seed, style)
    scene = get_scene(f"file:{path}", SIM)
    return FakeRobot(scene, SIM)


def body(robot, name):
    return mujoco.mj_name2id(robot.model, mujoco.mjtObj.mjOBJ_BODY, name)


def settle(robot, steps=200):
    for _ in range(steps):
        robot.step()


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("family", ["lab", "generalized", "heldout"])
def test_every_scene_loads_and_its_objects_rest(tmp_path, task, family):
    robot = load(tmp_path, task, family, seed=5)
    meta = robot.scene.meta
    start = {n: robot.data.xipos[b].copy() for n, b in robot.scene.objects.items()}
    settle(robot)
    for name, b in robot.scene.objects.items():
        moved = np.linalg.norm(robot.data.xipos[b] - start[name])
        assert moved < 0.01, f"{name} moved {moved:.3f} m in 0.4 s of standing still"
    for _hand, obj in meta["held_at_start"].items():
        assert obj in (robot.grasp.holding(0), robot.grasp.holding(1))
    reader = StateReader(robot)
    s = reader.read()
    assert set(s.regions) == set(meta["regions"]) and set(s.faces) == set(meta["faces"])
    assert meta["instruction"] and [k for _, k in meta["stages"]]


def test_scenes_are_seeded(tmp_path):
    a = build_task_scene("trash_disposal", "generalized", 7).spec.to_xml()
    b = build_task_scene("trash_disposal", "generalized", 7).spec.to_xml()
    c = build_task_scene("trash_disposal", "generalized", 8).spec.to_xml()
    assert a == b and a != c


def test_perturbations_stay_within_config():
    cfg = default_config()
    lo, hi = cfg.common.start_lateral_m
    ylo, yhi = (math.radians(v) for v in cfg.common.start_yaw_deg)
    starts, faces = [], []
    for seed in range(12):
        m = build_task_scene("pillow_placement", "lab", seed).meta
        x, y, yaw = m["robot_start"]
        assert x == 0.0 and lo <= y <= hi and ylo <= yaw <= yhi
        starts.append((y, yaw))
        spec = build_task_scene("pillow_placement", "lab", seed).spec
        bed = next(b for b in spec.bodies if b.name == "bed")
        faces.append(float(bed.pos[0]))
    d0, d1 = cfg.task("pillow_placement").start_distance_m
    assert len(set(starts)) == 12
    assert all(d0 <= f - 0.375 <= d1 for f in faces), "bed near edge 1.5-2.5 m ahead (camp bed half width 0.375 m)"


def test_families_and_held_out_styles():
    cfg = default_config()
    for task in TASKS:
        fam = cfg.family(task)
        gen, held = fam.styles("generalized"), fam.styles("heldout")
        assert len(gen) + len(held) >= 8 and len(held) >= 2 and not set(gen) & set(held)
        assert {resolve_style(task, "generalized", None, k, cfg) for k in range(20)} == set(gen)
        with pytest.raises(ValueError, match="not in the generalized family"):
            resolve_style(task, "generalized", held[0], 0, cfg)


def test_config_rejects_too_few_styles(tmp_path):
    text = Path(load_tasks_config.__globals__["DEFAULT_PATH"]).read_text()
    bad = text.replace("bedroom_attic, bedroom_loft]\n    held_out", "bedroom_attic]\n    held_out")
    (tmp_path / "t.yaml").write_text(bad)
    with pytest.raises(ConfigError, match="at least 8 styles"):
        load_tasks_config(tmp_path / "t.yaml")
    (tmp_path / "u.yaml").write_text(
        text.replace("pillow_placement:\n    instruction", "pilow_placement:\n    instruction")
    )
    with pytest.raises(ConfigError, match="did you mean 'pillow_placement'"):
        load_tasks_config(tmp_path / "u.yaml")


@pytest.mark.parametrize("task", TASKS)
def test_distractors_do_not_overlap_anything(tmp_path, task):
    for seed in range(3):
        robot = load(tmp_path, task, "generalized", seed)
        m, d = robot.model, robot.data
        assert robot.scene.meta["distractors"] >= 1
        mujoco.mj_forward(m, d)
        for i in range(d.ncon):
            names = [m.body(int(m.geom_bodyid[g])).name for g in (d.contact[i].geom1, d.contact[i].geom2)]
            geoms = [m.geom(g).name for g in (d.contact[i].geom1, d.contact[i].geom2)]
            if any(n.startswith("distractor") for n in names):
                assert "floor" in geoms, f"a distractor touches {geoms}"


def test_trash_goes_in_through_the_opening_not_through_the_lid(tmp_path):
    robot = load(tmp_path, "trash_disposal", "lab", 0)
    robot.hand_q_cmd[:] = robot.scene.standing_hand_q  # open the hand: the grasp releases
    robot.step()
    reader = StateReader(robot)
    s0 = reader.read()
    opening, interior = s0.regions["opening"], s0.regions["interior"]
    adr = robot.model.jnt_qposadr[robot.model.body_jntadr[body(robot, "trash")]]
    # 1) pushed horizontally through the opening: it ends inside
    robot.data.qpos[adr : adr + 3] = opening.center + opening.rot @ [-0.08, 0, 0]
    robot.data.qpos[adr + 3 : adr + 7] = [1, 0, 0, 0]
    dof = robot.model.jnt_dofadr[robot.model.body_jntadr[body(robot, "trash")]]
    robot.data.qvel[dof : dof + 3] = opening.rot @ [1.2, 0, 0]
    ctx = stages.StageCtx(default_config().thresholds, default_config().task("trash_disposal"))
    out = None
    for k in range(1000):
        robot.step()
        if k % 25 == 0:
            s = reader.read()
            ctx.t = s.t
            out = stages.trash_insert(s, ctx)
            if out is not None:
                break
    assert out is True, out
    assert interior.contains(s.objects["trash"].pos) and s.touching("trash", "inside")
    # 2) dropped from above: the lid stops it, it never gets inside
    top = interior.center + [0, 0, interior.half[2] + 0.6]
    robot.data.qpos[adr : adr + 3] = top
    robot.data.qvel[dof : dof + 6] = 0
    settle(robot, 600)
    s = reader.read()
    assert not interior.contains(s.objects["trash"].pos) and s.touching("trash", "rim")


@pytest.mark.parametrize(
    "family,style",
    [("lab", None)]
    + [("generalized", s) for s in default_config().family("trash_disposal").styles("generalized")]
    + [("heldout", s) for s in default_config().family("trash_disposal").styles("heldout")],
)
def test_trash_dropped_inside_never_touches_the_floor(tmp_path, family, style):
    """Let go just past the front wall at the opening's height (where the oracle releases it), the
    trash falls onto the bin's base and stays inside, and never touches the room's floor on the way
    (soft contacts let a falling object sink over 2 cm: a 2 cm base let it reach the floor beneath,
    and the referee failed those trials as "trash on the floor")."""
    robot = load(tmp_path, "trash_disposal", family, 0, style)
    robot.hand_q_cmd[:] = robot.scene.standing_hand_q
    robot.step()
    reader = StateReader(robot)
    s0 = reader.read()
    opening, interior = s0.regions["opening"], s0.regions["interior"]
    jnt = robot.model.body_jntadr[body(robot, "trash")]
    adr, dof = robot.model.jnt_qposadr[jnt], robot.model.jnt_dofadr[jnt]
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, opening.rot.flatten())
    robot.data.qpos[adr : adr + 3] = opening.center + opening.rot @ [0.05, 0, 0]  # the palm 5 cm inside
    robot.data.qpos[adr + 3 : adr + 7] = q
    robot.data.qvel[dof : dof + 6] = 0
    floor = 0
    for _ in range(800):
        robot.step()
        s = reader.read()
        floor += s.touching("trash", "floor")
    assert floor == 0, f"{family} {style}: the trash touched the floor {floor} steps"
    assert interior.contains(s.objects["trash"].pos) and s.touching("trash", "inside")


def test_bed_supports_a_placed_pillow(tmp_path):
    robot = load(tmp_path, "pillow_placement", "generalized", 2)
    robot.hand_q_cmd[:] = robot.scene.standing_hand_q
    robot.step()
    reader = StateReader(robot)
    region = reader.read().regions["target"]
    b = body(robot, "pillow")
    jnt = robot.model.body_jntadr[b]
    adr = robot.model.jnt_qposadr[jnt]
    # put the pillow's box centre 5 cm above the head region's floor, level
    box_c = np.array(robot.scene.meta["objects"]["pillow"]["box_center"])
    target = region.center + [0, 0, -region.half[2] + 0.1]
    robot.data.qpos[adr : adr + 3] = target - region.rot @ box_c
    robot.data.qpos[adr + 3 : adr + 7] = [1, 0, 0, 0]
    settle(robot, 750)
    s = reader.read()
    assert s.touching("pillow", "target") and region.contains_xy(s.objects["pillow"].pos)
    assert abs(s.objects["pillow"].pos[2] - (region.center[2] - region.half[2] + 0.065)) < 0.03


def test_cart_slides_and_stays_upright(tmp_path):
    robot = load(tmp_path, "cart_stowing", "lab", 0)
    b = body(robot, "cart")
    dof = robot.model.jnt_dofadr[robot.model.body_jntadr[b]]
    x0 = robot.data.xpos[b].copy()
    robot.data.qvel[dof] = 0.5
    settle(robot, 500)
    moved = robot.data.xpos[b] - x0
    assert 0.1 < moved[0] < 0.5 and abs(moved[2]) < 0.01, moved
    assert robot.data.xmat[b][8] > math.cos(math.radians(5))
    v = np.empty(6)
    mujoco.mj_objectVelocity(robot.model, robot.data, mujoco.mjtObj.mjOBJ_BODY, b, v, 0)
    assert np.linalg.norm(v[3:]) < 0.5, "friction slows it down"


def test_scene_file_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="egohumanoid tasks scene"):
        get_scene(f"file:{tmp_path}/none.xml", SIM)
    (tmp_path / "plain.xml").write_text("<mujoco><worldbody/></mujoco>")
    with pytest.raises(ValueError, match="not a scene file"):
        get_scene(f"file:{tmp_path}/plain.xml", SIM)
    scene = build_task_scene("trash_disposal", "lab", 0)
    meta = dict(scene.meta, held_at_start={"left": "trash"})  # the trash is in the right hand
    scene.spec.texts[0].data = json.dumps(meta)
    (tmp_path / "wrong.xml").write_text(scene.spec.to_xml())
    with pytest.raises(ValueError, match="left hand should hold 'trash'"):
        FakeRobot(get_scene(f"file:{tmp_path}/wrong.xml", SIM), SIM)


def test_start_pose_and_camera_jitter_are_applied(tmp_path):
    robot = load(tmp_path, "trash_disposal", "lab", 4)
    meta = robot.scene.meta
    x, y, yaw = meta["robot_start"]
    spec = build_task_scene("trash_disposal", "lab", 4).spec
    face_task = (
        np.array(next(s for s in spec.sites if s.name == "bin_front").pos)
        + next(b for b in spec.bodies if b.name == "bin").pos
    )
    c, s = math.cos(yaw), math.sin(yaw)
    rel = face_task[:2] - [x, y]
    want = [c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]]
    got = StateReader(robot).read().faces["bin"].pos
    np.testing.assert_allclose(got[:2], want, atol=1e-5)  # the file stores 6 significant digits
    empty = FakeRobot(get_scene("empty", SIM), SIM)
    cam = SIM.model.head_camera
    cid, eid = (mujoco.mj_name2id(r.model, mujoco.mjtObj.mjOBJ_CAMERA, cam) for r in (robot, empty))
    np.testing.assert_allclose(
        robot.model.cam_pos[cid] - empty.model.cam_pos[eid], meta["head_camera_jitter"]["pos_m"], atol=1e-12
    )
    assert np.any(robot.model.cam_quat[cid] != empty.model.cam_quat[eid]), "pitch jitter"


def test_cli_writes_a_scene_and_renders(tmp_path):
    env = dict(os.environ, MUJOCO_GL="egl")
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "egohumanoid.cli",
            "tasks",
            "scene",
            "--task",
            "toy_transfer",
            "--family",
            "heldout",
            "--trial-seed",
            "2",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    path = out.stdout.strip()
    assert (
        path.endswith(".xml")
        and json.loads(next(t for t in mujoco.MjSpec.from_file(path).texts if t.name == "ego_scene").data)["family"]
        == "heldout"
    )
    bad = subprocess.run(
        [sys.executable, "-m", "egohumanoid.cli", "tasks", "scene", "--task", "toy_transfr", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert bad.returncode == 2 and "did you mean 'toy_transfer'" in bad.stderr
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "egohumanoid.cli",
            "tasks",
            "render",
            "--out",
            str(tmp_path / "img"),
            "--tasks",
            "cart_stowing",
            "--size",
            "64",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    from PIL import Image

    imgs = sorted((tmp_path / "img").glob("*.png"))
    assert [p.name for p in imgs] == ["task_cart_stowing_generalized.png", "task_cart_stowing_lab.png"]
    a = np.asarray(Image.open(imgs[0]))
    assert a.shape == (64, 128, 3) and a.std() > 5, "a real picture, not a blank"


@pytest.mark.integration
def test_sim_node_runs_a_task_scene_file(tmp_path):
    """The real sim node process loads a scene file given as --scene file:PATH and keeps the pillow
    in the hands it starts in (no controller: it holds the standing pose)."""
    pytest.importorskip("lcm")
    pytest.importorskip("egolcm", reason="LCM types not generated (make build)")
    from egohumanoid.deploy import netns

    try:
        netns.enter_netns()
    except (OSError, FileNotFoundError, RuntimeError) as e:
        pytest.skip(f"no private network namespace for LCM ({e})")
    from egohumanoid.transport.channels import lcm_url

    path = write_task_scene(tmp_path, "pillow_placement", "generalized", 1)
    summary = tmp_path / "sim.json"
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "egohumanoid.sim.node",
            "--scene",
            f"file:{path}",
            "--duration",
            "0.3",
            "--lcm-url",
            lcm_url(17700 + os.getpid() % 50),
            "--channel-suffix",
            "_TASKS",
            "--summary",
            str(summary),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    s = json.loads(summary.read_text())
    assert s["scene"] == path.stem and s["holding"]["left"] == "pillow"
    np.testing.assert_allclose(s["objects_world"]["pillow"], s["initial_objects_world"]["pillow"], atol=0.01)


def test_pillow_dropped_in_physics_fails_the_carry(tmp_path):
    """Real physics: the hands open at t = 0.2 s, the pillow falls; the tracker fails S1 (dropped)
    from the state alone, and the trial ends."""
    from egohumanoid.tasks.tracker import TaskTracker

    robot = load(tmp_path, "pillow_placement", "lab", 3)
    reader, tr = StateReader(robot), TaskTracker("pillow_placement")
    for k in range(1500):
        if k == 100:
            robot.hand_q_cmd[:] = robot.scene.standing_hand_q
        robot.step()
        if k % 25 == 0 and not tr.update(reader.read()):
            break
    assert tr.result.stages == [False, False]
    assert "dropped" in tr.result.failure["reason"] and 0.2 < tr.result.failure["t_s"] < 0.8


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("family", ["lab", "heldout"])
def test_standing_still_with_open_hands_scores_zero(tmp_path, task, family):
    """What the zero policy leaves the fake doing (hold the pose, hands open): no stage that needs
    motion may count, in any task (no false positives from a robot that does nothing)."""
    import dataclasses

    from egohumanoid.tasks.tracker import TaskTracker

    cfg = default_config()
    short = dataclasses.replace(cfg, tasks={k: dataclasses.replace(v, time_limit_s=4.0) for k, v in cfg.tasks.items()})
    robot = load(tmp_path, task, family, seed=2)
    robot.hand_q_cmd[:] = robot.scene.standing_hand_q
    reader, tr = StateReader(robot), TaskTracker(task, short)
    k = 0
    while not tr.done:
        if k % 25 == 0:
            tr.update(reader.read())
        robot.step()
        k += 1
    assert tr.result.score == 0.0 and not any(tr.result.stages), tr.result.as_dict()
    assert tr.result.ended in ("time_limit", "failure", "impossible")
