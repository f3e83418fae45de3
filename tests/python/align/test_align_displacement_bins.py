"""Locomotion bins that reproduce the human's path (align/loco_bins.py), on realistic gait.

The human episodes' plans side-step onto a stop's line, then walk straight in; replayed on the robot,
the aligned bins ended 0.24-0.28 m off: a 0.5 Hz low-pass spread a 0.2-0.3 m side step and the stand
after it over 2.3 s of lateral bins, each executed at 0.2 m/s (0.45 m). And turns in place shorter
than ~1.5 s (the final turn onto a stop's heading) got no yaw bin at all. Here the same motions are
recorded the way the human episodes are (demos/human_motion.py's gait: 1.9 Hz steps, lateral and
heading sway; 3-8 mm body-tracking jitter; 100 Hz with jitter of the sample times) and by the
synthetic generator, and the bins, integrated at the robot's bin speeds, must follow the human's
path.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from human_gait import record as _record
from human_gait import timeline as _timeline

from egohumanoid import spec
from egohumanoid.align import align_human_episode, load_align_config
from egohumanoid.align.loco_bins import integrate_bins, match_displacement, signed_runs, step_sizes
from egohumanoid.formats.synthetic import Segment as S
from egohumanoid.formats.synthetic import SyntheticConfig, generate

VX, VY, YAW = (spec.LOCOMOTION.start + i for i in range(3))
V = spec.LocomotionVelocity()
DT = spec.STEP_PERIOD_S
THRESHOLD = load_align_config(overrides={"locomotion": {"discretisation": "threshold"}})


def _path_errors(ep, truth_xy, truth_yaw):
    """Bins integrated at the robot's speeds from the human's start vs the human's sway-free path."""
    n = min(len(ep), len(truth_xy))
    path = integrate_bins(ep.actions[:n, spec.LOCOMOTION], V, DT, (*truth_xy[0], truth_yaw[0]))[:n]
    err = np.linalg.norm(path[:, :2] - truth_xy[:n], axis=1)
    return float(err[-1]), float(np.sqrt(np.mean(err**2))), path


@pytest.mark.parametrize("side_m, seed", [(0.2, 1), (0.3, 2), (-0.4, 3), (-0.25, 4)])
def test_a_side_step_then_a_walk_ends_where_the_human_ends(tmp_path, side_m, seed):
    """The plans' approach: side-step onto the line at 0.9x the pace, stand 0.4 s, walk 1.5 m."""
    yaw0 = -0.3
    c, s = math.cos(yaw0), math.sin(yaw0)
    tl = _timeline(yaw0).hold(0.8)
    tl.walk_to((-s * side_m, c * side_m), 0.18).hold(0.4)
    tl.walk_to((-s * side_m + 1.5 * c, c * side_m + 1.5 * s), 0.2).hold(1.5)
    motion = _record(tmp_path / "side.hdf5", tl, seed)
    for cfg, name in ((None, "displacement"), (THRESHOLD, "threshold")):
        ep = align_human_episode(tmp_path / "side.hdf5", config=cfg)
        pel, yaw = motion.base(ep.timestamps_s - ep.timestamps_s[0])
        end, rms, _ = _path_errors(ep, pel[:, :2], yaw)
        lateral = float(np.sum(ep.actions[:, VY]) * V.vy_m_s * DT)
        if name == "threshold":  # the paper's rule: the side step's bins are much too long
            assert abs(lateral) > abs(side_m) + 0.08, lateral
            continue
        assert abs(lateral - side_m) < 0.03, (lateral, side_m)
        assert end < 0.04 and rms < 0.04, (end, rms)
        assert np.all(ep.actions[:, YAW] == 0)


@pytest.mark.parametrize("turn_rad, seed", [(0.25, 7), (-0.25, 8), (0.12, 7), (-0.12, 8), (0.5, 7)])
def test_a_small_turn_in_place_gets_its_yaw_bins(tmp_path, turn_rad, seed):
    """A turn onto a stop's heading: 0.12-0.5 rad at 0.3 rad/s (0.7-2 s), after a walk, before a stand."""
    tl = _timeline(0.0).hold(0.8).walk_to((1.0, 0.0), 0.2).hold(0.3).turn_to(turn_rad, 0.3).hold(2.0)
    motion = _record(tmp_path / "turn.hdf5", tl, seed)
    ep = align_human_episode(tmp_path / "turn.hdf5")
    yaw_bins = ep.actions[:, YAW]
    turned = float(np.sum(yaw_bins) * V.yaw_rad_s * DT)
    assert abs(turned - turn_rad) < 0.03, (turned, turn_rad, signed_runs(yaw_bins))
    assert len(signed_runs(yaw_bins)) == 1
    walk_end = int(np.flatnonzero(ep.actions[:, VX])[-1])
    assert np.flatnonzero(yaw_bins)[0] > walk_end - 2  # the turn follows the walk, not inside it
    pel, yaw = motion.base(ep.timestamps_s - ep.timestamps_s[0])
    end, rms, path = _path_errors(ep, pel[:, :2], yaw)
    assert end < 0.03 and abs(path[-1, 2] - yaw[len(path) - 1]) < 0.03, (end, path[-1, 2], yaw[-1])
    old = align_human_episode(tmp_path / "turn.hdf5", config=THRESHOLD)
    if abs(turn_rad) < 0.15:  # the paper's rule: no yaw bin for a turn this short (0.25 rad: some seeds)
        assert np.all(old.actions[:, YAW] == 0)


