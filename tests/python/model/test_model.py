"""The project's G1 model: spec -> MJCF/URDF generation, kinematics against Unitree's reference,
MJCF/URDF agreement, frames (end effectors, head camera), masses, rendering speed."""

from __future__ import annotations

import itertools
import json
import math
import os
import re
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

from egohumanoid.config import ConfigError
from egohumanoid.model import DEFAULT_SPEC_PATH, ROBOT_MJCF, ROBOT_URDF, SCENE_MJCF, cli, generate, load_robot_spec
from egohumanoid.paths import SHARED_REFERENCE_DIR

REFERENCE_XML = SHARED_REFERENCE_DIR / "unitree_g1" / "g1_29dof.xml"
REFERENCE_ORDER_MD = SHARED_REFERENCE_DIR / "unitree_g1" / "g1_joint_index_dds.md"
HAND_MASS_KG = 2 * (0.0862 + 0.0589 + 0.0203 + 2 * (0.0589 + 0.0203))  # dex3_hand.md, both hands


@pytest.fixture(scope="module")
def spec():
    return load_robot_spec()


@pytest.fixture(scope="module")
def mjcf():
    return mujoco.MjModel.from_xml_path(str(SCENE_MJCF))


def urdf_in_mujoco(path: Path = ROBOT_URDF) -> mujoco.MjModel:
    """The URDF loaded by MuJoCo, keeping fixed links (ee, camera) as bodies."""
    text = path.read_text()
    text = re.sub(
        r"(<robot [^>]*>)", r'\1<mujoco><compiler fusestatic="false" discardvisual="true"/></mujoco>', text, count=1
    )
    return mujoco.MjModel.from_xml_string(text)


@pytest.fixture(scope="module")
def urdf_model():
    return urdf_in_mujoco()


@pytest.fixture(scope="module")
def reference():
    if not REFERENCE_XML.exists():
        pytest.skip(
            f"optional: Unitree's reference model {REFERENCE_XML} is absent (only in the development workspace)"
        )
    return mujoco.MjModel.from_xml_path(str(REFERENCE_XML))


def _id(m, kind, name):
    i = mujoco.mj_name2id(m, kind, name)
    assert i >= 0, f"{name} not found"
    return i


def set_joints(m, d, q):
    for name, v in q.items():
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j >= 0:
            d.qpos[m.jnt_qposadr[j]] = v
    mujoco.mj_kinematics(m, d)
    mujoco.mj_camlight(m, d)


def pose_in_pelvis(m, d, kind, name):
    """(position, rotation) of a body or site in the pelvis frame."""
    p = _id(m, mujoco.mjtObj.mjOBJ_BODY, "pelvis")
    Rp, tp = d.xmat[p].reshape(3, 3), d.xpos[p]
    i = _id(m, kind, name)
    if kind == mujoco.mjtObj.mjOBJ_SITE:
        x, R = d.site_xpos[i], d.site_xmat[i].reshape(3, 3)
    else:
        x, R = d.xpos[i], d.xmat[i].reshape(3, 3)
    return Rp.T @ (x - tp), Rp.T @ R


def random_q(spec, rng, joints):
    return {j: rng.uniform(*spec.limits(j)) for j in joints}


# ---- (a) generated == committed -------------------------------------------------------------------
def test_committed_files_equal_generated():
    problems = generate.check()
    assert not problems, "\n".join(problems) + "\nrun `egohumanoid model generate` and commit"


def _alternative_fp_env() -> dict[str, str]:
    """Another floating-point path: OpenBLAS's generic kernels, numpy without its AVX2/AVX-512
    dispatch, glibc's libm without its FMA/AVX2 variants."""
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    dispatched = [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]
    return {
        **os.environ,
        "OPENBLAS_CORETYPE": "Nehalem",
        "NPY_DISABLE_CPU_FEATURES": " ".join(dispatched),
        "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX512F,-AVX512VL",
    }


