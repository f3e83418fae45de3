"""The cart's handle held physically (sim/handle.py): a closing hand near the bar couples it to the
cart by a constraint, the cart then moves under physics (inertia, caster friction), it is released
when the hand opens, and it is never attached kinematically by the grasp."""

from __future__ import annotations

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from egohumanoid.sim.config import load_sim_config  # first: sets MUJOCO_GL=egl before mujoco loads
from egohumanoid.sim.fake_robot import FakeRobot  # noqa: E402
from egohumanoid.sim.handle import add_handle_constraints, equality_name  # noqa: E402
from egohumanoid.sim.robot_model import HAND_CURL  # noqa: E402
from egohumanoid.sim.scenes import get_scene, model_path  # noqa: E402
from egohumanoid.tasks.scene import write_task_scene  # noqa: E402

CFG = load_sim_config()
pytestmark = pytest.mark.skipif(not model_path(CFG).exists(), reason="robot model not generated")


@pytest.fixture(scope="module")
def cart_scene(tmp_path_factory):
    path = write_task_scene(tmp_path_factory.mktemp("cart"), "cart_stowing", "lab", 0)
    return get_scene(f"file:{path}", CFG)


def _closed(scene, hands=(0, 1)) -> np.ndarray:
    q = scene.standing_hand_q.copy()
    for h in hands:
        idx = np.array(HAND_CURL) + 7 * h
        rng = scene.joints.hand_range[idx]
        q[idx] = np.where(np.abs(rng[:, 1]) >= np.abs(rng[:, 0]), rng[:, 1], rng[:, 0])
    return q


def _run(r: FakeRobot, seconds: float, vx: float = 0.0) -> None:
    r.set_locomotion_command(vx, 0.0, 0.0, r.base.target[3])
    for _ in range(int(round(seconds / r.dt))):
        r.step()


def _hands(r: FakeRobot, hand_q: np.ndarray) -> None:
    s = r.scene
    r.set_joint_command(
        s.standing_q, np.zeros(29), s.default_kp, s.default_kd, hand_q, s.default_hand_kp, s.default_hand_kd
    )


def test_cart_is_not_attachable_and_closing_out_of_reach_does_not_hold(cart_scene):
    r = FakeRobot(cart_scene, CFG)
    cart = cart_scene.objects["cart"]
    assert r.handle is not None and r.handle.body == cart
    assert "cart" not in r.grasp.objects and "toy" in r.grasp.objects
    # the bar starts 10 cm ahead of the palms: beyond its box (1.5 cm) grown by the 6 cm margin
    assert not any(r.handle.palm_in_reach(r.data, h) for h in (0, 1))
    _hands(r, _closed(cart_scene))
    _run(r, 0.5)
    assert r.handle.holding == [False, False] and r.grasp.held == [None, None]
    assert not any(r.data.eq_active[e] for e in r.handle.eq)


def test_held_cart_moves_by_physics_and_is_released(cart_scene):
    r = FakeRobot(cart_scene, CFG)
    cart, d = cart_scene.objects["cart"], r.data
    _run(r, 0.35, vx=0.2)  # walk up to the bar
    _run(r, 0.5)
    assert all(r.handle.palm_in_reach(d, h) for h in (0, 1))
    _hands(r, _closed(cart_scene))
    _run(r, 0.3)
    assert r.handle.holding == [True, True] and all(d.eq_active[e] for e in r.handle.eq)
    assert r.grasp.held == [None, None], "the handle is held by the constraint, not attached"
    offset = d.site_xpos[r.ee_sites[1]] - d.xpos[cart]
    c0, b0 = d.xpos[cart].copy(), r.base.pos.copy()
    _run(r, 2.5, vx=0.2)
    moved, walked = d.xpos[cart] - c0, r.base.pos - b0
    assert moved[0] > 0.4 and abs(moved[0] - walked[0]) < 0.02
    assert np.linalg.norm(d.site_xpos[r.ee_sites[1]] - d.xpos[cart] - offset) < 0.01, "the grip holds"
    adr = r.model.jnt_dofadr[r.model.body_jntadr[cart]]
    assert d.qvel[adr] > 0.1, "the cart is a simulated body with its own velocity (not posed)"
    assert d.xmat[cart][8] > 0.999, "upright on its casters"
    # let go while rolling: the cart coasts on (inertia) and the casters' friction stops it
    _hands(r, cart_scene.standing_hand_q)
    _run(r, 0.1, vx=0.0)
    assert r.handle.holding == [False, False] and not any(d.eq_active[e] for e in r.handle.eq)
    c1, base1 = d.xpos[cart].copy(), r.base.pos.copy()
    _run(r, 2.0, vx=-0.1)  # the robot backs away; a released cart does not follow it
    coast = d.xpos[cart] - c1
    assert 0.0 < coast[0] < 0.2 and r.base.pos[0] < base1[0] - 0.1
    adr = r.model.jnt_dofadr[r.model.body_jntadr[cart]]
    assert abs(d.qvel[adr]) < 0.01, "friction has stopped it"
    assert [e[2] for e in r.handle.events] == ["hold", "hold", "release", "release"]


def test_one_hand_holds_at_its_grip_only(cart_scene):
    r = FakeRobot(cart_scene, CFG)
    d = r.data
    _run(r, 0.35, vx=0.2)
    _run(r, 0.5)
    _hands(r, _closed(cart_scene, hands=(1,)))
    _run(r, 0.3)
    assert r.handle.holding == [False, True]
    assert d.eq_active[r.handle.eq[1]] and not d.eq_active[r.handle.eq[0]]


def test_handle_metadata_errors_say_what_to_fix():
    spec = mujoco.MjSpec()
    arm = spec.worldbody.add_body(name="hand")
    arm.add_site(name="palm_l")
    arm.add_site(name="palm_r")
    spec.worldbody.add_body(name="fixed_cart").add_geom(size=[0.1, 0, 0])
    with pytest.raises(ValueError, match="no such body"):
        add_handle_constraints(spec, "cart", ("palm_l", "palm_r"))
    with pytest.raises(ValueError, match="needs a free joint"):
        add_handle_constraints(spec, "fixed_cart", ("palm_l", "palm_r"))
    cart = spec.worldbody.add_body(name="cart")
    cart.add_freejoint()
    cart.add_geom(size=[0.1, 0, 0])
    with pytest.raises(ValueError, match="no site 'palm_x'"):
        add_handle_constraints(spec, "cart", ("palm_l", "palm_x"))
    add_handle_constraints(spec, "cart", ("palm_l", "palm_r"))
    m = spec.compile()
    for h in (0, 1):
        e = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, equality_name(h))
        assert e >= 0 and not m.eq_active0[e] and m.eq_type[e] == mujoco.mjtEq.mjEQ_CONNECT
