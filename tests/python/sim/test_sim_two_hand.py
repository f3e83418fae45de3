"""Two-hand grasps in the fake (sim/two_hand.py, sim/grasp.py): the toy attaches only to both closed
hands holding it from opposite sides, follows the palms' mid-pose, and drops when a hand opens or
the palms separate; one hand alone never lifts it. Constructed states in a Toy Transfer scene."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from egohumanoid.sim.config import load_sim_config
from egohumanoid.sim.fake_robot import FakeRobot
from egohumanoid.sim.scenes import get_scene, model_path
from egohumanoid.sim.two_hand import GripBox, mid_frame, palms_grip, two_hand_boxes
from egohumanoid.tasks.scene import write_task_scene

SIM = load_sim_config()
pytestmark = pytest.mark.skipif(not model_path(SIM).exists(), reason="robot model not generated")
BOX = GripBox(np.zeros(3), np.array([0.06, 0.15, 0.07]))


def test_palms_grip_needs_opposite_faces_inside_the_grown_box():
    g, eye = SIM.grasp, np.eye(3)
    left, right = np.array([0, 0.17, 0]), np.array([0, -0.17, 0])  # 2 cm outside each side face
    assert palms_grip(g, BOX, np.zeros(3), eye, left, right)
    assert palms_grip(g, BOX, np.zeros(3), eye, right, left), "which hand is on which side does not matter"
    assert not palms_grip(g, BOX, np.zeros(3), eye, left + [0, 0.03, 0], right), "left palm beyond the margin"
    assert not palms_grip(g, BOX, np.zeros(3), eye, left, right + [0, 0, 0.12]), "right palm above the box"
    assert not palms_grip(g, BOX, np.zeros(3), eye, left, np.array([0, 0.05, 0])), "both palms on one side"
    assert not palms_grip(g, BOX, np.zeros(3), eye, np.array([0, 0.04, 0]), np.array([0, -0.04, 0])), (
        "palms deep inside the box, not at its faces"
    )
    # the box turned by 90 deg about z and moved: the grip axis is the box's y axis, now along world -x
    rz = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])
    c = np.array([1.0, 2.0, 0.5])
    assert palms_grip(g, BOX, c, rz, c + [0.17, 0, 0], c - [0.17, 0, 0])
    assert not palms_grip(g, BOX, c, rz, c + [0, 0.17, 0], c - [0, 0.17, 0]), "across the short axis: 11 cm out"
    # a box centre offset in the body frame
    off = GripBox(np.array([0, -0.15, 0]), BOX.half)
    assert palms_grip(g, off, c, np.eye(3), c + [0, 0.02, 0], c - [0, 0.32, 0])


def test_mid_frame_is_the_midpoint_and_mean_rotation():
    a = 0.4
    r = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    p, m = mid_frame(np.array([0, 1.0, 0]), np.eye(3), np.array([0, -1.0, 2]), r @ r)
    assert np.allclose(p, [0, 0, 1]) and np.allclose(m, r)


def test_two_hand_boxes_reads_and_checks_the_metadata():
    meta = {
        "graspable": ["toy"],
        "two_handed": ["toy"],
        "objects": {"toy": {"box_center": [0, -0.1, 0], "box_half": [0.06, 0.15, 0.07]}},
    }
    boxes = two_hand_boxes(meta)
    assert set(boxes) == {"toy"} and np.allclose(boxes["toy"].center, [0, -0.1, 0])
    assert two_hand_boxes({"graspable": ["pillow"]}) == {}
    with pytest.raises(ValueError, match="not in 'graspable'"):
        two_hand_boxes(dict(meta, graspable=[]))
    with pytest.raises(ValueError, match="needs objects.toy.box_center"):
        two_hand_boxes(dict(meta, objects={}))
    with pytest.raises(ValueError, match="3 positive half sizes"):
        two_hand_boxes(dict(meta, objects={"toy": {"box_center": [0, 0, 0], "box_half": [0.1, 0, 0.1]}}))


@pytest.fixture()
def robot(tmp_path):
    path = write_task_scene(tmp_path, "toy_transfer", "lab", 0)
    r = FakeRobot(get_scene(f"file:{path}", SIM), SIM)
    assert "toy" in r.grasp.two_handed
    return r


def _toy(r):
    b = r.scene.objects["toy"]
    adr = r.model.jnt_qposadr[r.model.body_jntadr[b]]
    return b, adr


def _put_toy_between_palms(r, shift=(0, 0, 0)):
    """The toy's grip box centred between the standing palms (plus ``shift``), square to the pelvis."""
    b, adr = _toy(r)
    r.forward_kinematics()
    mid = (r.data.site_xpos[r.ee_sites[0]] + r.data.site_xpos[r.ee_sites[1]]) / 2 + np.asarray(shift)
    centre = np.array(r.scene.meta["objects"]["toy"]["box_center"])
    r.data.qpos[adr : adr + 3] = mid - centre  # body frame = world frame (identity rotation)
    r.data.qpos[adr + 3 : adr + 7] = [1, 0, 0, 0]
    r.data.qvel[r.model.jnt_dofadr[r.model.body_jntadr[b]] :][:6] = 0
    mujoco.mj_forward(r.model, r.data)


