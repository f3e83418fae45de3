"""Robot episodes in the official release's HDF5 layout (its teleop exporter's files, with the
merge step's JPEG frames) align and export like this project's LCM logs."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from egohumanoid.align import align_robot_hdf5_episode
from egohumanoid.cli import main as cli_main
from egohumanoid.formats.robot_hdf5 import RobotHdf5Error, read_robot_hdf5, write_robot_hdf5

RATE = 20.0


def _ramp(t, a, b):
    return np.clip((t - a) / (b - a), 0.0, 1.0)


def _episode(path, images=True):
    """10 s at 20 Hz: walk forward 1-3 s, left wrist +10 cm x over 2-4 s, turn right 4-5 s, right
    wrist 0.3 rad about z over 5-7 s, step right 6-7 s, squat 10 cm over 7-8 s, left grasp 3-6 s."""
    t = 1_766_000_000.0 + np.arange(200) / RATE  # time.time() seconds
    r = t - t[0]
    eef = np.zeros((200, 2, 7))
    eef[:, 0, :3] = np.stack([0.20 + 0.10 * _ramp(r, 2, 4), np.full(200, 0.15), np.full(200, 0.10)], 1)
    eef[:, 1, :3] = (0.20, -0.15, 0.10)
    eef[:, 0, 3:] = (1, 0, 0, 0)
    eef[:, 1, 3:] = Rotation.from_rotvec(np.outer(0.3 * _ramp(r, 5, 7), [0, 0, 1])).as_quat(scalar_first=True)
    nav = np.zeros((200, 3))
    nav[(r >= 1) & (r < 3), 0] = 0.2
    nav[(r >= 4) & (r < 5), 2] = -0.3
    nav[(r >= 6) & (r < 7), 1] = -0.2
    height = 0.74 - 0.10 * _ramp(r, 7, 8)
    hands = np.zeros((200, 2), np.int32)
    hands[(r >= 3) & (r < 6), 0] = 1
    frames = [np.full((48, 64, 3), (i, 255 - i, 128), np.uint8) for i in range(200)] if images else None
    write_robot_hdf5(
        path,
        t,
        eef,
        nav,
        height,
        hands,
        q=np.zeros((200, 43)),
        joint_names=[f"j{i}" for i in range(43)],
        task_prompt="walk",
        images=frames,
    )
    return r, nav, hands


def test_official_robot_episode_aligns(tmp_path):
    r, nav, hands = _episode(tmp_path / "episode_0.hdf5")
    ep = align_robot_hdf5_episode(tmp_path / "episode_0.hdf5")
    assert ep.source == "robot" and ep.meta["base_frame"] == "pelvis_link" and len(ep) == 200
    ts = ep.timestamps_s - ep.timestamps_s[0]
    np.testing.assert_array_equal(ep.actions[:, 12], np.sign(np.interp(ts, r, nav[:, 0])))
    np.testing.assert_array_equal(ep.actions[:, 13], np.sign(np.round(np.interp(ts, r, nav[:, 1]), 6)))
    np.testing.assert_array_equal(ep.actions[:, 14], np.sign(np.round(np.interp(ts, r, nav[:, 2]), 6)))
    np.testing.assert_array_equal(ep.actions[:, 15], hands[:, 0])
    assert abs(ep.actions[:, 17].sum() + 0.10) < 1e-9  # squat of 10 cm, the release's delta_height
    # the wrist deltas compose to the file's motion (deltas in the wrist frame: T_end = T_0 D_0 ... D_n)
    w = ep.wrist_poses
    left = np.linalg.inv(w[0, 0]) @ w[-1, 0]
    assert abs(left[0, 3] - 0.10) < 2e-3 and abs(left[1, 3]) < 1e-3
    right = Rotation.from_matrix(np.linalg.inv(w[0, 1])[:3, :3] @ w[-1, 1][:3, :3]).as_rotvec()
    np.testing.assert_allclose(right, [0, 0, 0.3], atol=5e-3)
    np.testing.assert_array_equal(ep.frame_index, np.arange(200))  # one JPEG per row


def test_align_actions_and_export_take_official_robot_files(tmp_path, capsys):
    src = tmp_path / "official"
    src.mkdir()
    _episode(src / "episode_0.hdf5")
    rc = cli_main(["align", "actions", str(src), "--out", str(tmp_path / "aligned"), "--jobs", "1"])
    assert rc == 0
    summary = json.loads((tmp_path / "aligned" / "summary.json").read_text())
    assert [e["kind"] for e in summary["episodes"]] == ["robot_hdf5"]
    capsys.readouterr()
    rc = cli_main(["export", "lerobot", str(src / "episode_0.hdf5"), "--out", str(tmp_path / "ds"), "--task", "walk"])
    assert rc == 0
    info = json.loads((tmp_path / "ds" / "meta" / "info.json").read_text())
    assert info["total_episodes"] == 1 and info["total_frames"] == 200
    import av

    vids = list((tmp_path / "ds").rglob("*.mp4"))
    with av.open(str(vids[0])) as c:
        f = next(c.decode(video=0)).to_ndarray(format="rgb24")
    assert np.abs(f.reshape(-1, 3).mean(axis=0) - (0, 255, 128)).max() < 6  # RGB kept through the JPEG


def test_bad_official_robot_files_are_refused(tmp_path):
    p = tmp_path / "e.hdf5"
    _episode(p, images=False)
    with h5py.File(p, "a") as f:
        del f["hand_status"]
    with pytest.raises(RobotHdf5Error, match=r"missing dataset\(s\) \['hand_status'\]"):
        read_robot_hdf5(p)
    _episode(p, images=False)
    with h5py.File(p, "a") as f:
        d = f["observation_eef_state"][()]
        d[5, 3:7] = (0.0, 0.0, 0.0, 0.0)
        f["observation_eef_state"][...] = d
    with pytest.raises(RobotHdf5Error, match="row 5 has a quaternion of norm 0.000"):
        read_robot_hdf5(p)
    _episode(p, images=False)
    with h5py.File(p, "a") as f:
        f["timestamp"][...] = f["timestamp"][()] * 1e9  # nanoseconds instead of seconds
    with pytest.raises(RobotHdf5Error, match="expected seconds"):
        read_robot_hdf5(p)
