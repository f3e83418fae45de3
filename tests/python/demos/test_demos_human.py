"""The kinematic human in the task scenes: its episodes in the official HDF5 layout and rates, read
and aligned by the project's reader and aligner unchanged, scored by the stage detectors, its hands
in its ego video, held-out styles refused, and the action / view transfer checks on one episode."""

from __future__ import annotations

import dataclasses
import math

import h5py
import numpy as np
import pytest

from egohumanoid.align import align_human_episode
from egohumanoid.align.actions import human_step_frames
from egohumanoid.align.config import load_align_config
from egohumanoid.align.human_actions import align_human_recording
from egohumanoid.dataset.human import build_human_episode
from egohumanoid.dataset.jobs import HumanJob
from egohumanoid.demos.human_body import RATIOS, BodyShape
from egohumanoid.demos.human_cart import plan_cart_stowing
from egohumanoid.demos.human_episode import HumanEpisodeConfig, check_style, generate_human_episode
from egohumanoid.demos.human_motion import COL
from egohumanoid.demos.human_record import TrackerNoise, frame_timestamps_ns
from egohumanoid.demos.human_tasks import plan_trash_disposal
from egohumanoid.demos.human_transfer import TransferTolerances, action_transfer, view_transfer
from egohumanoid.formats.human_hdf5 import BODY, DATASETS, read_human_hdf5
from egohumanoid.formats.video import open_video
from egohumanoid.tasks.config import TASKS, default_config

SMALL = HumanEpisodeConfig(width_px=320, height_px=180, fps=15.0, noise=TrackerNoise(dropouts_per_hand=(1, 2)))


@pytest.fixture(scope="module")
def trash(tmp_path_factory):
    ep = generate_human_episode(
        "trash_disposal", "lab_bin", 0, tmp_path_factory.mktemp("human"), dataclasses.replace(SMALL, keep_depth=True)
    )
    yield ep
    ep.close()


@pytest.fixture(scope="module")
def aligned(trash):
    return align_human_episode(trash.hdf5, video=trash.video)


def test_hdf5_layout_and_rates(trash):
    with h5py.File(trash.hdf5, "r") as f:
        assert set(DATASETS) <= set(f.keys())
        n = len(f["local_timestamps_ns"])
        assert f["body_pose"].shape == (n, 24, 7) and f["left_hand_pose"].shape == (n, 26, 7)
        assert f["right_controller_pose"].shape == (n, 7) and f["left_hand_active"].shape == (n,)
        assert f["body_pose"].compression == "gzip"
        ts = f["local_timestamps_ns"][()]
        body = f["body_pose"][()]
        active = np.stack([f["left_hand_active"][()], f["right_hand_active"][()]], axis=1).astype(bool)
        hands = np.stack([f["left_hand_pose"][()], f["right_hand_pose"][()]], axis=1)
    assert ts.dtype == np.int64 and ts[0] > 1e18  # nanoseconds on a device clock
    steps = np.diff(ts) * 1e-9
    assert 0.0098 < np.median(steps) < 0.0102 and 0.0005 < steps.std() < 0.002  # ~100 Hz, jittered
    q = body[..., 3:]
    assert np.allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-5)  # x y z qx qy qz qw
    # y-up headset world: the head is above the pelvis along +y
    assert np.median(body[:, BODY["head"], 1] - body[:, BODY["pelvis"], 1]) > 0.5
    # short hand-tracking losses: flags cleared, rows NaN or zero, each 0.15-0.5 s
    assert (~active).any(axis=0).all()
    lost = hands[~active]
    assert np.all(np.isnan(lost) | (lost == 0))
    for k in range(2):
        edges = np.flatnonzero(np.diff(active[:, k].astype(int)))
        for a, b in zip(edges[::2], edges[1::2]):
            assert 0.1 < (ts[b] - ts[a]) * 1e-9 < 0.55