def _one_ulp_off(tree):
    """Every non-zero float of a loaded YAML tree moved by one ulp (alternately up and down)."""
    n = itertools.count()

    def walk(x):
        if isinstance(x, dict):
            return {key: walk(v) for key, v in x.items()}
        if isinstance(x, list):
            return [walk(v) for v in x]
        if isinstance(x, float) and x != 0.0:
            return math.nextafter(x, math.inf if next(n) % 2 else -math.inf)
        return x

    return walk(tree)


def test_generation_is_machine_independent(tmp_path):
    """Another BLAS kernel, numpy and libm code path, and every input of the spec one ulp off
    write byte-identical files: the committed files are the same on every machine."""
    data = yaml.safe_load(DEFAULT_SPEC_PATH.read_text())
    perturbed = _one_ulp_off(data)
    assert perturbed != data
    spec_path = tmp_path / "g1_one_ulp_off.yaml"
    spec_path.write_text(yaml.safe_dump(perturbed, sort_keys=False))
    assert yaml.safe_load(spec_path.read_text()) == perturbed  # the ulps survive the text
    out = tmp_path / "gen"
    cmd = [
        sys.executable,
        "-m",
        "egohumanoid.cli",
        "model",
        "generate",
        "--out",
        str(out),
        "--cpp-dir",
        str(out),
        "--spec",
        str(spec_path),
    ]
    r = subprocess.run(cmd, env=_alternative_fp_env(), capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    committed = {p.name: p for p in generate.generated_files()}
    for name, path in committed.items():
        got = (out / name).read_bytes()
        assert got == path.read_bytes(), f"{name} differs when generated on another floating-point path"


def test_inertial_representation_is_canonical():
    """One tensor, one (moments, frame): permuted axes, flipped axis pairs and q -> -q all map to it."""
    from scipy.spatial.transform import Rotation

    from egohumanoid.model.canonical import canonical_inertial, num, quat_to_matrix

    rng = np.random.default_rng(3)
    for _ in range(200):
        d = rng.uniform(1e-6, 1e-2, 3)
        R = Rotation.random(random_state=rng).as_matrix()
        ref_d, ref_q = canonical_inertial(d, _wxyz(R))
        assert list(ref_d) == sorted(ref_d) and ref_q[0] >= 0
        tensor = R @ np.diag(d) @ R.T
        Rc = quat_to_matrix(ref_q)
        np.testing.assert_allclose(Rc @ np.diag(ref_d) @ Rc.T, tensor, rtol=0, atol=1e-15)
        for perm, flips in (
            (p, f) for p in ((1, 0, 2), (2, 1, 0), (0, 2, 1), (1, 2, 0)) for f in ((1, 1, 1), (-1, -1, 1), (1, -1, -1))
        ):
            R2 = R[:, list(perm)] * np.array(flips)
            if np.linalg.det(R2) < 0:
                R2[:, 2] *= -1
            for sign in (1, -1):
                got_d, got_q = canonical_inertial(d[list(perm)], sign * np.array(_wxyz(R2)))
                assert [num(x) for x in got_d] == [num(x) for x in ref_d]
                assert [num(x) for x in got_q] == [num(x) for x in ref_q]


def _wxyz(R):
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return (w, x, y, z)


def test_cli_check_detects_drift(tmp_path, capsys):
    parser = __import__("argparse").ArgumentParser()
    cli.add_arguments(parser)
    out = ["--out", str(tmp_path), "--cpp-dir", str(tmp_path)]
    assert cli.main(parser.parse_args(out)) == 0
    assert cli.main(parser.parse_args(out + ["--check"])) == 0
    urdf = tmp_path / ROBOT_URDF.name
    good = urdf.read_text()
    urdf.write_text(good.replace('velocity="37"', 'velocity="38"', 1))
    assert cli.main(parser.parse_args(out + ["--check"])) == 1
    assert "differs" in capsys.readouterr().err
    urdf.write_text(good)
    header = tmp_path / "g1_tables.hpp"
    header.write_text(header.read_text().replace("-1.1, -1.2", "-1.1, -1.3", 1))
    assert cli.main(parser.parse_args(out + ["--check"])) == 1
    assert "g1_tables.hpp differs" in capsys.readouterr().err


def test_generation_is_deterministic(spec):
    assert generate.generated_files(spec) == generate.generated_files(load_robot_spec())


def test_model_files_have_no_meshes():
    for p in (ROBOT_MJCF, SCENE_MJCF, ROBOT_URDF):
        text = p.read_text()
        assert "<mesh" not in text and ".STL" not in text.upper(), p


# ---- spec validation ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "old, new, message",
    [
        ("motor: knee}", "motor: kne}", "not a motor group"),
        ("  left_knee_joint: 0.3\n", "  left_knee_joint: 3.3\n", "outside its range"),
        ("  - waist_pitch_joint\n", "", "sdk_joint_order must list every joint"),
        ("    parent: left_hip_yaw_link\n", "    parent: left_hip_yawlink\n", "not listed before it"),
        ("axis: [0, 1, 0], range: [-0.087267", "axis: [0, 2, 0], range: [-0.087267", "unit vector"),
        ("fovy_deg: 70.0", "fovy_deg: 70.0\n  fov_deg: 1", "unknown key 'fov_deg'"),
        ("  waist: [12, 15]\n", "  waist: [12, 14]\n", r"joint_groups.waist must be \[12, 15\)"),
        ("    left_hand_index_0_joint: -1.1\n", "    left_hand_index_0_joint: 1.1\n", "outside its range"),
        ("    left_hand_index_0_joint: -1.1\n", "    left_index_0_joint: -1.1\n", "not a Dex3 hand joint"),
    ],
)
def test_spec_rejects_bad_input(tmp_path, old, new, message):
    text = DEFAULT_SPEC_PATH.read_text()
    assert old in text
    bad = tmp_path / "g1.yaml"
    bad.write_text(text.replace(old, new, 1))
    with pytest.raises(ConfigError, match=message):
        load_robot_spec(bad)