def _command(r, left_closed, right_closed, q=None):
    s = r.scene
    hand = s.standing_hand_q.copy()
    for h, closed in enumerate((left_closed, right_closed)):
        if closed:
            idx = np.array([3, 4, 5, 6]) + 7 * h
            rng = r.j.hand_range[idx]
            hand[idx] = np.where(np.abs(rng[:, 1]) >= np.abs(rng[:, 0]), rng[:, 1], rng[:, 0])
    r.set_joint_command(
        s.standing_q if q is None else q,
        np.zeros(29),
        s.default_kp,
        s.default_kd,
        hand,
        s.default_hand_kp,
        s.default_hand_kd,
    )


def _steps(r, seconds):
    for _ in range(int(round(seconds / r.dt))):
        r.step()


def _raised(r, dq=-0.4):
    q = r.scene.standing_q.copy()
    q[15] += dq  # both shoulder pitches: lift the arms forward-up
    q[22] += dq
    return q


def test_one_hand_closed_on_the_toy_does_not_lift_it(robot):
    r = robot
    _put_toy_between_palms(r)
    b, _ = _toy(r)
    z0 = r.data.xpos[b][2]
    for left, right in ((True, False), (False, True)):
        _put_toy_between_palms(r)
        _command(r, left, right, _raised(r))
        _steps(r, 0.5)
        assert r.grasp.holding(0) is None and r.grasp.holding(1) is None
        assert r.data.xpos[b][2] < z0 - 0.2, "the toy falls: one hand does not hold it"
    assert r.grasp.events == []


def test_both_hands_lift_carry_and_release_the_toy(robot):
    r = robot
    _put_toy_between_palms(r)
    b, _ = _toy(r)
    _command(r, True, True)
    r.step()
    assert r.grasp.holding(0) == r.grasp.holding(1) == "toy"
    assert r.grasp.events[-1][1:] == ("both", "attach", "toy")
    r.forward_kinematics()
    rel0 = r.data.xpos[b] - (r.data.site_xpos[r.ee_sites[0]] + r.data.site_xpos[r.ee_sites[1]]) / 2
    z0 = r.data.xpos[b][2]
    _command(r, True, True, _raised(r))
    _steps(r, 1.0)
    r.forward_kinematics()
    mid = (r.data.site_xpos[r.ee_sites[0]] + r.data.site_xpos[r.ee_sites[1]]) / 2
    assert r.data.xpos[b][2] > z0 + 0.05, "lifted with the arms"
    assert np.linalg.norm(r.data.xpos[b] - mid) == pytest.approx(np.linalg.norm(rel0), abs=0.01), (
        "follows the palms' mid-pose"
    )
    # opening one hand drops it
    z_held = r.data.xpos[b][2]
    _command(r, True, False, _raised(r))
    _steps(r, 0.3)
    assert r.grasp.holding(0) is None and r.grasp.holding(1) is None
    assert r.data.xpos[b][2] < z_held - 0.1, "released, it falls"
    assert [e[2] for e in r.grasp.events] == ["attach", "detach"]


def test_palms_separating_drop_the_toy(robot):
    r = robot
    _put_toy_between_palms(r)
    _command(r, True, True)
    r.step()
    assert r.grasp.holding(0) == "toy"
    q = r.scene.standing_q.copy()
    q[16] += 0.4  # left shoulder roll outward
    q[23] -= 0.4  # right shoulder roll outward
    _command(r, True, True, q)
    _steps(r, 0.5)
    assert r.grasp.holding(0) is None and [e[2] for e in r.grasp.events] == ["attach", "detach"]


def test_both_hands_closed_beside_the_toy_do_not_attach(robot):
    r = robot
    half_y = r.scene.meta["objects"]["toy"]["box_half"][1]
    _put_toy_between_palms(r, shift=(0, half_y + 0.04, 0))  # both palms right of the toy's centre
    _command(r, True, True)
    _steps(r, 0.1)
    assert r.grasp.holding(0) is None and r.grasp.events == []
    _put_toy_between_palms(r, shift=(0, 0, 0.15))  # the toy above the palms
    _steps(r, 0.05)
    assert r.grasp.holding(0) is None
