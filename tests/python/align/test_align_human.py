"""Human action alignment against the synthetic ground truth (egohumanoid.formats.synthetic):
bins, wrists after integrating the deltas, grippers, turning in place, the round trip through the
controller's integrator, flags, and the video frame index."""

from __future__ import annotations

import numpy as np
import pytest

from egohumanoid import spec
from egohumanoid.align import AlignedEpisode, Flag, align_human_episode
from egohumanoid.formats.synthetic import SyntheticConfig, generate
from egohumanoid.geometry import so3


@pytest.fixture(scope="module", params=[11, 12])
def aligned(request, tmp_path_factory):
    path = tmp_path_factory.mktemp("human") / f"ep{request.param}.hdf5"
    truth = generate(path, SyntheticConfig(seed=request.param))
    return align_human_episode(path), truth, path


def _common(ep, truth):
    n = min(len(ep), len(truth.t_s))
    assert abs(len(ep) - len(truth.t_s)) <= 1
    assert np.allclose(ep.timestamps_s[:n] - ep.timestamps_s[0], truth.t_s[:n], atol=1e-6)
    return n


def test_output_shapes_and_spec(aligned):
    ep, truth, _ = aligned
    t = len(ep)
    assert ep.actions.shape == (t, spec.ACTION_DIM) and ep.actions.dtype == np.float32
    assert ep.wrist_poses.shape == (t, 2, 4, 4) and ep.flags.shape == (t,) and ep.frame_index.shape == (t,)
    spec.validate_actions(ep.actions)
    assert np.allclose(np.diff(ep.timestamps_s), spec.STEP_PERIOD_S, atol=1e-9)
    assert ep.source == "human" and np.all(ep.frame_index == -1)  # no video given
    assert np.all(ep.actions[-1, :12] == 0) and ep.flags[-1] & Flag.FINAL_STEP


def test_locomotion_bins_agree_away_from_transitions(aligned):
    ep, truth, _ = aligned
    n = _common(ep, truth)
    away = ~truth.near_transition[:n]
    bins = ep.actions[:n, spec.LOCOMOTION]
    agree = np.all(bins[away] == truth.bins[:n][away], axis=1).mean()
    assert agree >= 0.95, agree
    for j in range(3):  # every bin value of every axis occurs in the script
        assert set(np.unique(bins[away, j])) == {-1.0, 0.0, 1.0}


def test_turning_in_place_is_detected_and_path_tangent_misses_it(aligned):
    ep, truth, path = aligned
    n = _common(ep, truth)
    names = [truth.script[s].name for s in truth.segment[:n]]
    for seg, sign in (("turn_in_place_left", 1), ("turn_in_place_right", -1)):
        m = np.array([nm == seg for nm in names]) & ~truth.near_transition[:n]
        assert m.sum() > 20
        b = ep.actions[:n][m][:, spec.LOCOMOTION]
        assert np.mean(b[:, 2] == sign) > 0.95 and np.mean(b[:, 0] == 0) > 0.95 and np.mean(b[:, 1] == 0) > 0.95
    # The paper's path-tangent heading cannot see a turn without translation, nor a side step.
    pt = align_human_episode(path, config={"locomotion": {"heading": "path_tangent"}})
    # (during a turn in place its heading follows the sway of the pelvis, right only by chance)
    m = np.array([nm.startswith("turn_in_place") for nm in names]) & ~truth.near_transition[:n]
    assert np.mean(pt.actions[:n][m][:, 14] == truth.bins[:n][m][:, 2]) < 0.9
    m = np.array([nm.startswith("side_step") for nm in names]) & ~truth.near_transition[:n]
    assert np.mean(pt.actions[:n][m][:, 13] == truth.bins[:n][m][:, 1]) < 0.5
    assert np.mean(pt.actions[:n][m][:, 12] != 0) > 0.9  # a side step comes out as walking


def test_wrist_positions_after_integrating_deltas_within_1cm_over_10s(aligned):
    ep, truth, _ = aligned
    n = _common(ep, truth)
    for start in range(0, n - 200, 200):  # every 10 s window of the episode
        sl = slice(start, start + 201)
        for k, ws in enumerate(spec.WRISTS):
            T = so3.integrate_deltas(truth.wrist_poses[start, k], ep.actions[sl][:-1, ws].astype(np.float64))
            ok = (ep.flags[sl] & np.uint8(Flag.LEFT_HAND_LOST << k)) == 0
            err = np.linalg.norm(T[:, :3, 3] - truth.wrist_poses[sl, k, :3, 3], axis=1)
            assert err[ok].max() < 0.01, (start, k, err[ok].max())


