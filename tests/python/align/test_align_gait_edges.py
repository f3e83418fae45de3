"""Where walks start and stop: the aligner's weak spots on realistic gait (stride near 1 Hz, steps
near 2 Hz), each reproduced by a motion script:

- short stands (0.5-1.5 s) between walks must be labelled as stands (a zero-phase 0.5 Hz low-pass
  on the whole path bridged them and labelled walks 0.45 s before they started);
- a turn in place that turns into a walk must not show a lateral bin (the path was filtered in the
  world frame and projected on a separately filtered heading);
- a forward bin must not linger into a side step that follows a walk;
- body-tracking jitter of 3-8 mm per joint must keep the wrists within 1 cm rms (the base frame is
  low-passed above its true motion).

The truth's velocities ramp over 0.3 s centred on each segment boundary (SyntheticConfig.ramp_s), so
a label may start or end up to 0.15 s from a boundary; the bounds below allow 0.2 s.
"""

from __future__ import annotations

import numpy as np
import pytest

from egohumanoid import spec
from egohumanoid.align import Flag, align_human_episode
from egohumanoid.formats.synthetic import Segment as S
from egohumanoid.formats.synthetic import SyntheticConfig, generate
from egohumanoid.geometry import so3

EDGE_S = 0.2
VX, VY, YAW = (spec.LOCOMOTION.start + i for i in range(3))


def _episode(tmp_path, name, **kw):
    path = tmp_path / f"{name}.hdf5"
    truth = generate(path, SyntheticConfig(stride_hz=1.0, **kw))
    ep = align_human_episode(path)
    n = min(len(ep), len(truth.t_s))
    return ep.actions[:n], truth, n


def _segment_steps(truth, n, index):
    return np.flatnonzero(truth.segment[:n] == index)


@pytest.mark.parametrize("seed", [21, 22])
def test_short_stands_between_walks_are_stands(tmp_path, seed):
    script = (S(2), S(3, vx=0.35), S(0.5), S(3, vx=0.35), S(1.0), S(3, vx=0.35), S(1.5), S(3, vx=0.35), S(2))
    a, truth, n = _episode(tmp_path, "stands", seed=seed, script=script)
    edge = int(round(EDGE_S / spec.STEP_PERIOD_S))
    for i, seg in enumerate(script):
        idx = _segment_steps(truth, n, i)
        inner = idx[edge : len(idx) - edge] if seg.vx == 0 and 0 < i < len(script) - 1 else idx[edge:-edge]
        want = np.sign(seg.vx)
        assert np.all(a[inner, VX] == want), (i, seg.duration_s, a[idx, VX].tolist())
        assert np.all(a[inner, VY] == 0) and np.all(a[inner, YAW] == 0)
        if seg.vx:  # the walk's label starts and ends with it, within EDGE_S
            lab = idx[0] - edge + np.flatnonzero(a[idx[0] - edge : idx[-1] + edge + 1, VX] == 1)
            assert lab[0] >= idx[0] - edge and lab[-1] <= idx[-1] + edge, (i, lab[0] - idx[0], lab[-1] - idx[-1])


@pytest.mark.parametrize("seed", [40, 41, 42])
@pytest.mark.parametrize("yaw", [0.6, 1.0])
def test_a_turn_in_place_into_a_walk_shows_no_lateral_bin(tmp_path, seed, yaw):
    script = (S(2), S(3, yaw=yaw), S(3, vx=0.6), S(2), S(3, yaw=-yaw), S(3, vx=0.6), S(2))
    a, truth, n = _episode(tmp_path, "turn_walk", seed=seed, script=script)
    assert np.all(a[:, VY] == 0), np.flatnonzero(a[:, VY]) * spec.STEP_PERIOD_S
    for i, seg in enumerate(script):  # and the turn and the walk are there
        idx = _segment_steps(truth, n, i)[8:-8]
        if seg.yaw:
            assert np.all(a[idx, YAW] == np.sign(seg.yaw)) and np.all(a[idx, VX] == 0)
        if seg.vx:
            assert np.all(a[idx, VX] == 1)


@pytest.mark.parametrize("seed", [23, 24])
def test_a_forward_bin_ends_where_a_side_step_begins(tmp_path, seed):
    script = (S(2), S(3, vx=0.35), S(3, vy=0.22), S(2), S(3, vx=0.35), S(3, vy=-0.22), S(2))
    a, truth, n = _episode(tmp_path, "walk_side", seed=seed, script=script)
    edge = int(round(EDGE_S / spec.STEP_PERIOD_S))
    for i, seg in enumerate(script):
        if not seg.vy:
            continue
        idx = _segment_steps(truth, n, i)
        assert np.all(a[idx[edge:], VX] == 0), (i, a[idx, VX].tolist())
        assert np.all(a[idx[8:-8], VY] == np.sign(seg.vy))


def test_body_tracking_jitter_of_3_to_8_mm_keeps_the_wrists_within_1cm_rms(tmp_path):
    """rms over every 10 s window of the wrist positions integrated from the window's first pose."""
    for seed in (31, 32, 33):
        a, truth, n = _episode(tmp_path, f"jitter{seed}", seed=seed, body_noise_range_m=(0.003, 0.008))
        ep_flags = align_human_episode(tmp_path / f"jitter{seed}.hdf5").flags
        steps = int(round(10.0 / spec.STEP_PERIOD_S))
        sq = []
        for start in range(0, n - steps, steps):
            sl = slice(start, start + steps + 1)
            for k, ws in enumerate(spec.WRISTS):
                ok = (ep_flags[sl] & np.uint8(Flag.LEFT_HAND_LOST << k)) == 0
                if not ok[0]:
                    continue
                T = so3.integrate_deltas(truth.wrist_poses[start, k], a[sl][:-1, ws].astype(np.float64))
                sq.append(np.sum((T[:, :3, 3] - truth.wrist_poses[sl, k, :3, 3]) ** 2, axis=1)[ok])
        rms = float(np.sqrt(np.concatenate(sq).mean()))
        assert rms < 0.009, (seed, rms)
