"""One robot-model source: the whole ordered joint lists (and the Dex3 postures) are the same in
config/robot/g1.yaml, the spec, the C++ tables (through the C ABI), the fake robot and the MuJoCo
model. Whole lists are compared, never look-ups."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from egohumanoid.model import DEFAULT_SPEC_PATH, ROBOT_MJCF, load_robot_spec


@pytest.fixture(scope="module")
def yaml_order():
    with open(DEFAULT_SPEC_PATH) as f:  # read independently of the spec's parser
        return list(yaml.safe_load(f)["sdk_joint_order"])


@pytest.fixture(scope="module")
def spec():
    return load_robot_spec()


def _native(fn):
    from egohumanoid.native._lib import NativeLibraryMissing

    try:
        return fn()
    except NativeLibraryMissing as e:
        pytest.skip(str(e))


def test_spec_lists_are_the_yaml_list(spec, yaml_order):
    assert len(yaml_order) == 43
    assert list(spec.sdk_joint_order) == yaml_order
    assert list(spec.body_joint_names) + list(spec.all_hand_joint_names) == yaml_order
    groups = [spec.group(g) for g in ("legs", "waist", "left_arm", "right_arm", "left_hand", "right_hand")]
    assert [n for g in groups for n in g] == yaml_order


def test_cpp_tables_are_the_yaml_list(yaml_order):
    from egohumanoid.native import kinematics as kin

    body = _native(lambda: kin.joint_names("body"))
    assert list(body) + list(kin.joint_names("hand")) == yaml_order


def test_sim_lists_are_the_yaml_list(yaml_order):
    from egohumanoid.sim.robot_model import ARM_IDX, BODY_JOINTS, HAND_JOINTS, LEG_IDX, WAIST_IDX

    assert list(BODY_JOINTS) + list(HAND_JOINTS) == yaml_order
    assert [BODY_JOINTS[i] for i in np.concatenate([LEG_IDX, WAIST_IDX, ARM_IDX])] == yaml_order[:29]


def test_mujoco_model_joints(spec, yaml_order):
    mujoco = pytest.importorskip("mujoco")
    m = mujoco.MjModel.from_xml_path(str(ROBOT_MJCF))
    hinges = [m.joint(i).name for i in range(m.njnt) if m.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE]
    assert hinges == list(spec.tree_joint_order)  # qpos order: the body tree
    assert sorted(hinges) == sorted(yaml_order)
    actuated = [m.joint(m.actuator_trnid[i, 0]).name for i in range(m.nu)]
    assert actuated == yaml_order  # actuators: SDK order


def test_integrator_postures_are_the_specs(spec):
    from egohumanoid.native.actions import IntegratorConfig

    c = _native(IntegratorConfig.default)
    np.testing.assert_array_equal(np.r_[c.left_open_rad, c.right_open_rad], spec.hand_posture("open"))
    np.testing.assert_array_equal(np.r_[c.left_closed_rad, c.right_closed_rad], spec.hand_posture("closed"))


def test_only_the_model_package_reads_the_robot_config():
    from egohumanoid.paths import REPO_ROOT

    pkg = REPO_ROOT / "python" / "egohumanoid"
    readers = []
    for p in pkg.rglob("*.py"):
        if p.is_relative_to(pkg / "model"):
            continue
        text = p.read_text()
        if any(s in text for s in ('config_path("robot"', 'CONFIG_DIR / "robot"', '"g1.yaml"')):
            readers.append(str(p.relative_to(REPO_ROOT)))
    assert not readers, f"call egohumanoid.model.load_robot_spec instead of reading config/robot: {readers}"
