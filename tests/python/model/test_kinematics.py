"""The kinematics C ABI through its Python wrapper (egohumanoid.native.kinematics).

ctypes layer: errors for bad paths, bad models, bad shapes and values; FK/IK round trips; the IK
config; and KDL FK through the C ABI equals MuJoCo's FK on the project's MJCF (sites left_ee /
right_ee relative to the pelvis) for 1,000 random configurations within 1e-6; IK solutions checked
in MuJoCo. Skipped, saying why, when the library is not built or the model files are missing.
"""

from __future__ import annotations

import numpy as np
import pytest

from egohumanoid.native import _lib
from egohumanoid.paths import MODELS_DIR

URDF = MODELS_DIR / "g1" / "g1_29dof_dex3.urdf"
MJCF = MODELS_DIR / "g1" / "g1_29dof_dex3.xml"


@pytest.fixture(scope="module")
def kin():
    try:
        from egohumanoid.native import kinematics

        _lib.lib()
        kinematics.default_ik_config()
    except (_lib.NativeLibraryMissing, OSError, AttributeError) as e:
        pytest.skip(f"C++ kinematics library not available (build it with `make build`): {e}")
    return kinematics


@pytest.fixture(scope="module")
def robot(kin):
    if not URDF.exists():
        pytest.skip(f"{URDF} missing: generate it with `egohumanoid model generate`")
    with kin.RobotModel(URDF) as r:
        yield r


def _random_q(robot, rng, n=None):
    lim = robot.joint_limits()
    return rng.uniform(lim["lower"], lim["upper"], size=None if n is None else (n, 29))


