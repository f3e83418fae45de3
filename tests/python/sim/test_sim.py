"""The MuJoCo fake G1 without LCM: scenes, base follower, gait, PD, grasping, camera."""

from __future__ import annotations

import dataclasses

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from egohumanoid.sim.config import ConfigError, load_sim_config  # first: sets MUJOCO_GL=egl before mujoco loads
from egohumanoid.sim.fake_robot import FakeRobot  # noqa: E402
from egohumanoid.sim.scenes import TABLE_OBJECT_OFFSET_M, get_scene, model_path

CFG = load_sim_config()
pytestmark = pytest.mark.skipif(not model_path(CFG).exists(), reason=f"robot model {model_path(CFG)} not generated")


@pytest.fixture(scope="module")
def empty():
    return get_scene("empty", CFG)


@pytest.fixture(scope="module")
def table():
    return get_scene("table", CFG)


def test_scene_joint_order_and_standing(empty):
    """The fake's joint vectors are in the SDK order the controller uses: the joint names behind its
    indices equal the C++ joint table (an independent source), and the model's hinges, in MJCF order,
    are exactly those joints."""
    m = empty.model
    try:
        from egohumanoid.native.kinematics import joint_names

        cpp_body, cpp_hand = joint_names("body"), joint_names("hand")
    except ImportError as e:  # NativeLibraryMissing (an ImportError): the CI rule turns this into a failure
        pytest.skip(f"C++ library not available for the joint table (make build): {e}")
    assert tuple(m.joint(j).name for j in empty.joints.body_jnt) == cpp_body
    assert tuple(m.joint(j).name for j in empty.joints.hand_jnt) == cpp_hand
    hinges = {m.joint(j).name for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE}
    assert hinges == set(cpp_body) | set(cpp_hand)
    assert len(set(empty.joints.body_jnt) | set(empty.joints.hand_jnt)) == 29 + 14
    assert m.nu == 0, "the fake applies PD torques itself"
    assert 0.6 < empty.standing_height_m < 0.85
    assert np.all(empty.default_kp[15:] > 0) and np.all(empty.default_kp[:12] == 0)


def test_unknown_scene_suggests():
    with pytest.raises(ValueError, match="did you mean 'table'"):
        get_scene("tabel", CFG)


def test_config_rejects_unknown_key_and_bad_rate():
    with pytest.raises(ConfigError, match="did you mean 'width'"):
        load_sim_config(overrides=["camera.widht=3"])
    with pytest.raises(ConfigError, match="whole steps"):
        load_sim_config(overrides=["camera.rate_hz=33"])


def _foot_min_z(robot: FakeRobot) -> tuple[float, float]:
    d, m = robot.data, robot.model
    out = []
    for first in (0, 6):
        body = m.jnt_bodyid[robot.j.body_jnt[first + 5]]
        geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == body and m.geom_contype[g]]
        out.append(min(d.geom_xpos[g][2] - m.geom_size[g][0] for g in geoms))
    return out[0], out[1]


def test_base_follows_velocity_with_lag_and_feet_stay_on_floor(empty):
    r = FakeRobot(empty, CFG)
    h = empty.standing_height_m
    r.set_locomotion_command(0.2, 0.0, 0.0, h)
    lows = []
    for k in range(int(5.0 / r.dt)):
        r.step()
        if k == int(0.1 / r.dt):
            assert 0.0 < r.base.v_base[0] < 0.15, "first-order lag: not at speed after 0.1 s"
        if k % 25 == 0:
            r.forward_kinematics()
            lows.append(_foot_min_z(r))
    r.set_locomotion_command(0.0, 0.0, 0.0, h)
    for _ in range(int(2.0 / r.dt)):
        r.step()
    assert r.base.pos[0] == pytest.approx(1.0, rel=0.02), "a first-order lag keeps the integral of the command"
    assert abs(r.base.pos[1]) < 1e-9 and r.base.pos[2] == pytest.approx(h, abs=1e-6)
    lows = np.array(lows)  # (samples, 2 feet)
    assert lows.min() > -0.01, "a foot went through the floor"
    assert np.mean(lows.min(axis=1) < 0.01) > 0.95, "one foot is always on the floor"
    assert np.all(lows.max(axis=0) > 0.02), "each foot lifts in its swing"


def test_base_limits_turn_and_squat(empty):
    r = FakeRobot(empty, CFG)
    r.set_locomotion_command(5.0, 0.0, 0.3, 0.2)  # clamped to vx_max and min height
    for _ in range(int(3.0 / r.dt)):
        r.step()
    assert r.base.v_base[0] == pytest.approx(CFG.base.vx_max_m_s, rel=1e-3)
    assert r.base.pos[2] == pytest.approx(CFG.base.min_height_m, abs=0.01)
    assert r.base.yaw == pytest.approx(0.3 * 3.0, abs=0.1)
    r.forward_kinematics()
    assert min(_foot_min_z(r)) > -0.01
    knee = r.data.qpos[r.j.body_qpos[3]]
    assert knee > 1.0, "squatting bends the knees"
    q = r.state()["base_quat"]
    assert abs(q[1]) < 1e-12 and abs(q[2]) < 1e-12, "the base stays upright"