def test_reader_and_aligner_read_it_unchanged(trash, aligned):
    rec = read_human_hdf5(trash.hdf5)
    assert rec.dropped_samples == 0 and rec.body_lost_samples == 0
    assert 0.8 < rec.hand_valid.mean() < 1.0
    assert np.all(aligned.frame_index >= 0)
    # the aligned base path is the human's (the file's world is the task frame, y-up)
    t = aligned.timestamps_s - aligned.timestamps_s[0]
    pel, yaw = trash.motion.base(t)
    err = np.linalg.norm(aligned.base_poses[:, :2, 3] - pel[:, :2], axis=1)
    assert np.sqrt(np.mean(err**2)) < 0.03
    # grippers: right closed on the trash until the release, open at the end; left open
    release = next(e[0] for e in trash.info["events"] if e[1] == "release")
    g = aligned.actions[:, 15:17]
    assert g[t < release - 0.5, 1].mean() > 0.95 and g[-20:, 1].max() == 0 and g[:, 0].mean() < 0.05
    # the walk is labelled forward, the stands not
    vx = aligned.actions[:, 12]
    walking = trash.motion.channels(t)["speed"] > 0.15
    assert (vx[walking] == 1).mean() > 0.85 and (vx[t > release] == 0).all()


def test_the_human_performs_the_task_under_physics(trash):
    assert trash.ok and all(trash.trial["stages"].values()), trash.trial
    release = next(e[0] for e in trash.info["events"] if e[1] == "release")
    ft = trash.record.frame_t
    z = trash.record.object_paths["trash"][:, 2]
    before = z[(ft > release - 1.0) & (ft < release)]
    assert np.ptp(before) < 0.08  # carried with the hand
    assert z[-1] < before.mean() - 0.3  # then fell into the bin under physics


def test_the_human_transfers_the_toy_with_both_hands(tmp_path):
    ep = generate_human_episode("toy_transfer", "home_cabinet", 1, tmp_path, HumanEpisodeConfig(video=False))
    ep.close()
    assert ep.ok and all(ep.trial["stages"].values()), ep.trial
    grasps = [e for e in ep.info["events"] if e[1] == "grasp"]
    assert sorted(h for e in grasps for h in e[2]) == [0, 1]  # taken by both hands from the stand
    z = ep.record.object_paths["toy"][:, 2]
    assert z.max() > z[0] + 0.04  # lifted off the stand


def _cart_travel(path: np.ndarray, ft: np.ndarray, t0: float, t1: float) -> float:
    a, b = (int(np.searchsorted(ft, t)) for t in (t0, t1))
    return float(np.linalg.norm(path[min(b, len(ft) - 1), :2] - path[a, :2]))


def test_the_human_pushes_the_cart_and_stows_the_toy(tmp_path):
    """The cart moves only by the palms' connect constraints (physics), the toy falls into its basket,
    and the task's own stage detectors score all four stages."""
    ep = generate_human_episode("cart_stowing", "store_snacks", 1, tmp_path, HumanEpisodeConfig(video=False))
    ep.close()
    assert ep.ok and all(ep.trial["stages"].values()), ep.trial
    ev = ep.info["events"]
    bar = [(e[0], e[1], e[2][0]) for e in ev if e[3] == "cart"]
    assert [k for _, k, _ in bar] == ["grasp"] * 2 + ["release"] * 2 + ["grasp"] * 2 + ["release"] * 2
    assert sorted(h for _, k, h in bar if k == "grasp") == [0, 0, 1, 1]  # both hands, twice
    toy = [(e[0], e[1], tuple(e[2])) for e in ev if e[3] == "toy"]
    assert [(k, h) for _, k, h in toy] == [("grasp", (0,)), ("release", (0,))]  # the left hand alone
    ft, cart, toy_p = ep.record.frame_t, ep.record.object_paths["cart"], ep.record.object_paths["toy"]
    (t_hold, _, _), (t_let, _, _), (t_retake, _, _), (t_end, _, _) = bar[0], bar[2], bar[4], bar[6]
    assert _cart_travel(cart, ft, t_hold, t_let) > 1.0  # pushed beside the shelf
    assert _cart_travel(cart, ft, t_let + 0.2, t_retake) < 0.02  # left standing while not held
    assert _cart_travel(cart, ft, t_retake, t_end) > 0.5  # pushed on, the toy in it
    i = int(np.searchsorted(ft, toy[1][0]))
    assert toy_p[-1, 2] < toy_p[i, 2] - 0.2  # dropped into the basket under physics
    assert np.linalg.norm(toy_p[-1, :2] - toy_p[i + 30, :2]) > 0.5  # and carried on by the cart


