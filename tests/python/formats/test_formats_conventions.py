"""One test per convention of the human and robot inputs: quaternion order, y-up -> z-up,
joint index maps, timestamp units (and the guards that catch a violated one)."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from egohumanoid.align.frames import facing_heading, hand_frames
from egohumanoid.formats import human_hdf5 as H
from egohumanoid.formats.synthetic import Segment, SyntheticConfig, generate, hand_joints_in_ee


@pytest.fixture(scope="module")
def short_episode(tmp_path_factory):
    path = tmp_path_factory.mktemp("conv") / "ep.hdf5"
    script = (Segment(1.0, name="stand"), Segment(3.0, vx=0.35, name="walk"), Segment(1.0, name="stand"))
    truth = generate(path, SyntheticConfig(seed=3, script=script, dropouts_per_hand=0))
    return path, truth


def _rewrite(src, dst, **changes):
    with h5py.File(src, "r") as f:
        data = {k: f[k][()] for k in f}
    data.update(changes)
    with h5py.File(dst, "w") as f:
        for k, v in data.items():
            f.create_dataset(k, data=v)


def test_quaternion_order_scalar_last_in_file_scalar_first_inside():
    C = H.Y_UP_TO_Z_UP
    # Identity in the file (qx qy qz qw = 0 0 0 1): read scalar-first by mistake it would be a
    # half turn; read correctly, the tracker's axes are the y-up world's axes, i.e. C in z-up.
    _, q = H.poses_y_up_to_z_up(np.array([[0, 0, 0, 0, 0, 0, 1.0]]))
    assert np.allclose(Rotation.from_quat(q[0], scalar_first=True).as_matrix(), C, atol=1e-12)
    # A tracker turned 90 deg about PICO's up axis: its local x axis points along PICO -z
    # (forward), which is robot +x; the project quaternion is w x y z.
    q_file = Rotation.from_rotvec([0, np.pi / 2, 0]).as_quat()  # scipy default: scalar-last
    _, q = H.poses_y_up_to_z_up(np.concatenate([[0.0, 0.0, 0.0], q_file])[None])
    R = Rotation.from_quat(q[0], scalar_first=True).as_matrix()
    assert np.allclose(R @ [1, 0, 0], C @ Rotation.from_quat(q_file).apply([1, 0, 0]))
    assert np.allclose(R @ [1, 0, 0], [1, 0, 0], atol=1e-12)
    # Random rows: the vectorised product equals scipy's composition (up to the quaternion sign).
    rq = Rotation.random(200, random_state=0)
    rows = np.concatenate([np.zeros((200, 3)), rq.as_quat()], axis=1)
    _, q = H.poses_y_up_to_z_up(rows)
    R = Rotation.from_quat(q, scalar_first=True).as_matrix()
    assert np.allclose(R, C @ rq.as_matrix(), atol=1e-12)
    rows[0, 3:] = 0.0
    assert np.all(np.isnan(H.poses_y_up_to_z_up(rows[:1])[1]))  # a zero quaternion is reported as NaN
    assert np.allclose(H.quat_xyzw_to_wxyz([1, 2, 3, 4]), [4, 1, 2, 3])
    assert np.allclose(H.quat_wxyz_to_xyzw([4, 1, 2, 3]), [1, 2, 3, 4])


def test_y_up_to_z_up_axes():
    C = H.Y_UP_TO_Z_UP
    assert np.allclose(C @ C.T, np.eye(3)) and np.isclose(np.linalg.det(C), 1.0)
    assert np.allclose(C @ [0, 1, 0], [0, 0, 1])  # PICO up -> z up
    assert np.allclose(C @ [0, 0, -1], [1, 0, 0])  # PICO forward (-z) -> x forward
    assert np.allclose(C @ [-1, 0, 0], [0, 1, 0])  # PICO left (-x) -> y left


def test_reader_converts_to_z_up_and_guards_a_z_up_file(short_episode, tmp_path):
    path, _ = short_episode
    rec = H.read_human_hdf5(path)
    head_above = rec.body_pos[:, H.BODY["head"], 2] - rec.body_pos[:, H.BODY["pelvis"], 2]
    assert np.all(head_above > 0.5)
    # Walking forward from heading 0: the pelvis moves along +x in the z-up world.
    assert rec.body_pos[-1, 0, 0] - rec.body_pos[0, 0, 0] > 0.8
    # A file already in z-up (rotated back) is refused with a reason.
    with h5py.File(path, "r") as f:
        body = f["body_pose"][()]
    body_zup = body.copy()
    body_zup[..., :3] = body[..., :3] @ H.Y_UP_TO_Z_UP.T
    bad = tmp_path / "zup.hdf5"
    _rewrite(path, bad, body_pose=body_zup)
    with pytest.raises(H.HumanFormatError, match="y-up"):
        H.read_human_hdf5(bad)


def test_timestamp_units_guard(short_episode, tmp_path):
    path, truth = short_episode
    rec = H.read_human_hdf5(path)
    assert np.isclose(np.median(np.diff(rec.t_s)), 0.01, rtol=0.05)  # ns -> s
    assert rec.t0_ns == SyntheticConfig().t0_ns
    with h5py.File(path, "r") as f:
        ts = f["local_timestamps_ns"][()]
    us = tmp_path / "us.hdf5"
    _rewrite(path, us, local_timestamps_ns=(ts - ts[0]) // 1000)
    with pytest.raises(H.HumanFormatError, match="timestamp_unit='us'"):
        H.read_human_hdf5(us)
    rec_us = H.read_human_hdf5(us, timestamp_unit="us")
    assert np.allclose(np.diff(rec_us.t_s), np.diff(rec.t_s), atol=2e-6)


def test_body_joint_map_left_hip_is_left(short_episode):
    path, _ = short_episode
    rec = H.read_human_hdf5(path)
    assert H.BODY_JOINTS[1] == "left_hip" and H.BODY_JOINTS[2] == "right_hip" and H.BODY_JOINTS[15] == "head"
    assert len(H.BODY_JOINTS) == 24 and len(H.HAND_JOINTS) == 26
    # Standing at heading 0, facing +x: the left hip is at +y, and the derived heading is ~0.
    assert rec.body_pos[0, H.BODY["left_hip"], 1] > rec.body_pos[0, H.BODY["right_hip"], 1]
    assert abs(facing_heading(rec.body_pos[:50]).mean()) < 0.05
    # Swapping the hips flips the facing direction by pi: the map matters.
    swapped = rec.body_pos[:50][:, [0, 2, 1] + list(range(3, 24))]
    assert abs(abs(facing_heading(swapped).mean()) - np.pi) < 0.05


def test_hand_joint_map_and_ee_frame():
    assert H.HAND_JOINTS[0] == "palm" and H.HAND_JOINTS[1] == "wrist"
    assert [H.HAND_JOINTS[i] for i in H.FINGERS["index"]] == [
        "index_metacarpal",
        "index_proximal",
        "index_intermediate",
        "index_distal",
        "index_tip",
    ]
    assert H.FINGERS["thumb"] == (2, 3, 4, 5) and H.FINGERS["little"][-1] == 25
    for side in ("left", "right"):
        P = hand_joints_in_ee(np.array([0.0, 1.0]), side)
        R, p = hand_frames(P, side)
        # The model is built in the EE frame, so the frame recovered from joints is the identity.
        assert np.allclose(R[0], np.eye(3), atol=1e-9), side
        # x toward the fingers, z out of the back: curled fingertips go to -z (palm side).
        assert P[1, H.HAND["middle_tip"], 2] < -0.02
        # Rigidly moved hand -> frame moves with it.
        Rt = Rotation.from_rotvec([0.3, -0.5, 1.0]).as_matrix()
        R2, p2 = hand_frames(P @ Rt.T + [1.0, 2.0, 3.0], side)
        assert np.allclose(R2, Rt @ R, atol=1e-9) and np.allclose(p2[0], [1.0, 2.0, 3.0])


def test_missing_dataset_and_bad_shape_are_named(short_episode, tmp_path):
    path, _ = short_episode
    with h5py.File(path, "r") as f:
        data = {k: f[k][()] for k in f if k != "right_hand_active"}
    bad = tmp_path / "missing.hdf5"
    with h5py.File(bad, "w") as f:
        for k, v in data.items():
            f.create_dataset(k, data=v)
    with pytest.raises(H.HumanFormatError, match="right_hand_active"):
        H.read_human_hdf5(bad)
    bad2 = tmp_path / "shape.hdf5"
    _rewrite(path, bad2, body_pose=data["body_pose"][:, :23])
    with pytest.raises(H.HumanFormatError, match=r"body_pose has shape"):
        H.read_human_hdf5(bad2)


def test_duplicate_timestamps_are_dropped(short_episode, tmp_path):
    path, _ = short_episode
    with h5py.File(path, "r") as f:
        ts = f["local_timestamps_ns"][()]
    ts2 = ts.copy()
    ts2[10] = ts2[9]
    dup = tmp_path / "dup.hdf5"
    _rewrite(path, dup, local_timestamps_ns=ts2)
    rec = H.read_human_hdf5(dup)
    assert rec.dropped_samples == 1 and np.all(np.diff(rec.t_s) > 0)


def test_robot_joint_maps_match_the_project_model():
    mujoco = pytest.importorskip("mujoco")
    from egohumanoid.model import ROBOT_MJCF as DEFAULT_MODEL
    from egohumanoid.model import load_robot_spec

    names = load_robot_spec().body_joint_names
    assert names[0] == "left_hip_pitch_joint" and names[12] == "waist_yaw_joint"
    assert names[15] == "left_shoulder_pitch_joint" and names[22] == "right_shoulder_pitch_joint"
    m = mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL))
    for n in names:
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) >= 0, n
    # Dex3 SDK order of one hand (robot_state_t.hand_q): index_0, index_1, middle_0, middle_1 at 3..6.
    from egohumanoid.align.config import RobotConfig

    assert RobotConfig().flexion_joints == (3, 4, 5, 6)
    for side, sign in (("left", -1), ("right", 1)):
        for _j, suffix in zip((3, 5), ("index_0", "middle_0")):
            jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{side}_hand_{suffix}_joint")
            lo, hi = m.jnt_range[jid]
            assert (hi > 0.5) if sign > 0 else (lo < -0.5), (side, suffix)  # closing direction


def test_robot_log_time_unit_is_microseconds(tmp_path):
    pytest.importorskip("lcm")
    from egohumanoid.formats.robot_lcm import read_robot_log
    from egohumanoid.formats.synthetic_robot import generate_robot_log

    script = ((1.0, 0.0, 0.0, 0.0, 0, 0),)
    generate_robot_log(tmp_path / "r.lcm", script=script, t0_us=2_000_000)
    rec = read_robot_log(tmp_path / "r.lcm")
    assert np.isclose(rec.state_t_s[0], 2.0) and np.isclose(np.median(np.diff(rec.state_t_s)), 0.002)
    assert np.isclose(np.median(np.diff(rec.camera_t_s)), 0.05)


def test_rigid_hand_frame_fit_keeps_the_frame_definition_with_less_noise():
    """The pipeline's wrist frame (a least-squares fit of the episode's palm template) equals the
    joint-defined EE frame on a noise-free hand in any pose, and is less noisy than it."""
    from egohumanoid.align.frames import rigid_hand_frames

    rng = np.random.default_rng(4)
    for side in ("left", "right"):
        P0 = hand_joints_in_ee(np.linspace(0, 1, 500), side)  # fingers open .. closed
        Rt = Rotation.random(500, random_state=2).as_matrix()
        tr = rng.normal(0, 1, (500, 3))
        P = np.einsum("nij,nkj->nki", Rt, P0) + tr[:, None]
        R, p = rigid_hand_frames(P, side)
        assert np.allclose(R, Rt, atol=1e-9) and np.allclose(p, tr, atol=1e-9)
        assert np.allclose(np.linalg.det(R), 1.0)
        noisy = P + rng.normal(0, 0.0015, P.shape)

        def err(R_, Rt=Rt):
            return np.linalg.norm(Rotation.from_matrix(np.swapaxes(Rt, 1, 2) @ R_).as_rotvec(), axis=1).mean()

        R_fit, p_fit = rigid_hand_frames(noisy, side)
        R_j, p_j = hand_frames(noisy, side)
        assert err(R_fit) < 0.8 * err(R_j)
        assert np.linalg.norm(p_fit - tr, axis=1).mean() < 0.5 * np.linalg.norm(p_j - tr, axis=1).mean()


@pytest.mark.parametrize("facing", [0.0, 2.0])
def test_locomotion_signs_from_a_hand_built_recording(facing):
    """Independent of the generator: a body built joint by joint in the z-up world, facing
    ``facing`` rad. Moving toward its left gives vy = +1, forward vx = +1, turning counter-clockwise
    seen from above (heading increasing) yaw = +1; the y-up file round trip keeps them."""
    from egohumanoid.align.config import load_align_config
    from egohumanoid.align.human_actions import align_human_recording

    t = np.arange(0, 4.0, 0.01)
    n = len(t)

    def recording(vel_local, yaw_rate):
        heading = facing + yaw_rate * t
        fwd = np.array([np.cos(facing), np.sin(facing), 0.0])
        left = np.array([-np.sin(facing), np.cos(facing), 0.0])
        pelvis = np.array([1.0, 2.0, 0.95]) + t[:, None] * (vel_local[0] * fwd + vel_local[1] * left)
        body = np.repeat(pelvis[:, None], 24, axis=1)
        hip_y = np.stack([-np.sin(heading), np.cos(heading), np.zeros(n)], axis=1) * 0.09
        body[:, H.BODY["left_hip"]] = pelvis + hip_y
        body[:, H.BODY["right_hip"]] = pelvis - hip_y
        body[:, H.BODY["head"]] += (0, 0, 0.6)
        hands = np.zeros((n, 2, 26, 3))
        for k, side in enumerate(("left", "right")):
            hands[:, k] = hand_joints_in_ee(np.zeros(n), side) + pelvis[:, None] + (0.3, 0.2 - 0.4 * k, 0.1)
        return H.HumanRecording(
            path="built",
            t_s=t,
            t0_ns=0,
            body_pos=body,
            body_quat=np.zeros((n, 24, 4)),
            hand_pos=hands,
            hand_valid=np.ones((n, 2), bool),
            controller_pose=np.zeros((n, 2, 7)),
        )

    cfg = load_align_config()
    for vel, yaw, want in (
        ((0.3, 0.0), 0.0, (1, 0, 0)),
        ((0.0, 0.3), 0.0, (0, 1, 0)),
        ((-0.2, 0.0), 0.0, (-1, 0, 0)),
        ((0.0, -0.3), 0.0, (0, -1, 0)),
        ((0.0, 0.0), 0.6, (0, 0, 1)),
        ((0.0, 0.0), -0.6, (0, 0, -1)),
    ):
        ep = align_human_recording(recording(vel, yaw), cfg)
        mid = ep.actions[20:60, 12:15]
        assert np.all(mid == np.asarray(want, np.float32)), (facing, vel, yaw, np.unique(mid, axis=0))
    # through the file: z-up -> y-up rows -> read_human_hdf5 -> the same base frame
    rec = recording((0.0, 0.3), 0.0)
    back_pos, _ = H.poses_y_up_to_z_up(
        np.concatenate([rec.body_pos @ H.Y_UP_TO_Z_UP, np.tile([0, 0, 0, 1.0], (n, 24, 1))], -1)
    )
    assert np.allclose(back_pos, rec.body_pos)