# ---- (b) joints, order, limits: MJCF and URDF ----------------------------------------------------
def test_mjcf_joints_actuators_and_sdk_order(spec, mjcf):
    hinges = [mjcf.joint(i).name for i in range(mjcf.njnt) if mjcf.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE]
    assert len(hinges) == 29 + 14
    assert mjcf.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE and mjcf.joint(0).name == "floating_base_joint"
    assert mjcf.body(mjcf.jnt_bodyid[0]).name == "pelvis"
    # qpos follows the body tree; the 29 body joints keep their SDK order within it
    assert tuple(hinges) == spec.tree_joint_order
    assert [j for j in hinges if "_hand_" not in j] == list(spec.body_joint_names)
    # actuators: one position actuator per joint, named like it, in SDK order
    assert mjcf.nu == 43
    names = [mjcf.actuator(i).name for i in range(mjcf.nu)]
    assert names == list(spec.sdk_joint_order)
    for i, jn in enumerate(spec.sdk_joint_order):
        j = _id(mjcf, mujoco.mjtObj.mjOBJ_JOINT, jn)
        assert mjcf.actuator_trnid[i, 0] == j
        assert mjcf.jnt_limited[j]
        np.testing.assert_allclose(mjcf.jnt_range[j], spec.limits(jn), atol=1e-12)
        np.testing.assert_allclose(mjcf.actuator_ctrlrange[i], spec.limits(jn), atol=1e-12)
        m = spec.motor(jn)
        assert mjcf.actuator_gainprm[i, 0] == pytest.approx(m.kp)
        assert mjcf.actuator_biasprm[i, 2] == pytest.approx(-m.kd)
        np.testing.assert_allclose(mjcf.actuator_forcerange[i], [-m.effort_n_m, m.effort_n_m])
    assert spec.hand_joint_names("left")[3:5] == ("left_hand_index_0_joint", "left_hand_index_1_joint")
    assert spec.sdk_joint_order[29:] == spec.hand_joint_names("left") + spec.hand_joint_names("right")