@pytest.mark.parametrize("seed", [51, 52])
def test_synthetic_side_step_walk_and_turn_follow_the_path(tmp_path, seed):
    """The synthetic generator's gait (1 Hz strides, 2 cm lateral and 0.08 rad heading sway, 0.3 s ramps)
    on the same approach, ending with a 0.27 rad turn in place."""
    script = (S(2), S(1.6, vy=0.18), S(0.4), S(7, vx=0.2), S(0.4), S(0.9, yaw=-0.3), S(2))
    truth = generate(
        tmp_path / "syn.hdf5",
        SyntheticConfig(seed=seed, stride_hz=1.0, script=script, body_noise_range_m=(0.003, 0.008)),
    )
    ep = align_human_episode(tmp_path / "syn.hdf5")
    T = truth.base_poses
    xy, yaw = T[:, :2, 3], np.arctan2(T[:, 1, 0], T[:, 0, 0])
    # the truth's pelvis sways; compare the paths with the sway averaged out over a stride
    k = 20
    xs = np.stack(
        [np.convolve(np.pad(xy[:, i], k // 2, mode="edge"), np.ones(k + 1) / (k + 1), "valid") for i in range(2)],
        axis=1,
    )
    end, rms, _ = _path_errors(ep, xs, np.convolve(np.pad(yaw, k // 2, mode="edge"), np.ones(k + 1) / (k + 1), "valid"))
    assert end < 0.05 and rms < 0.05, (end, rms)
    turned = float(np.sum(ep.actions[:, YAW]) * V.yaw_rad_s * DT)
    assert abs(turned + 0.27) < 0.04, turned  # 0.9 s at 0.3 rad/s with 0.3 s ramps


def test_match_displacement_shortens_keeps_and_stretches_runs():
    sizes = step_sizes(V, DT)  # vx: 0.01 m per forward step, 0.005 backward
    T = 80
    bins = np.zeros((T, 3), np.float32)
    pace = np.zeros((T, 3))
    bins[10:40, 0] = 1  # thresholded: 30 steps; the human walked 0.2 m (20 bin steps)
    pace[12:38, 0] = 0.2 / 26  # in 26 steps: 0.154 m/s, 0.77 of the bin's speed
    bins[42:60, 0] = -1  # backward right after: 0.05 m at the 0.1 m/s bin = 10 steps
    pace[44:58, 0] = -0.05 / 14
    out = match_displacement(bins, pace, sizes, 10, 1.0, 0.9)  # on while at 0.9 of the bin's pace: never
    runs = signed_runs(out[:, 0])
    assert runs == [(15, 35, 1), (46, 56, -1)]  # the displacements' steps, at their centroids
    # at 0.5 of the bin's pace or faster the bin stays on while the human moves (and the robot goes further)
    assert signed_runs(match_displacement(bins, pace, sizes, 10, 1.0, 0.5)[:, 0])[0] == (12, 38, 1)
    # a human faster than the bins: the run keeps its length (max_stretch 1) or stretches up to max_stretch
    fast = np.zeros((T, 3))
    fast[10:40, 0] = 0.02
    fwd = np.zeros((T, 3))
    fwd[10:40, 0] = 1
    assert signed_runs(match_displacement(fwd, fast, sizes, 10, 1.0, 0.5)[:, 0]) == [(10, 40, 1)]
    assert signed_runs(match_displacement(fwd, fast, sizes, 10, 1.2, 0.5)[:, 0]) == [(7, 43, 1)]
    # a neighbour on the same axis is never overlapped; displacement against the run's sign removes it
    crowd = bins.copy()
    crowd[40:42, 0] = 1
    crowd[44:50, 0] = 1
    assert np.all(np.diff(np.flatnonzero(match_displacement(crowd, fast, sizes, 10, 1.5, 0.5)[:, 0])) >= 1)
    assert not match_displacement(bins, -pace, sizes, 10, 1.0, 0.5)[:, 0].any()


def test_integrate_bins_follows_the_bin_speeds():
    bins = np.zeros((40, 3))
    bins[:20, 0] = 1
    bins[20:, 1] = -1
    path = integrate_bins(bins, V, DT, (1.0, 2.0, math.pi / 2))
    assert path[20] == pytest.approx([1.0, 2.0 + 20 * DT * V.vx_forward_m_s, math.pi / 2])
    assert path[-1] == pytest.approx([1.0 + 20 * DT * V.vy_m_s, path[20, 1], math.pi / 2])
    spin = integrate_bins(np.tile([0, 0, 1.0], (10, 1)), V, DT)
    assert spin[-1, 2] == pytest.approx(10 * DT * V.yaw_rad_s) and np.allclose(spin[:, :2], 0)


def test_the_discretisation_is_checked():
    with pytest.raises(ValueError, match="discretisation"):
        load_align_config(overrides={"locomotion": {"discretisation": "nearest"}})
    with pytest.raises(ValueError, match="max_stretch"):
        load_align_config(overrides={"locomotion": {"max_stretch": 0.5}})


@pytest.mark.parametrize("task, seed", [("pillow_placement", 0), ("pillow_placement", 1), ("trash_disposal", 1)])
def test_the_plans_side_steps_end_on_the_stops_line(tmp_path, task, seed):
    """The human episodes that side-step onto the stop's line first (the transfer check's 0.24-0.28 m):
    the bins, integrated at the robot's speeds from the start, end on the human's line (lateral error
    at the stop < 5 cm) and within 0.2 m of it (the rest: the human walks up to 15% faster than the
    bins, which the labels follow in time, not in distance)."""
    from egohumanoid.demos.human_episode import HumanEpisodeConfig, generate_human_episode
    from egohumanoid.demos.human_transfer import true_base
    from egohumanoid.tasks.config import default_config

    fam = default_config().family(task)
    style = ((fam.lab,) + fam.styles("generalized"))[seed]
    ep = generate_human_episode(task, style, seed, tmp_path, HumanEpisodeConfig(video=False))
    try:
        truth = true_base(ep, align_human_episode(ep.hdf5))
    finally:
        ep.close()
    assert ep.ok, ep.reason
    for cfg in (None, THRESHOLD):
        al = align_human_episode(ep.hdf5, config=cfg)
        path = integrate_bins(al.actions[:, spec.LOCOMOTION], V, DT, tuple(truth[0]))[: len(truth)]
        stop = int(np.flatnonzero(al.actions[:, VX])[-1]) + 1  # where the walk in ends
        d = path[stop, :2] - truth[stop, :2]
        lateral = abs(-math.sin(truth[stop, 2]) * d[0] + math.cos(truth[stop, 2]) * d[1])
        end = float(np.linalg.norm(path[-1, :2] - truth[-1, :2]))
        if cfg is None:
            assert lateral < 0.05 and end < 0.2, (lateral, end)
        else:  # the paper's rule: 0.15-0.3 m off the line
            assert lateral > 0.12, lateral


@pytest.mark.slow
@pytest.mark.integration
def test_a_side_stepping_episode_replayed_on_the_robot_ends_where_the_human_ended(tmp_path):
    """The transfer check on an episode that side-steps 0.2 m onto the bin's line (trash, garden_green,
    trial seed 1): the aligned actions replayed open loop on the robot (controller + fake G1 in
    lock-step) keep the base path within the tolerances (the paper's rule: 0.27 m rms, 0.28 m at the end)."""
    from egohumanoid.demos.human_episode import HumanEpisodeConfig, generate_human_episode
    from egohumanoid.demos.human_transfer import TransferTolerances, action_transfer, true_base

    ep = generate_human_episode("trash_disposal", "garden_green", 1, tmp_path / "ep", HumanEpisodeConfig(video=False))
    try:
        aligned = align_human_episode(ep.hdf5)
        r = action_transfer(aligned, ep.scene_path, tmp_path / "replay", None, true_base(ep, aligned))
    finally:
        ep.close()
    tol = TransferTolerances()
    assert r["replay_stage1"], r
    assert r["base_rms_m"] < tol.base_rms_m and r["base_final_m"] < tol.base_final_m, r
    assert r["yaw_rms_rad"] < tol.yaw_rms_rad, r
    s = r["sources"]
    assert s["bins_final_m"] < 0.08 and s["replay_vs_bins_final_m"] < 0.05, s