def test_a_cart_pushed_with_open_hands_does_not_move(tmp_path):
    """Hands that do not close on the bar hold nothing: the (collision-free) palms pass the cart and
    it stays put, so S1 fails; nothing poses the cart but the constraints."""

    def open_hands(info, shape, rng):
        tl = plan_cart_stowing(info, shape, rng)
        tl.rows = tl.rows[: int(tl.marks["parked"] / tl.dt)]
        for row in tl.rows:
            row[COL["lcurl"]] = row[COL["rcurl"]] = 0.0
        return tl

    ep = generate_human_episode(
        "cart_stowing", "lab_table_cart", 0, tmp_path, HumanEpisodeConfig(video=False), plan=open_hands
    )
    ep.close()
    assert not ep.ok and not ep.trial["stages"]["push_to_table"]
    cart = ep.record.object_paths["cart"]
    assert np.linalg.norm(cart[-1, :2] - cart[0, :2]) < 0.01
    assert np.linalg.norm(ep.motion.base(np.array([ep.motion.duration_s]))[0][0, :2] - ep.start[:2]) > 1.0


def test_a_failed_human_is_reported(tmp_path):
    def dropping(info, shape, rng):  # the trash slips out of the hand 3 s into the carry
        tl = plan_trash_disposal(info, shape, rng)
        for row in tl.rows[int(3.0 / tl.dt) :]:
            row[COL["rcurl"]] = 0.0
        return tl

    ep = generate_human_episode(
        "trash_disposal", "lab_bin", 0, tmp_path, HumanEpisodeConfig(video=False), plan=dropping
    )
    ep.close()
    assert not ep.ok and not ep.trial["stages"]["approach"]
    assert "trash" in ep.reason


def test_body_proportions_camera_and_gait(trash):
    h = trash.info["height_m"]
    assert 1.6 <= h <= 1.8
    for seed in range(6):
        rng = np.random.default_rng([seed, 0x48554D])
        assert 1.6 <= rng.uniform(*SMALL.height_range_m) <= 1.8
    s = BodyShape(1.75)
    assert s.eye_z == pytest.approx(RATIOS["eye_z"] * 1.75) and s.arm_m == pytest.approx(0.332 * 1.75)
    # the head camera at eye height, well above the robot's (~1.2 m)
    assert abs(trash.cam_T[0, 2, 3] - RATIOS["eye_z"] * h) < 0.03 and trash.cam_T[0, 2, 3] - 1.2 > 0.25
    # gait: the head bobs at the step frequency (~2 Hz) while walking
    t = np.arange(0.0, trash.motion.duration_s, 0.01)
    walking = trash.motion.channels(t)["speed"] > 0.15
    seg = np.flatnonzero(walking)
    tw = t[seg[0] : seg[-1]]
    body, _, _ = trash.scene.joints_at(trash.motion, tw)
    z = body[:, BODY["head"], 2] - body[:, BODY["head"], 2].mean()
    spec = np.abs(np.fft.rfft(z * np.hanning(len(z))))
    f = np.fft.rfftfreq(len(z), 0.01)
    assert 1.7 < f[np.argmax(spec[1:]) + 1] < 2.1