def test_sdk_order_matches_unitree_table(spec):
    if not REFERENCE_ORDER_MD.exists():
        pytest.skip(f"optional: {REFERENCE_ORDER_MD} is absent (only in the development workspace)")
    text = REFERENCE_ORDER_MD.read_text()
    section = text[text.index("### 29DOF") : text.index("### 14DOF")]
    rows = re.findall(r"^\|\s*(\d+)\s*\|\s*\**([A-Z_]+)\**\s*\|", section, flags=re.M)
    assert len(rows) == 29

    def ours(sdk: str) -> str:
        name = sdk.lower().replace("l_", "left_", 1) if sdk.startswith("L_") else sdk.lower()
        name = name.replace("r_", "right_", 1) if sdk.startswith("R_") else name
        return name.replace("leg_", "") + "_joint"

    assert [ours(n) for _, n in rows] == list(spec.body_joint_names)


def test_urdf_matches_mjcf(spec, mjcf):
    root = ET.parse(ROBOT_URDF).getroot()
    joints = {j.get("name"): j for j in root.findall("joint")}
    revolute = {n: j for n, j in joints.items() if j.get("type") == "revolute"}
    assert sorted(revolute) == sorted(spec.sdk_joint_order)
    links = {lk.get("name") for lk in root.findall("link")}
    for name in ("pelvis", "left_ee_link", "right_ee_link", "head_camera_link", "imu_link"):
        assert name in links
    for name, parent in (
        ("left_ee_joint", "left_wrist_yaw_link"),
        ("right_ee_joint", "right_wrist_yaw_link"),
        ("head_camera_joint", "torso_link"),
    ):
        assert joints[name].get("type") == "fixed" and joints[name].find("parent").get("link") == parent
    children = {j.find("child").get("link") for j in joints.values()}
    assert [lk for lk in links if lk not in children] == ["pelvis"], "the URDF tree's only root must be the pelvis"
    for jn, el in revolute.items():
        j = _id(mjcf, mujoco.mjtObj.mjOBJ_JOINT, jn)
        lim = el.find("limit")
        np.testing.assert_allclose([float(lim.get("lower")), float(lim.get("upper"))], mjcf.jnt_range[j], atol=1e-12)
        assert float(lim.get("effort")) == pytest.approx(mjcf.jnt_actfrcrange[j, 1])
        assert float(lim.get("velocity")) == pytest.approx(spec.motor(jn).velocity_rad_s)
        np.testing.assert_allclose([float(x) for x in el.find("axis").get("xyz").split()], mjcf.jnt_axis[j], atol=1e-12)
        assert el.find("parent").get("link") == mjcf.body(mjcf.body_parentid[mjcf.jnt_bodyid[j]]).name
        assert el.find("child").get("link") == mjcf.body(mjcf.jnt_bodyid[j]).name


def test_limits_against_reference(spec, reference):
    """Ranges, axes, torque limits and passive dynamics of the 29 body joints equal Unitree's model."""
    for jn in spec.body_joint_names:
        j = _id(reference, mujoco.mjtObj.mjOBJ_JOINT, jn)
        np.testing.assert_allclose(spec.limits(jn), reference.jnt_range[j], atol=1e-12)
        np.testing.assert_allclose(spec.joints[jn].axis, reference.jnt_axis[j], atol=1e-12)
        assert spec.motor(jn).effort_n_m == pytest.approx(reference.jnt_actfrcrange[j, 1])
        dof = reference.jnt_dofadr[j]
        m = spec.motor(jn)
        assert (m.armature, m.damping, m.frictionloss) == pytest.approx(
            (reference.dof_armature[dof], reference.dof_damping[dof], reference.dof_frictionloss[dof])
        ), jn
        assert 15.0 <= spec.motor(jn).velocity_rad_s <= 40.0