def _rot_angle(a, b):
    c = (np.trace(a[:3, :3].T @ b[:3, :3]) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


# --- ctypes layer: errors -----------------------------------------------------------------------


def test_missing_file_is_a_file_error(kin, tmp_path):
    with pytest.raises(_lib.NativeError) as e:
        kin.RobotModel(tmp_path / "nope.urdf")
    assert e.value.status == _lib.EGO_ERR_FILE
    assert "nope.urdf" in str(e.value)


def test_garbage_file_is_a_file_error(kin, tmp_path):
    p = tmp_path / "bad.urdf"
    p.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(_lib.NativeError) as e:
        kin.RobotModel(p)
    assert e.value.status == _lib.EGO_ERR_FILE


def test_model_without_ee_link_is_a_model_error(kin, tmp_path):
    if not URDF.exists():
        pytest.skip(f"{URDF} missing")
    text = URDF.read_text().replace('"left_ee_link"', '"left_palm_frame"')
    p = tmp_path / "no_ee.urdf"
    p.write_text(text)
    with pytest.raises(_lib.NativeError) as e:
        kin.RobotModel(p)
    assert e.value.status == _lib.EGO_ERR_MODEL
    assert "left_ee_link" in str(e.value)


def test_fk_rejects_bad_shapes_and_values(robot):
    with pytest.raises(ValueError, match="29"):
        robot.fk(np.zeros(28))
    with pytest.raises(ValueError, match="29"):
        robot.fk(np.zeros((3, 30)))
    q = np.zeros(29)
    q[4] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        robot.fk(q)


def test_ik_rejects_bad_input(robot):
    T = robot.fk(np.zeros(29))["left_ee"]
    with pytest.raises(ValueError, match="4x4"):
        robot.arm_ik("left", T[:3])
    with pytest.raises(ValueError, match="side"):
        robot.arm_ik("middle", T)
    with pytest.raises(ValueError, match="seed"):
        robot.arm_ik("left", T, seed=np.zeros(6))
    with pytest.raises(ValueError, match="waist"):
        robot.arm_ik("left", T, waist=[0.0, np.inf, 0.0])
    sheared = T.copy()
    sheared[0, 1] += 0.3
    with pytest.raises(_lib.NativeError) as e:
        robot.arm_ik("left", sheared)
    assert e.value.status == _lib.EGO_ERR_ARG and "rotation" in str(e.value)
    bad_row = T.copy()
    bad_row[3, 0] = 1.0
    with pytest.raises(_lib.NativeError):
        robot.arm_ik("left", bad_row)


def test_closed_model_raises(kin):
    if not URDF.exists():
        pytest.skip(f"{URDF} missing")
    r = kin.RobotModel(URDF)
    r.close()
    r.close()  # idempotent
    with pytest.raises(RuntimeError, match="closed"):
        r.fk(np.zeros(29))


# --- model facts --------------------------------------------------------------------------------


def test_joint_names_and_limits(kin, robot):
    names = kin.joint_names("body")
    assert len(names) == 29 and names[15] == "left_shoulder_pitch_joint" and names[28] == "right_wrist_yaw_joint"
    hands = kin.joint_names("hand")
    assert len(hands) == 14 and hands[0] == "left_hand_thumb_0_joint" and hands[7] == "right_hand_thumb_0_joint"
    lim = robot.joint_limits()
    assert np.all(lim["lower"] < lim["upper"]) and np.all(lim["velocity"] > 0) and np.all(lim["effort"] > 0)
    assert robot.has_hand_joints
    hl = robot.joint_limits("hand")
    assert hl["lower"].shape == (14,) and np.all(hl["lower"] < hl["upper"])
    with pytest.raises(ValueError):
        robot.joint_limits("legs")


def test_limits_equal_the_mjcf_ranges(kin, robot):
    mujoco = pytest.importorskip("mujoco")
    if not MJCF.exists():
        pytest.skip(f"{MJCF} missing")
    m = mujoco.MjModel.from_xml_path(str(MJCF))
    for group in ("body", "hand"):
        lim = robot.joint_limits(group)
        rng = np.array([m.jnt_range[m.joint(n).id] for n in kin.joint_names(group)])
        np.testing.assert_allclose(lim["lower"], rng[:, 0], atol=1e-9)
        np.testing.assert_allclose(lim["upper"], rng[:, 1], atol=1e-9)


def test_ik_config_round_trip_and_validation(kin, robot):
    default = kin.default_ik_config()
    assert robot.ik_config == default
    assert default.pos_tolerance_m == pytest.approx(1e-4) and default.rot_tolerance_rad == pytest.approx(1e-3)
    from dataclasses import replace

    robot.set_ik_config(replace(default, rot_weight=0.5, max_attempts=5))
    assert robot.ik_config.rot_weight == 0.5 and robot.ik_config.max_attempts == 5
    with pytest.raises(_lib.NativeError) as e:
        robot.set_ik_config(replace(default, pos_tolerance_m=-1.0))
    assert e.value.status == _lib.EGO_ERR_ARG and "tolerance" in str(e.value)
    robot.set_ik_config(default)
    assert robot.ik_config == default


# --- FK / IK round trips through the C ABI ------------------------------------------------------


def test_ik_round_trips(robot):
    rng = np.random.default_rng(5)
    lim = robot.joint_limits()
    n_ok = 0
    n = 200
    for i in range(n):
        side = ("left", "right")[i % 2]
        first = 15 if side == "left" else 22
        q = _random_q(robot, rng)
        target = robot.fk(q)[f"{side}_ee"]
        res = robot.arm_ik(side, target, waist=q[12:15])  # seed: mid-range
        assert np.all(res.q >= lim["lower"][first : first + 7]) and np.all(res.q <= lim["upper"][first : first + 7])
        q2 = q.copy()
        q2[first : first + 7] = res.q
        got = robot.fk(q2)[f"{side}_ee"]
        assert np.linalg.norm(got[:3, 3] - target[:3, 3]) == pytest.approx(res.pos_error_m, abs=1e-9)
        if res.ok:
            n_ok += 1
            assert res.pos_error_m <= 1e-4 and res.rot_error_rad <= 1e-3
            assert _rot_angle(got, target) <= 1e-3 + 1e-9
    assert n_ok >= 0.98 * n


def test_ik_warm_start_and_unreachable(robot):
    rng = np.random.default_rng(9)
    q = _random_q(robot, rng)
    q1 = q.copy()
    q1[15:22] += rng.uniform(-0.03, 0.03, 7)
    lim = robot.joint_limits()
    q1 = np.clip(q1, lim["lower"], lim["upper"])
    target = robot.fk(q1)["left_ee"]
    warm = robot.arm_ik("left", target, seed=q[15:22], waist=q[12:15])
    cold = robot.arm_ik("left", target, waist=q[12:15])
    assert warm.ok and warm.attempts == 1 and warm.iterations <= cold.iterations
    far = np.eye(4)
    far[:3, 3] = [2.0, 0.3, 0.5]
    res = robot.arm_ik("left", far)
    assert not res.ok and res.status == _lib.EGO_UNREACHABLE
    assert res.pos_error_m > 1.0
    assert np.all(res.q >= lim["lower"][15:22]) and np.all(res.q <= lim["upper"][15:22])
    # Deterministic: the same call gives the same answer.
    again = robot.arm_ik("left", far)
    np.testing.assert_array_equal(res.q, again.q)


# --- KDL (C ABI) against MuJoCo on the project's MJCF -------------------------------------------


def _mujoco_model(kin):
    mujoco = pytest.importorskip("mujoco")
    if not MJCF.exists():
        pytest.skip(f"{MJCF} missing: generate it with `egohumanoid model generate`")
    m = mujoco.MjModel.from_xml_path(str(MJCF))
    adr = np.array([m.jnt_qposadr[m.joint(n).id] for n in kin.joint_names("body")])
    return mujoco, m, mujoco.MjData(m), adr


def _site_in_pelvis(m, d, site):
    p = m.body("pelvis").id
    Rp = d.xmat[p].reshape(3, 3)
    s = m.site(site).id
    T = np.eye(4)
    T[:3, :3] = Rp.T @ d.site_xmat[s].reshape(3, 3)
    T[:3, 3] = Rp.T @ (d.site_xpos[s] - d.xpos[p])
    return T


def test_kdl_fk_equals_mujoco_1000_configurations(kin, robot):
    mujoco, m, d, adr = _mujoco_model(kin)
    rng = np.random.default_rng(1234)
    qs = _random_q(robot, rng, 1000)
    kdl = robot.fk(qs)
    worst = 0.0
    for i, q in enumerate(qs):
        d.qpos[:] = m.qpos0
        d.qpos[adr] = q
        mujoco.mj_kinematics(m, d)
        for site in ("left_ee", "right_ee"):
            worst = max(worst, float(np.abs(_site_in_pelvis(m, d, site) - kdl[site][i]).max()))
    assert worst < 1e-6, f"max |KDL - MuJoCo| = {worst:.3g}"


def test_ik_solutions_reach_the_target_in_mujoco(kin, robot):
    mujoco, m, d, adr = _mujoco_model(kin)
    rng = np.random.default_rng(77)
    for i in range(50):
        side = ("left", "right")[i % 2]
        first = 15 if side == "left" else 22
        q = _random_q(robot, rng)
        d.qpos[:] = m.qpos0
        d.qpos[adr] = q
        mujoco.mj_kinematics(m, d)
        target = _site_in_pelvis(m, d, f"{side}_ee")
        res = robot.arm_ik(side, target, waist=q[12:15])
        if not res.ok:
            continue
        q[first : first + 7] = res.q
        d.qpos[adr] = q
        mujoco.mj_kinematics(m, d)
        got = _site_in_pelvis(m, d, f"{side}_ee")
        assert np.linalg.norm(got[:3, 3] - target[:3, 3]) <= 1e-4 + 1e-9
        assert _rot_angle(got, target) <= 1e-3 + 1e-9