def test_pd_tracks_arm_targets(empty):
    r = FakeRobot(empty, CFG)
    q = empty.standing_q.copy()
    q[15] -= 0.4  # left shoulder pitch forward
    q[18] += 0.3  # left elbow
    r.set_joint_command(
        q,
        np.zeros(29),
        empty.default_kp,
        empty.default_kd,
        empty.standing_hand_q,
        empty.default_hand_kp,
        empty.default_hand_kd,
    )
    for _ in range(int(1.5 / r.dt)):
        r.step()
    err = np.abs(r.state()["q"][15:29] - q[15:29])
    assert err.max() < 0.01, f"PD with gravity compensation tracks within 0.01 rad, got {err.max():.4f}"
    assert np.all(np.abs(r.tau) <= r.j.body_force + 1e-9)


def test_grasp_attaches_follows_and_detaches(table):
    r = FakeRobot(table, CFG)
    body = table.objects["bottle"]
    r.forward_kinematics()
    palm = r.data.site_xpos[r.ee_sites[0]].copy()
    assert np.linalg.norm(r.data.xpos[body] - palm - TABLE_OBJECT_OFFSET_M) < 1e-3
    closed = table.standing_hand_q.copy()
    closed[3:7] = [-1.2, -1.2, -1.2, -1.2]
    kp, kd, hkp, hkd = table.default_kp, table.default_kd, table.default_hand_kp, table.default_hand_kd
    # closing far from the object does not attach
    r.set_joint_command(table.standing_q, np.zeros(29), kp, kd, closed, hkp, hkd)
    for _ in range(50):
        r.step()
    assert r.grasp.holding(0) is None
    r.set_joint_command(table.standing_q, np.zeros(29), kp, kd, table.standing_hand_q, hkp, hkd)
    for _ in range(50):
        r.step()
    # put the object into the palm's grasp zone, close, lift the arm
    adr = r.model.jnt_qposadr[r.model.body_jntadr[body]]
    r.forward_kinematics()
    r.data.qpos[adr : adr + 3] = r.data.site_xpos[r.ee_sites[0]] + [0.02, 0, 0]
    mujoco.mj_forward(r.model, r.data)
    r.set_joint_command(table.standing_q, np.zeros(29), kp, kd, closed, hkp, hkd)
    r.step()
    assert r.grasp.holding(0) == "bottle"
    q = table.standing_q.copy()
    q[15] -= 0.5
    r.set_joint_command(q, np.zeros(29), kp, kd, closed, hkp, hkd)
    for _ in range(int(1.0 / r.dt)):
        r.step()
    r.forward_kinematics()
    rel = r.data.xpos[body] - r.data.site_xpos[r.ee_sites[0]]
    assert np.linalg.norm(rel) < CFG.grasp.zone_radius_m, "the held object moves with the palm"
    z_held = r.data.xpos[body][2]
    r.set_joint_command(q, np.zeros(29), kp, kd, table.standing_hand_q, hkp, hkd)
    for _ in range(int(0.3 / r.dt)):
        r.step()
    assert r.grasp.holding(0) is None
    assert r.data.xpos[body][2] < z_held - 0.05, "a released object falls"
    assert [e[2] for e in r.grasp.events] == ["attach", "detach"]


def test_camera_renders_rgb_and_depth(empty):
    from egohumanoid.sim.camera import HeadCamera

    r = FakeRobot(empty, CFG)
    cam = HeadCamera(empty.model, CFG.model.head_camera, 160, 120, depth=True)
    try:
        r.forward_kinematics()
        rgb, depth = cam.render(r.data)
    finally:
        cam.close()
    assert rgb.shape == (120, 160, 3) and rgb.dtype == np.uint8
    assert rgb.std() > 5, "the image shows a scene, not a blank"
    assert depth.shape == (120, 160) and np.all(np.isfinite(depth)) and depth.min() > 0.05
    # the floor is visible in the lower part and further away at the top (camera pitched down)
    assert np.median(depth[:10]) > np.median(depth[-10:])
    assert cam.fx == pytest.approx(cam.fy) and cam.cx == pytest.approx(79.5)


def test_fake_is_deterministic(empty):
    def run():
        r = FakeRobot(empty, CFG)
        r.set_locomotion_command(0.2, 0.1, 0.2, 0.7)
        q = empty.standing_q.copy()
        q[22] -= 0.3
        r.set_joint_command(
            q,
            np.zeros(29),
            empty.default_kp,
            empty.default_kd,
            empty.standing_hand_q,
            empty.default_hand_kp,
            empty.default_hand_kd,
        )
        for _ in range(500):
            r.step()
        return np.concatenate([r.data.qpos, r.base.pos])

    assert np.array_equal(run(), run())


def test_overrides_and_simulations_leave_the_shared_config_as_loaded():
    """Every scene and FakeRobot of this module shared CFG (this test runs last): none changed it, and
    an override builds a new config instead of editing the loaded one."""
    fresh = load_sim_config()
    wide = load_sim_config(overrides=["camera.width=96"])
    assert wide.camera.width == 96 and fresh.camera.width == CFG.camera.width != 96
    assert dataclasses.replace(wide, camera=fresh.camera) == fresh
    assert fresh == CFG