# ---- (c) wrist / ee positions against Unitree's reference -----------------------------------------
def test_wrist_and_ee_match_reference(spec, mjcf, reference):
    rng = np.random.default_rng(20261213)
    upper = [j for j in spec.body_joint_names[12:]]  # waist + both arms
    d, rd = mujoco.MjData(mjcf), mujoco.MjData(reference)
    worst_wrist = worst_ee = 0.0
    for _ in range(200):
        q = random_q(spec, rng, upper)
        set_joints(mjcf, d, q)
        set_joints(reference, rd, q)
        for side in ("left", "right"):
            p, R = pose_in_pelvis(mjcf, d, mujoco.mjtObj.mjOBJ_BODY, f"{side}_wrist_yaw_link")
            pr, Rr = pose_in_pelvis(reference, rd, mujoco.mjtObj.mjOBJ_BODY, f"{side}_wrist_yaw_link")
            worst_wrist = max(worst_wrist, np.linalg.norm(p - pr))
            assert np.abs(R - Rr).max() < 1e-6
            # the ee frame is fixed on the wrist_yaw_link: its pose from the reference's wrist pose
            f = spec.frames[f"{side}_ee"]
            pe, _ = pose_in_pelvis(mjcf, d, mujoco.mjtObj.mjOBJ_SITE, f"{side}_ee")
            worst_ee = max(worst_ee, np.linalg.norm(pe - (pr + Rr @ np.asarray(f.pos))))
    print(f"max wrist error {worst_wrist:.3g} m, max ee error {worst_ee:.3g} m over 200 configurations")
    assert worst_wrist < 1e-3 and worst_ee < 1e-3


def test_legs_match_reference(spec, mjcf, reference):
    rng = np.random.default_rng(7)
    d, rd = mujoco.MjData(mjcf), mujoco.MjData(reference)
    for _ in range(50):
        q = random_q(spec, rng, spec.body_joint_names[:12])
        set_joints(mjcf, d, q)
        set_joints(reference, rd, q)
        for side in ("left", "right"):
            p, _ = pose_in_pelvis(mjcf, d, mujoco.mjtObj.mjOBJ_BODY, f"{side}_ankle_roll_link")
            pr, _ = pose_in_pelvis(reference, rd, mujoco.mjtObj.mjOBJ_BODY, f"{side}_ankle_roll_link")
            assert np.linalg.norm(p - pr) < 1e-3


# ---- (d) MJCF and URDF (and the spec's numpy FK) agree ----------------------------------------------
def test_mjcf_urdf_fk_agree(spec, mjcf, urdf_model):
    rng = np.random.default_rng(3)
    d, ud = mujoco.MjData(mjcf), mujoco.MjData(urdf_model)
    cam = _id(mjcf, mujoco.mjtObj.mjOBJ_CAMERA, "head_camera")
    worst = 0.0
    for _ in range(100):
        q = random_q(spec, rng, spec.sdk_joint_order)
        set_joints(mjcf, d, q)
        set_joints(urdf_model, ud, q)
        for side in ("left", "right"):
            p, R = pose_in_pelvis(mjcf, d, mujoco.mjtObj.mjOBJ_SITE, f"{side}_ee")
            pu, Ru = pose_in_pelvis(urdf_model, ud, mujoco.mjtObj.mjOBJ_BODY, f"{side}_ee_link")
            T = spec.frame_pose(f"{side}_ee", q)
            worst = max(
                worst,
                np.abs(p - pu).max(),
                np.abs(R - Ru).max(),
                np.abs(p - T[:3, 3]).max(),
                np.abs(R - T[:3, :3]).max(),
            )
            for finger in ("thumb_2", "index_1", "middle_1"):
                b = f"{side}_hand_{finger}_link"
                a, _ = pose_in_pelvis(mjcf, d, mujoco.mjtObj.mjOBJ_BODY, b)
                u, _ = pose_in_pelvis(urdf_model, ud, mujoco.mjtObj.mjOBJ_BODY, b)
                worst = max(worst, np.abs(a - u).max())
        # camera: URDF optical frame (OpenCV) == MuJoCo camera frame with y and z flipped
        p = _id(mjcf, mujoco.mjtObj.mjOBJ_BODY, "pelvis")
        Rp = d.xmat[p].reshape(3, 3)
        pc, Rc = Rp.T @ (d.cam_xpos[cam] - d.xpos[p]), Rp.T @ d.cam_xmat[cam].reshape(3, 3)
        pu, Ru = pose_in_pelvis(urdf_model, ud, mujoco.mjtObj.mjOBJ_BODY, "head_camera_link")
        worst = max(worst, np.abs(pc - pu).max(), np.abs(Rc @ np.diag([1, -1, -1]) - Ru).max())
    print(f"max MJCF/URDF/spec FK difference {worst:.3g}")
    assert worst < 1e-9