def test_gripper_agrees(aligned):
    ep, truth, _ = aligned
    n = _common(ep, truth)
    agree = (ep.actions[:n, spec.GRIPPER] == truth.grippers[:n]).mean(axis=0)
    assert np.all(agree >= 0.95), agree
    assert truth.grippers[:n].sum(axis=0).min() > 20  # there are grasps to agree with


def test_delta_height_follows_the_squat(aligned):
    """The stand/squat commands add up to the script's pelvis height; the walks' bob is no command."""
    ep, truth, _ = aligned
    n = _common(ep, truth)
    z_true = truth.height[:n] - truth.height[0]
    z_est = np.cumsum(ep.actions[:n, spec.DELTA_HEIGHT])
    assert ep.actions[0, spec.DELTA_HEIGHT] == 0.0
    assert np.abs(z_est - z_true).max() < 0.01
    assert z_true.min() < -0.2  # the script squats
    walking = np.any(truth.bins[:n] != 0, axis=1) & ~truth.near_transition[:n]
    assert walking.sum() > 100 and np.all(ep.actions[:n][walking, spec.DELTA_HEIGHT] == 0)


def test_dropouts_are_flagged_and_held(aligned):
    ep, truth, _ = aligned
    n = _common(ep, truth)
    for k in range(2):
        lost = (ep.flags[:n] & np.uint8(Flag.LEFT_HAND_LOST << k)) != 0
        assert np.all(lost[truth.hand_lost[:n, k]])  # every lost step is flagged
        assert lost.mean() < 0.1
    assert 0 < ep.flagged_share < 0.15


def native_integrate(T0_left, T0_right, actions):
    """The controller's integrator (C++, through the C ABI; no clamping), or skip with the reason."""
    try:
        from egohumanoid.native import actions as native_actions
        from egohumanoid.native._lib import NativeLibraryMissing
    except ImportError as e:
        pytest.skip(f"egohumanoid.native.actions not available ({e})")
    try:
        left, right, heights, clamps = native_actions.integrate_deltas(T0_left, T0_right, actions)
    except NativeLibraryMissing as e:
        pytest.skip(str(e))
    except AttributeError as e:  # a library built before the actions ABI existed
        pytest.skip(f"the C library lacks the actions ABI, rebuild it (make build): {e}")
    assert clamps == 0
    return left, right, heights


def test_round_trip_reference_integrator_reproduces_wrist_poses(aligned):
    ep, _, _ = aligned
    for k, ws in enumerate(spec.WRISTS):
        # The stored float32 actions, integrated over the whole episode, stay within 1e-6.
        T = so3.integrate_deltas(ep.wrist_poses[0, k], ep.actions[:-1, ws].astype(np.float64))
        assert np.abs(T - ep.wrist_poses[:, k]).max() < 1e-6
        T64 = so3.integrate_deltas(ep.wrist_poses[0, k], so3.pose_deltas(ep.wrist_poses[:, k]))
        assert np.abs(T64 - ep.wrist_poses[:, k]).max() < 1e-9


def test_round_trip_controller_integrator(aligned):
    """Deltas integrated by the controller's own integrator reproduce wrist_poses within 1e-6."""
    ep, _, _ = aligned
    left, right, heights = native_integrate(ep.wrist_poses[0, 0], ep.wrist_poses[0, 1], ep.actions[:-1])
    assert np.abs(left - ep.wrist_poses[:, 0]).max() < 1e-6
    assert np.abs(right - ep.wrist_poses[:, 1]).max() < 1e-6
    ref = so3.integrate_deltas(ep.wrist_poses[0, 0], ep.actions[:-1, spec.LEFT_WRIST].astype(np.float64))
    assert np.abs(left - ref).max() < 1e-12  # same math as the numpy reference
    dz = np.concatenate([[0.0], np.cumsum(ep.actions[:-1, spec.DELTA_HEIGHT].astype(np.float64))])
    assert np.abs(heights - heights[0] - dz).max() < 1e-9