def test_the_humans_hands_are_in_the_ego_view(trash):
    t_carry = 0.5
    i = int(round(t_carry * SMALL.fps))
    with_h, _ = trash.render_frames([i])
    without, _ = trash.render_frames([i], human=False)
    diff = np.abs(with_h[0].astype(int) - without[0].astype(int)).sum(axis=2) > 60
    hgt, w = diff.shape
    ys, xs = np.nonzero(diff)
    assert diff.mean() > 0.005 and ys.mean() > hgt / 2  # in the lower half of the view
    assert diff[:, w // 2 :].sum() > diff[:, : w // 2].sum()  # the right hand, holding the trash
    with open_video(trash.video) as v:  # and it is what the video shows
        frame = next(v.frames([i])).astype(int)
    assert np.abs(frame - with_h[0]).mean() < np.abs(frame - without[0]).mean()


def test_a_render_does_not_depend_on_the_one_before(trash):
    """MuJoCo places the lights from the camera of the previous scene update; the human's renders
    (video, depth, the view-transfer target) must each depend on their own camera only."""
    first = trash.render_frames([7])[0][0]
    trash.render_frames([len(trash.record.frame_t) - 1])
    assert np.array_equal(trash.render_frames([7])[0][0], first)


def test_depth_alone_is_the_depth_rendered_with_the_colour(trash):
    """The view alignment's depth (kept from the video's colour pass: keep_depth) and the depth read
    back beside a colour render are, bit for bit, MuJoCo's own depth-mode render of that frame."""
    ids = [3, len(trash.record.frame_t) // 2, len(trash.record.frame_t) - 1]
    assert trash.depth_cache is not None
    fb, fh, _ = trash.scene.joints_at(trash.motion, trash.record.frame_t[ids])
    own = []
    for j, i in enumerate(ids):  # Renderer.enable_depth_rendering: a second pass
        trash.scene.pose_avatar(fb[j], fh[j])
        own.append(
            trash.scene.render_depth(
                trash.record.frame_qpos[i], trash.cam_T[i], trash.info["fovy_deg"], tuple(trash.info["video_hw"])
            )
        )
    np.testing.assert_array_equal(trash.depth_frames(ids), np.stack(own))
    np.testing.assert_array_equal(trash.render_frames(ids, depth=True)[1], np.stack(own))
    assert (own[0] > 0).mean() > 0.5
    assert not [p for p in trash.hdf5.parent.iterdir() if "depth" in p.name]  # the cache leaves no file


def test_a_video_of_the_aligned_steps_frames_only(tmp_path):
    """``frames="steps"`` renders and writes only the frames the aligner gives its 20 Hz steps (here 2 of
    every 3 at 30 fps), with their own timestamps: the aligner reading the written files picks the same
    frames (the same timestamps, re-indexed) and labels the steps exactly as with every frame, and each
    frame, as written, kept (keep_frames) and decoded, is bit for bit the render of that frame."""
    tiny = dataclasses.replace(SMALL, width_px=96, height_px=54, fps=30.0)
    every = generate_human_episode(
        "trash_disposal", "lab_bin", 0, tmp_path / "all", dataclasses.replace(tiny, video=False)
    )
    steps = generate_human_episode(
        "trash_disposal", "lab_bin", 0, tmp_path / "steps", dataclasses.replace(tiny, frames="steps", keep_frames=True)
    )
    try:
        with h5py.File(every.hdf5, "r") as a, h5py.File(steps.hdf5, "r") as b:
            for k in ("local_timestamps_ns", "body_pose", "right_hand_pose"):
                np.testing.assert_array_equal(a[k][()], b[k][()])
        t0 = int(np.loadtxt(steps.video.with_name(steps.video.name + ".timestamps.txt"), dtype=np.int64)[0])
        all_ts = frame_timestamps_ns(t0 - int(round(steps.record.frame_t[0] * 1e9)), every.record.frame_t)
        pick = human_step_frames(every.hdf5, all_ts)
        assert pick.min() >= 0
        used = np.unique(pick)
        assert steps.info["frames_simulated"] == len(every.record.frame_t)
        assert steps.info["frames_recorded"] == len(used) < 0.75 * len(every.record.frame_t)
        np.testing.assert_array_equal(steps.record.frame_t, every.record.frame_t[used])

        aligned = align_human_episode(steps.hdf5, video=steps.video)
        with open_video(steps.video) as v:
            assert len(v) == len(used)
            np.testing.assert_array_equal(v.timestamps_ns[aligned.frame_index], all_ts[pick])
            decoded = np.stack(list(v.frames(range(len(v)))))
        np.testing.assert_array_equal(decoded, steps.frame_cache)
        probe = [0, len(used) // 2, len(used) - 1]
        np.testing.assert_array_equal(every.render_frames(used[probe], hw=(54, 96))[0], decoded[probe])
        np.testing.assert_array_equal(steps.render_frames(probe)[0], decoded[probe])
        # a video of every frame labels the steps the same
        full = align_human_recording(read_human_hdf5(every.hdf5), load_align_config(), all_ts * 1e-9)
        np.testing.assert_array_equal(full.actions, aligned.actions)
        np.testing.assert_array_equal(full.flags, aligned.flags)
    finally:
        every.close()
        steps.close()
    assert not [p for p in (tmp_path / "steps").iterdir() if p.name.startswith(".")]  # no scratch left
    with pytest.raises(ValueError, match="'all' or 'steps'"):
        HumanEpisodeConfig(frames="some")


def test_held_out_styles_are_refused(tmp_path):
    cfg = default_config()
    for task in TASKS:
        for style in cfg.family(task).held_out:
            with pytest.raises(ValueError, match="held out"):
                check_style(task, style)
    style = cfg.family("pillow_placement").held_out[0]
    out = build_human_episode(HumanJob("pillow_placement", style, 0, tmp_path))
    assert not out.ok and "held out" in out.reason and out.aligned_path is None
    assert not any(tmp_path.rglob("*.hdf5"))


def test_the_view_alignment_drops_along_gravity_with_the_frames_pitch(trash):
    from egohumanoid.align.view import load_view_config

    cfg = load_view_config()
    inside = int(trash.info["marks"]["inside"] * SMALL.fps)
    pitch = np.degrees(trash.pitch_down_rad([0, inside]))
    assert abs(pitch[0] - cfg.camera.pitch_down_deg) < 0.5 and pitch[1] > cfg.camera.pitch_down_deg + 15
    T0, T1 = trash.target_transforms([0, inside], cfg)
    assert np.allclose(T0, cfg.target_transform(), atol=0.01)
    # the target camera's centre is straight below the human's, in the world, for both
    for T, i in ((T0, 0), (T1, inside)):
        drop = trash.cam_T[i][:3, 3] - (trash.cam_T[i] @ np.linalg.inv(T))[:3, 3]
        assert np.allclose(drop, [0, 0, cfg.target.drop_m], atol=1e-6)


def test_view_transfer_on_one_episode(trash, aligned):
    r = view_transfer(trash, aligned, n_frames=4)
    assert r["valid_share"] > 0.5
    assert r["psnr_aligned_db"] > r["psnr_unaligned_db"] + 2.0, r


def test_the_job_runs_in_a_fresh_process(tmp_path):
    """Picklable job and outcome, no state shared with the parent: a spawned worker answers it."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    style = default_config().family("trash_disposal").held_out[0]
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        out = pool.submit(build_human_episode, HumanJob("trash_disposal", style, 2, tmp_path)).result(timeout=300)
    assert out.kind == "human" and not out.ok and "held out" in out.reason
    bad = build_human_episode(HumanJob("trash_disposal", "lab_bin", 0, tmp_path, depth="lidar"))
    assert not bad.ok and "depth" in bad.reason


@pytest.mark.slow
def test_build_human_episode_end_to_end_and_its_labels_refreshed(tmp_path):
    """One human episode through `dataset build` (the default job: generate, write, read back, align actions
    and views, export); then labels made by an older aligner are re-derived from the raw recording when a
    build reuses the episode (nothing generated or view-aligned again) and the dataset is exported again."""
    import hashlib
    import json

    from egohumanoid import spec
    from egohumanoid.align.episode import AlignedEpisode
    from egohumanoid.dataset.build import BuildPlan, build
    from egohumanoid.dataset.human import HUMAN_LABELS_VERSION, refresh_human_labels
    from egohumanoid.dataset.jobs import load_outcome

    plan = BuildPlan(tasks=["pillow_placement"], robot_episodes=0, human_episodes=1, seed=1, out=tmp_path, plot=False)
    rep = build(plan)["pillow_placement"]
    assert rep.ok["human"] == 1 and not rep.errors, rep.as_dict()
    job = next((tmp_path / "pillow_placement" / "episodes" / "human").iterdir())
    out = load_outcome(job)
    assert out.ok, out.reason
    ep = AlignedEpisode.load(out.aligned_path)
    assert ep.source == "human" and len(ep) == out.frames
    assert ep.meta["style"] == out.style and ep.meta["family"] == "generalized" and ep.meta["instruction"]
    assert ep.meta["labels_version"] == HUMAN_LABELS_VERSION
    with open_video(out.video_path, recording_t0_ns=0) as v:
        assert len(v) == len(ep) and next(v.frames([0])).shape == (224, 224, 3)
    raw = job / "raw" / f"{out.aligned_path.stem}.hdf5"
    assert raw.exists()
    assert set(out.seconds_per_stage) == {
        "generate",
        "align_actions",
        "align_view",
        "generate_cpu",
        "align_actions_cpu",
        "align_view_cpu",
    }
    # the walk's gait gives no height command (the squat to the bed does)
    walking = np.any(ep.actions[:, spec.LOCOMOTION] != 0, axis=1)
    assert np.all(ep.actions[walking, spec.DELTA_HEIGHT] == 0) and np.any(ep.actions[:, spec.DELTA_HEIGHT] != 0)

    stale = AlignedEpisode.load(out.aligned_path)
    stale.actions[:, spec.DELTA_HEIGHT] = np.r_[
        0.0, np.diff(stale.base_poses[:, 2, 3])
    ]  # version 1's plain differences
    del stale.meta["labels_version"]
    stale.save(out.aligned_path)
    video_sha = hashlib.sha1(out.video_path.read_bytes()).hexdigest()
    rep = build(plan)["pillow_placement"]
    assert not rep.errors and rep.ok["human"] == 1, rep.as_dict()
    again = AlignedEpisode.load(out.aligned_path)
    np.testing.assert_array_equal(again.actions, ep.actions)
    assert again.meta["labels_version"] == HUMAN_LABELS_VERSION and again.meta["stages"] == ep.meta["stages"]
    assert again.meta["trial_seed"] == ep.meta["trial_seed"] and again.meta["height_m"] == ep.meta["height_m"]
    assert hashlib.sha1(out.video_path.read_bytes()).hexdigest() == video_sha  # the views are kept
    manifest = json.loads((tmp_path / "pillow_placement" / "human.export.json").read_text())
    assert manifest["sha1"] == [hashlib.sha1(out.aligned_path.read_bytes()).hexdigest()]
    # a stale episode whose recording is gone cannot be refreshed: it says what to do
    stale.save(out.aligned_path)
    raw.unlink()
    with pytest.raises(FileNotFoundError, match="build the episode again"):
        refresh_human_labels(out)


@pytest.mark.slow
@pytest.mark.integration
def test_action_transfer_on_one_episode(trash, aligned, tmp_path):
    carry = trash.trial["stage_times_s"]["approach"]
    r = action_transfer(aligned, trash.scene_path, tmp_path, carry)
    tol = TransferTolerances()
    assert r["replay_stage1"], r
    assert r["base_rms_m"] < tol.base_rms_m and r["base_final_m"] < tol.base_final_m, r
    assert r["yaw_rms_rad"] < tol.yaw_rms_rad and r["wrist_carry_rms_m"] < tol.wrist_carry_rms_m, r
    assert r["human_path_m"] > 1.0
    assert math.isfinite(r["wrist_rms_m"])


def test_transfer_report_picks_kept_dataset_episodes_spread_over_seeds(tmp_path):
    from egohumanoid.dataset.jobs import EpisodeOutcome
    from egohumanoid.demos.human_transfer import TransferTolerances, dataset_picks, within

    root = tmp_path / "pillow_placement" / "episodes" / "human"
    for seed in range(50000, 50010):
        d = root / f"bedroom_oak-{seed}"
        d.mkdir(parents=True)
        EpisodeOutcome(
            kind="human",
            task="pillow_placement",
            style="bedroom_oak",
            trial_seed=seed,
            ok=seed != 50004,
            aligned_path=d / "a.npz",
        ).save(d)
    (root / "torn").mkdir()  # an episode still running: no outcome yet
    picks = dataset_picks(tmp_path, "pillow_placement", 3)
    assert [p[1] for p in picks] == [50000, 50005, 50009]  # kept ones only, first, middle and last
    assert len(dataset_picks(tmp_path, "pillow_placement", 50)) == 9
    with pytest.raises(ValueError, match="no kept human episodes"):
        dataset_picks(tmp_path, "trash_disposal", 3)
    tol = TransferTolerances()
    ok = within({"base_rms_m": tol.base_rms_m, "base_final_m": 0.0, "yaw_rms_rad": 0.0, "wrist_carry_rms_m": 0.0})
    assert all(ok.values())
    assert not within(
        {"base_rms_m": 0.0, "base_final_m": 0.0, "yaw_rms_rad": 0.0, "wrist_carry_rms_m": tol.wrist_carry_rms_m + 1e-3}
    )["wrist_carry_rms"]