def test_urdf_inertials_equal_mjcf(mjcf, urdf_model):
    for i in range(1, mjcf.nbody):
        name = mjcf.body(i).name
        j = _id(urdf_model, mujoco.mjtObj.mjOBJ_BODY, name)
        assert urdf_model.body_mass[j] == pytest.approx(mjcf.body_mass[i], abs=1e-12)
        np.testing.assert_allclose(urdf_model.body_ipos[j], mjcf.body_ipos[i], atol=1e-12)
        np.testing.assert_allclose(np.sort(urdf_model.body_inertia[j]), np.sort(mjcf.body_inertia[i]), rtol=1e-9)


# ---- frames: end effectors, camera, base ----------------------------------------------------------
@pytest.mark.parametrize("side", ["left", "right"])
def test_ee_frame_convention(spec, side):
    """x toward the fingers, z out of the back of the hand (fingers and thumb close toward -z)."""
    open_q = spec.default_q()
    T_ee = spec.frame_pose(f"{side}_ee", open_q)
    assert np.linalg.det(T_ee[:3, :3]) == pytest.approx(1.0)

    def in_ee(q, body, point=(0.0, 0.0, 0.0)):
        T = spec.body_poses(q)[body]
        return (np.linalg.inv(spec.frame_pose(f"{side}_ee", q)) @ (T @ np.r_[point, 1.0]))[:3]

    # finger bases lie ahead of the palm centre along x
    for f in ("index_0", "middle_0"):
        assert in_ee(open_q, f"{side}_hand_{f}_link")[0] > 0.015
    # the thumb sits on the palm side (-z)
    assert in_ee(open_q, f"{side}_hand_thumb_2_link")[2] < -0.03
    closed = dict(open_q)
    for f in ("index_0", "index_1", "middle_0", "middle_1"):
        j = f"{side}_hand_{f}_joint"
        lo, hi = spec.limits(j)
        closed[j] = lo if abs(lo) > abs(hi) else hi  # fully bent
    for f in ("index_1", "middle_1"):
        tip_open = in_ee(open_q, f"{side}_hand_{f}_link", (0.05, 0, 0))
        tip_closed = in_ee(closed, f"{side}_hand_{f}_link", (0.05, 0, 0))
        assert tip_closed[2] < tip_open[2] - 0.02, "fingers must curl toward the palm (-z of the ee frame)"
    # the two hands are mirror images: in the default pose both ee z axes point outward (left +y, right -y)
    z = T_ee[:3, 2]
    assert (z[1] > 0.9) if side == "left" else (z[1] < -0.9)


def test_head_camera_height_and_orientation(spec, mjcf):
    d = mujoco.MjData(mjcf)
    mujoco.mj_resetDataKeyframe(mjcf, d, _id(mjcf, mujoco.mjtObj.mjOBJ_KEY, "stand"))
    mujoco.mj_forward(mjcf, d)
    cam = _id(mjcf, mujoco.mjtObj.mjOBJ_CAMERA, "head_camera")
    height = d.cam_xpos[cam][2]
    print(f"head camera height in the default pose: {height:.4f} m")
    assert 1.1 <= height <= 1.3
    R_cv = d.cam_xmat[cam].reshape(3, 3) @ np.diag([1, -1, -1])  # OpenCV axes in the world
    forward, right, down = R_cv[:, 2], R_cv[:, 0], R_cv[:, 1]
    pitch = math.degrees(math.asin(-forward[2]))
    assert 30 <= pitch <= 45 and forward[0] > 0
    np.testing.assert_allclose(right, [0, -1, 0], atol=1e-12)
    assert down[2] < 0
    assert mjcf.cam_fovy[cam] == pytest.approx(spec.camera.fovy_deg)
    T = spec.camera_pose_opencv(spec.default_q())
    np.testing.assert_allclose(T[2, 3] + d.qpos[2], height, atol=1e-9)