def test_save_and_load(aligned, tmp_path):
    ep, _, _ = aligned
    p = ep.save(tmp_path / "ep.npz")
    back = AlignedEpisode.load(p)
    assert np.array_equal(back.actions, ep.actions) and np.array_equal(back.flags, ep.flags)
    assert back.meta["path"] == ep.meta["path"] and back.source == "human"


def test_video_frame_index_from_pts(aligned, tmp_path):
    from egohumanoid.formats.video import write_mp4

    ep0, truth, path = aligned
    fps = 30.0
    dur = truth.t_s[-1] + 0.2
    video = tmp_path / "ego.mp4"
    write_mp4(video, (np.full((48, 64, 3), 0, np.uint8) for _ in range(int(dur * fps))), fps)
    ep = align_human_episode(path, video=video)
    expected = np.round((ep.timestamps_s - ep.timestamps_s[0]) * fps).astype(int)
    assert np.abs(ep.frame_index - expected).max() <= 1
    assert np.all(np.diff(ep.frame_index) >= 0)
    assert not np.any(ep.flags & np.uint8(Flag.NO_VIDEO_FRAME))
    # A video shorter than the recording flags the steps without a frame.
    short = tmp_path / "short.mp4"
    write_mp4(short, (np.zeros((48, 64, 3), np.uint8) for _ in range(int(10 * fps))), fps)
    ep2 = align_human_episode(path, video=short)
    far = (ep2.flags & np.uint8(Flag.NO_VIDEO_FRAME)) != 0
    assert far[-10:].all() and not far[:150].any()


def test_edge_cases_short_episode_and_hand_never_tracked(tmp_path):
    import h5py

    from egohumanoid.formats.synthetic import Segment

    generate(tmp_path / "short.hdf5", SyntheticConfig(seed=1, script=(Segment(0.08),), dropouts_per_hand=0))
    ep = align_human_episode(tmp_path / "short.hdf5")
    assert len(ep) == 2 and np.all(np.isfinite(ep.actions))
    generate(tmp_path / "lost.hdf5", SyntheticConfig(seed=1, script=(Segment(3.0, vx=0.3),), dropouts_per_hand=0))
    with h5py.File(tmp_path / "lost.hdf5", "a") as f:
        f["left_hand_active"][...] = 0
    ep = align_human_episode(tmp_path / "lost.hdf5")
    lost = np.uint8(Flag.LEFT_HAND_LOST | Flag.LEFT_HAND_HELD)
    assert np.all(ep.flags & lost == lost)
    assert np.all(ep.actions[:, spec.LEFT_WRIST] == 0) and np.all(ep.actions[:, 15] == 0)
    assert np.any(ep.actions[:, spec.RIGHT_WRIST] != 0)
    # Zero rows flagged active (a tracker glitch) count as a loss, not as a degenerate frame.
    with h5py.File(tmp_path / "lost.hdf5", "a") as f:
        rows = f["right_hand_pose"][()]
        rows[100:120] = 0.0
        f["right_hand_pose"][...] = rows
    ep = align_human_episode(tmp_path / "lost.hdf5")
    assert np.all(np.isfinite(ep.actions))
    assert np.all(ep.flags[20:24] & np.uint8(Flag.RIGHT_HAND_LOST))


def test_video_image_folder_named_by_ns_timestamps(aligned, tmp_path):
    import cv2

    _, truth, path = aligned
    t0 = SyntheticConfig().t0_ns
    folder = tmp_path / "frames"
    folder.mkdir()
    period_ns = 40_000_000  # 25 fps, starting 0.5 s after the recording
    for i in range(200):
        cv2.imwrite(str(folder / f"{t0 + 500_000_000 + i * period_ns}.jpg"), np.zeros((8, 8, 3), np.uint8))
    ep = align_human_episode(path, video=folder)
    rel = ep.timestamps_s - ep.timestamps_s[0]
    inside = (rel > 0.55) & (rel < 0.5 + 199 * 0.04 - 0.05)
    expected = np.round((rel - 0.5) / 0.04).clip(0, 199)
    assert np.abs(ep.frame_index[inside] - expected[inside]).max() <= 1
    far = (ep.flags & np.uint8(Flag.NO_VIDEO_FRAME)) != 0
    assert far[rel < 0.44].all() and not far[inside].any()
