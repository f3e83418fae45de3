"""The base frame (config/action_space.yaml ``base_frame``) with a pitching pelvis: one definition,
B_R_P = Rz(yaw)^T W_R_P, used by the robot-log aligner (Python) and the controller (C++, through the
C ABI). In the sim the pelvis stays upright and the frames coincide; here they do not."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from egohumanoid import spec
from egohumanoid.align.frames import base_R_pelvis

native_actions = pytest.importorskip("egohumanoid.native.actions")
native_frames = pytest.importorskip("egohumanoid.native.frames")


def _native(fn):
    from egohumanoid.native._lib import NativeLibraryMissing

    try:
        return fn()
    except NativeLibraryMissing as e:
        pytest.skip(str(e))


def _quat_wxyz(yaw, pitch, roll):
    return Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat(scalar_first=True)


def test_definition_removes_the_heading_only():
    # W_R_P = Rz(yaw) Ry(pitch) Rx(roll)  ->  B_R_P = Ry(pitch) Rx(roll), for any heading.
    for yaw in (0.0, 0.7, -2.9, 3.1):
        R = Rotation.from_euler("ZYX", [yaw, 0.2, -0.1]).as_matrix()
        np.testing.assert_allclose(base_R_pelvis(R), Rotation.from_euler("YX", [0.2, -0.1]).as_matrix(), atol=1e-12)
    # An upright pelvis: the base frame is the pelvis link frame.
    np.testing.assert_allclose(base_R_pelvis(Rotation.from_euler("z", 1.2).as_matrix()), np.eye(3), atol=1e-12)


def test_cpp_and_python_definitions_agree():
    rng = np.random.default_rng(3)
    for _ in range(200):
        q = _quat_wxyz(rng.uniform(-np.pi, np.pi), rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6))
        R_cpp = _native(lambda q=q: native_frames.base_R_pelvis(q))
        R_py = base_R_pelvis(Rotation.from_quat(q, scalar_first=True).as_matrix())
        np.testing.assert_allclose(R_cpp, R_py, atol=1e-12)
    with pytest.raises(Exception, match="unit quaternion"):
        native_frames.base_R_pelvis([2.0, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def pitching_run(tmp_path_factory):
    pytest.importorskip("lcm")
    pytest.importorskip("egolcm")
    from egohumanoid.formats.synthetic_robot import generate_robot_log

    run = tmp_path_factory.mktemp("run")
    truth = generate_robot_log(run / "lcm.log", suffix="_bf")
    return run, truth


def test_aligner_and_controller_integrator_agree_on_the_base_frame(pitching_run):
    """Aligned robot actions (base frame), executed by the controller's integrator from the first
    aligned pose, then taken to the pelvis link frame with the controller's conversion at each
    step's measured pelvis orientation, land on the FK of the recorded joints (what IK must reach)."""
    from egohumanoid.align import align_robot_episode
    from egohumanoid.align.robot_actions import KdlFK

    run, truth = pitching_run
    fk = _native(KdlFK)
    ep = align_robot_episode(run, fk=fk)
    t = ep.timestamps_s[: len(truth.t_s)][5:-5]  # away from the smoothing filter's edges
    steps = np.arange(5, 5 + len(t))
    quats = truth.base_quat_at(t)
    tilt = np.degrees(np.linalg.norm(Rotation.from_quat(quats, scalar_first=True).as_euler("ZYX")[:, 1:], axis=1))
    assert tilt.max() > 1.5, "the recording must pitch/roll the pelvis for this test to mean anything"
    left, right, _, _ = native_actions.integrate_deltas(
        ep.wrist_poses[0, 0], ep.wrist_poses[0, 1], ep.actions[:-1].astype(np.float64)
    )
    targets_B = np.stack([left, right], axis=1)[steps]  # (n, 2, 4, 4) base frame
    measured_P = fk(truth.q_at(t))  # (n, 2, 4, 4) pelvis link frame
    err_now, err_without = [], []
    for i in range(len(t)):
        B_R_P = native_frames.base_R_pelvis(quats[i])
        for k in range(2):
            p_P = B_R_P.T @ targets_B[i, k, :3, 3]  # base_frame::base_to_pelvis
            err_now.append(np.linalg.norm(p_P - measured_P[i, k, :3, 3]))
            err_without.append(np.linalg.norm(targets_B[i, k, :3, 3] - measured_P[i, k, :3, 3]))
    # Within the aligner's smoothing; executing base-frame targets as if they were pelvis-link
    # ones (the controller before the base frame was defined once) misses by the pelvis tilt.
    assert max(err_now) < 3e-3, max(err_now)
    assert max(err_without) > 5e-3, max(err_without)
    spec.validate_actions(ep.actions)