def test_standing_keyframe_feet_on_floor(spec, mjcf):
    d = mujoco.MjData(mjcf)
    mujoco.mj_resetDataKeyframe(mjcf, d, _id(mjcf, mujoco.mjtObj.mjOBJ_KEY, "stand"))
    mujoco.mj_forward(mjcf, d)
    print(f"default standing pelvis height {d.qpos[2]:.4f} m")
    assert 0.7 < d.qpos[2] < 0.8
    foot_geoms = [
        g
        for g in range(mjcf.ngeom)
        if mjcf.body(mjcf.geom_bodyid[g]).name.endswith("ankle_roll_link") and mjcf.geom_contype[g]
    ]
    low = min(d.geom_xpos[g][2] - mjcf.geom_size[g][0] for g in foot_geoms)
    assert abs(low) < 1e-5
    robot_geoms = [g for g in range(mjcf.ngeom) if mjcf.geom_bodyid[g] != 0]
    for g in robot_geoms:
        assert not (mjcf.geom_contype[g] & mjcf.geom_conaffinity[g]), "robot geoms must not self-collide"
    np.testing.assert_allclose(d.ctrl, [spec.default_q()[j] for j in spec.sdk_joint_order])


def test_base_frame_is_x_forward_y_left_z_up(spec):
    poses = spec.body_poses(spec.default_q())
    assert poses["left_hip_pitch_link"][1, 3] > 0.05 and poses["right_hip_pitch_link"][1, 3] < -0.05
    assert poses["left_ankle_roll_link"][2, 3] < -0.6 and poses["torso_link"][2, 3] > 0
    toe = poses["left_ankle_roll_link"] @ np.array([0.12, 0, -0.03, 1.0])
    heel = poses["left_ankle_roll_link"] @ np.array([-0.05, 0, -0.03, 1.0])
    assert toe[0] > heel[0] + 0.15


# ---- (f) mass -------------------------------------------------------------------------------------
def test_inertials_match_reference(mjcf, reference):
    """Every body of Unitree's model has the same mass, centre of mass and inertia tensor here."""
    for i in range(1, reference.nbody):
        name = reference.body(i).name
        j = _id(mjcf, mujoco.mjtObj.mjOBJ_BODY, name)
        assert mjcf.body_mass[j] == pytest.approx(reference.body_mass[i], abs=1e-12), name
        np.testing.assert_allclose(mjcf.body_ipos[j], reference.body_ipos[i], atol=1e-12, err_msg=name)
        np.testing.assert_allclose(
            _inertia_tensor(mjcf, j),
            _inertia_tensor(reference, i),
            rtol=0,
            atol=1e-9 * reference.body_inertia[i].max(),
            err_msg=name,
        )


def _inertia_tensor(m, i):
    """Body i's inertia tensor about its centre of mass in the body frame (any principal representation)."""
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, m.body_iquat[i])
    R = R.reshape(3, 3)
    return R @ np.diag(m.body_inertia[i]) @ R.T


def test_total_mass(spec, mjcf, reference):
    ours = mjcf.body_subtreemass[_id(mjcf, mujoco.mjtObj.mjOBJ_BODY, "pelvis")]
    ref = reference.body_subtreemass[_id(reference, mujoco.mjtObj.mjOBJ_BODY, "pelvis")]
    print(f"total mass {ours:.3f} kg, reference {ref:.3f} kg + hands {HAND_MASS_KG:.3f} kg")
    assert ours == pytest.approx(spec.total_mass)
    assert abs(ours - (ref + HAND_MASS_KG)) <= 0.1 * ref


