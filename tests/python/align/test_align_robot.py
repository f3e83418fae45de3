"""Robot action alignment from an LCM log written like ``egohumanoid run --record`` does
(synthetic joint trajectories and commands, egohumanoid.formats.synthetic_robot)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("lcm")
pytest.importorskip("egolcm")

from egohumanoid import spec  # noqa: E402
from egohumanoid.align import Flag, align_robot_episode  # noqa: E402
from egohumanoid.align.frames import base_R_pelvis  # noqa: E402
from egohumanoid.align.robot_actions import KdlFK, quat_wxyz_to_matrix  # noqa: E402
from egohumanoid.formats.robot_lcm import RobotLogError, find_log, read_robot_log  # noqa: E402
from egohumanoid.formats.synthetic_robot import generate_robot_log  # noqa: E402
from egohumanoid.geometry import so3  # noqa: E402
from egohumanoid.geometry.so3 import rot_z  # noqa: E402


def _fk():
    from egohumanoid.native._lib import NativeLibraryMissing

    try:
        return KdlFK()
    except NativeLibraryMissing as e:
        pytest.skip(str(e))


@pytest.fixture(scope="module")
def robot_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("run")
    truth = generate_robot_log(run / "lcm.log", suffix="_t42")
    return run, truth


def test_reader_finds_the_log_in_a_run_dir_and_detects_the_suffix(robot_run):
    run, truth = robot_run
    (run / "notes.txt").write_text("not a log")
    assert find_log(run) == run / "lcm.log"
    rec = read_robot_log(run)
    assert rec.q.shape[1] == 29 and rec.hand_q.shape[1] == 14 and rec.base_quat.shape[1] == 4
    assert len(rec.camera_t_s) == len(truth.camera_t_s)
    frames = list(rec.camera_frames([0, 3, 7]))
    assert frames[1].shape == (24, 32, 3) and frames[1][0, 0, 0] == 3 and frames[2][0, 0, 0] == 7
    with pytest.raises(RobotLogError, match="messages on 'EGO_ROBOT_STATE_x'.*EGO_ROBOT_STATE_t42"):
        read_robot_log(run, channel_suffix="_x")


def test_robot_alignment_against_truth(robot_run):
    run, truth = robot_run
    fk = _fk()
    ep = align_robot_episode(run, fk=fk)
    assert ep.source == "robot"
    n = min(len(ep), len(truth.t_s))
    assert abs(len(ep) - len(truth.t_s)) <= 1
    spec.validate_actions(ep.actions)
    # the bins the controller executed (the logged chunks through its blender): exact at every step
    assert np.array_equal(ep.actions[:n, spec.LOCOMOTION], truth.bins[:n])
    assert ep.meta["loco_source"] == "executed"
    assert set(np.unique(ep.actions[:, 12])) == {-1.0, 0.0, 1.0}
    assert (ep.actions[:n, spec.GRIPPER] == truth.grippers[:n]).mean() > 0.95
    # Wrist poses = FK of the joint state in the base frame (pelvis yaw, z up).
    t = ep.timestamps_s[:n]
    ee = fk(truth.q_at(t))
    Rp = quat_wxyz_to_matrix(truth.base_quat_at(t))
    yaw = np.arctan2(Rp[:, 1, 0], Rp[:, 0, 0])
    M = np.swapaxes(rot_z(yaw), 1, 2) @ Rp
    np.testing.assert_allclose(base_R_pelvis(Rp), M, atol=1e-12)
    for k in range(2):
        p_true = np.einsum("nij,nj->ni", M, ee[:, k, :3, 3])
        R_true = M @ ee[:, k, :3, :3]
        assert np.abs(ep.wrist_poses[:n, k, :3, 3] - p_true).max() < 2e-3
        ang = np.linalg.norm(so3.so3_log(np.swapaxes(R_true, 1, 2) @ ep.wrist_poses[:n, k, :3, :3]), axis=1)
        assert ang.max() < 0.01
        # round trip of the deltas (numpy reference; the controller's integrator below)
        T = so3.integrate_deltas(ep.wrist_poses[0, k], ep.actions[:-1, spec.WRISTS[k]].astype(np.float64))
        assert np.abs(T - ep.wrist_poses[:, k]).max() < 1e-6
    # The base tilts (roll/pitch): in the pelvis-link frame the poses differ.
    ep_link = align_robot_episode(run, fk=fk, config={"robot": {"base_frame": "pelvis_link"}})
    assert np.abs(ep_link.wrist_poses[:, 0, :3, 3] - ep.wrist_poses[:, 0, :3, 3]).max() > 5e-3
    # The camera frames line up with the steps.
    assert np.array_equal(ep.frame_index[:n], np.arange(n)) and not np.any(ep.flags & np.uint8(Flag.NO_VIDEO_FRAME))
    # Delta height follows the pelvis height.
    z = np.cumsum(ep.actions[:, spec.DELTA_HEIGHT])
    assert np.abs(z - (ep.base_poses[:, 2, 3] - ep.base_poses[0, 2, 3])).max() < 1e-3


def test_round_trip_controller_integrator_robot(robot_run):
    from test_align_human import native_integrate

    run, _ = robot_run
    ep = align_robot_episode(run, fk=_fk())
    left, right, _ = native_integrate(ep.wrist_poses[0, 0], ep.wrist_poses[0, 1], ep.actions[:-1])
    assert np.abs(left - ep.wrist_poses[:, 0]).max() < 1e-6
    assert np.abs(right - ep.wrist_poses[:, 1]).max() < 1e-6


def test_gripper_from_commands(robot_run):
    run, truth = robot_run
    ep = align_robot_episode(run, fk=_fk(), config={"robot": {"gripper_source": "command"}})
    n = min(len(ep), len(truth.t_s))
    assert (ep.actions[:n, spec.GRIPPER] == truth.grippers[:n]).mean() > 0.97


def test_any_fk_callable_and_bad_fk_shape(robot_run):
    run, _ = robot_run

    def fk(q):  # a toy FK: wrists translate with two joints
        T = np.tile(np.eye(4), (len(q), 2, 1, 1))
        T[:, 0, 0, 3] = 0.3 + 0.1 * q[:, 15]
        T[:, 1, 0, 3] = 0.3 + 0.1 * q[:, 22]
        return T

    ep = align_robot_episode(run, fk=fk, config={"robot": {"base_frame": "pelvis_link"}})
    rec = read_robot_log(run)
    q15 = np.interp(ep.timestamps_s, rec.state_t_s, rec.q[:, 15])
    assert np.abs(ep.wrist_poses[:, 0, 0, 3] - (0.3 + 0.1 * q15)).max() < 1e-3
    with pytest.raises(ValueError, match="fk returned shape"):
        align_robot_episode(run, fk=lambda q: np.zeros((len(q), 4, 4)))


def test_not_a_log(tmp_path):
    (tmp_path / "x.txt").write_text("hello")
    with pytest.raises(RobotLogError, match="no LCM log"):
        read_robot_log(tmp_path)


def test_locomotion_from_the_smoothed_command_is_right_away_from_transitions(robot_run):
    run, truth = robot_run
    ep = align_robot_episode(run, fk=_fk(), config={"robot": {"loco_source": "command"}})
    n = min(len(ep), len(truth.t_s))
    away = ~truth.near_transition[:n]
    assert np.all(ep.actions[:n][away][:, spec.LOCOMOTION] == truth.bins[:n][away])


#: a walk's corrections near its goal: lateral bins on and off every step (half speed on average),
#: then a short forward nudge of two steps
PWM_SCRIPT = (
    ((1.0, 0.0, 0.0, 0.0, 0, 0),)
    + ((0.05, 0.0, 0.2, 0.0, 0, 0), (0.05, 0.0, 0.0, 0.0, 0, 0)) * 8
    + ((0.5, 0.0, 0.0, 0.0, 0, 0), (0.1, 0.2, 0.0, 0.0, 0, 0), (1.0, 0.0, 0.0, 0.0, 0, 0))
)


def test_executed_bins_keep_a_walks_on_off_corrections(tmp_path):
    # The controller executes the chunks' bins; the velocity it sends the legs is jerk-limited, so
    # thresholding that velocity merged 8 one-step lateral pulses into one long run (more steps than
    # were executed: a replay side-stepped too far) and delayed every bin
    log = tmp_path / "lcm.log"
    truth = generate_robot_log(log, script=PWM_SCRIPT, loco_ramp_s=0.4)
    ep = align_robot_episode(log, fk=_fk(), config={"robot": {"loco_source": "executed"}})
    n = min(len(ep), len(truth.t_s))
    assert np.array_equal(ep.actions[:n, spec.LOCOMOTION], truth.bins[:n])
    bins = ep.actions[:, spec.LOCOMOTION]
    assert (bins[:, 1] > 0).sum() == 8 and (bins[:, 0] > 0).sum() == 2
    # the smoothed command: the pulses merge (and the two-step nudge, 0.1 s, never reaches a bin's speed)
    old = align_robot_episode(log, fk=_fk(), config={"robot": {"loco_source": "command"}}).actions[:, spec.LOCOMOTION]
    runs = np.flatnonzero(np.diff(np.r_[0, old[:, 1] > 0, 0]) != 0)
    assert len(runs) // 2 < 8, "thresholding the smoothed command kept the pulses apart: the test shows nothing"


def test_a_log_without_chunks_needs_the_command_source(tmp_path):
    log = tmp_path / "lcm.log"
    truth = generate_robot_log(log, chunks=False)
    with pytest.raises(ValueError, match="loco_source: command"):
        align_robot_episode(log, fk=_fk())
    ep = align_robot_episode(log, fk=_fk(), config={"robot": {"loco_source": "command"}})
    n = min(len(ep), len(truth.t_s))
    away = ~truth.near_transition[:n]
    assert np.all(ep.actions[:n][away][:, spec.LOCOMOTION] == truth.bins[:n][away])
    with pytest.raises(ValueError, match="loco_source must be"):
        align_robot_episode(log, fk=_fk(), config={"robot": {"loco_source": "velocity"}})