# ---- physics sanity and rendering -----------------------------------------------------------------
def test_fixed_base_holds_default_pose(mjcf):
    """With the pelvis fixed, the PD actuators hold the keyframe and random targets stay finite."""
    s = mujoco.MjSpec.from_file(str(ROBOT_MJCF))  # no floor: random leg targets must not push on it
    key = mjcf.key_qpos[0].copy(), mjcf.key_ctrl[0].copy()
    s.delete([j for j in s.joints if j.name == "floating_base_joint"][0])
    for k in list(s.keys):
        s.delete(k)
    s.worldbody.first_body().pos = [0, 0, key[0][2]]
    m = s.compile()
    d = mujoco.MjData(m)
    d.qpos[:], d.ctrl[:] = key[0][7:], key[1]
    for _ in range(1000):
        mujoco.mj_step(m, d)
    assert np.abs(d.qpos - key[0][7:]).max() < 0.1 and np.abs(d.qvel).max() < 0.05
    d.ctrl[:] = np.random.default_rng(0).uniform(*m.actuator_ctrlrange.T)
    for _ in range(1500):
        mujoco.mj_step(m, d)
    assert np.all(np.isfinite(d.qpos)) and np.abs(d.qvel).max() < 1.0


RENDER_SCRIPT = textwrap.dedent(
    """
    import json, math, time, sys
    import mujoco, numpy as np
    m = mujoco.MjModel.from_xml_path(sys.argv[1]); d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0); mujoco.mj_forward(m, d)
    W = H = 224
    r = mujoco.Renderer(m, H, W)
    r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
    r.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
    for _ in range(5):
        r.update_scene(d, camera="head_camera"); r.render()
    n = 200; t = time.perf_counter()
    for _ in range(n):
        r.update_scene(d, camera="head_camera"); img = r.render()
    fps = n / (time.perf_counter() - t)
    # project the palm centres with OpenCV intrinsics and look up what the segmentation shows there
    from egohumanoid.model import load_robot_spec
    cam = m.camera("head_camera").id
    from egohumanoid.model.camera import mujoco_to_opencv_rotation
    R_cv = mujoco_to_opencv_rotation(d.cam_xmat[cam])
    K = load_robot_spec().camera_intrinsics(W, H)
    r.enable_segmentation_rendering(); r.update_scene(d, camera="head_camera"); seg = r.render()
    hits = {}
    for side in ("left", "right"):
        pc = R_cv.T @ (d.site(side + "_ee").xpos - d.cam_xpos[cam])
        u, v = (K @ (pc / pc[2]))[:2]
        gid = int(seg[int(v), int(u), 0])
        body = m.body(m.geom_bodyid[gid]).name if seg[int(v), int(u), 1] == mujoco.mjtObj.mjOBJ_GEOM else ""
        hits[side] = {"u": u, "v": v, "body": body}
    print(json.dumps({"fps": fps, "hits": hits, "mean": float(img.mean())}))
    """
)


@pytest.mark.slow
def test_head_camera_render_speed_and_projection():
    env = {**__import__("os").environ, "MUJOCO_GL": "egl"}
    out = subprocess.run(
        [sys.executable, "-c", RENDER_SCRIPT, str(SCENE_MJCF)], capture_output=True, text=True, env=env, timeout=120
    )
    if out.returncode != 0 and ("EGL" in out.stderr or "gladLoadGL" in out.stderr):
        pytest.skip(f"no EGL rendering on this machine: {out.stderr.strip().splitlines()[-1]}")
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout.strip().splitlines()[-1])
    # the speed is printed, not asserted (a loaded machine renders slower); `egohumanoid bench view` measures it
    print(f"head_camera 224x224 offscreen render: {res['fps']:.0f} fps (MUJOCO_GL=egl)")
    assert 5 < res["mean"] < 250, "the rendered image is blank"
    for side, h in res["hits"].items():
        # an OpenCV pinhole projection of the palm centre lands on that hand in the rendered image
        assert 0 <= h["u"] < 224 and 0 <= h["v"] < 224
        assert h["body"].startswith(f"{side}_hand_") or h["body"] == f"{side}_wrist_yaw_link", h
        assert (h["u"] < 112) == (side == "left")
