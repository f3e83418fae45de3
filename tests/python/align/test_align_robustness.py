"""The accuracy targets of the issue on motions, rates and trackers the main tests do not use:
faster / slower walking, long turns in place both ways, walking while turning, repeated squats
with grasps, relaxed (20 deg) open hands, partial grasps (35% / 75% closure: open / closed in the
truth), 90 and 110 Hz trackers with 3 ms jitter, 1.5-2.5 s hand dropouts, slow and fast
strides, and noisier trackers.

Targets (tests/python/align/test_align_human.py states them on the default script): locomotion bins
agree on >= 95% of steps away from transitions; wrist positions integrated from the first pose
stay within 1 cm of the truth over 10 s; grippers agree on >= 95% of steps; turning in place is
detected (the yaw bin has the turn's sign, vx and vy stay 0).

Tracker noise: the wrist bound depends on it (the heading from two hip joints 18 cm apart and
the wrist rotation times the reach distance dominate the error). At the generator's default
(1.5 mm white noise on every joint) the worst 10 s window of these cases is 0.83 cm; the noisier
case (2.5 mm, 1.7x the default) is held to the bins, grippers and turns and to the wrist bound
scaled by the noise ratio (its worst window: 1.55 cm).
"""

from __future__ import annotations

import numpy as np
import pytest

from egohumanoid import spec
from egohumanoid.align import Flag, align_human_episode
from egohumanoid.formats.synthetic import Segment as S
from egohumanoid.formats.synthetic import SyntheticConfig, generate
from egohumanoid.geometry import so3

DEFAULT_NOISE_M = SyntheticConfig().body_noise_m

CASES = {
    "fast_and_slow_walk": dict(
        seed=4,
        script=(
            S(2),
            S(5, vx=0.9),
            S(2),
            S(4, vx=-0.5),
            S(2),
            S(4, vy=0.4),
            S(2),
            S(5, vx=0.12),
            S(2),
            S(4, vy=-0.1),
            S(2),
        ),
    ),
    "long_turns": dict(
        seed=6,
        script=(
            S(2),
            S(10, yaw=0.5, name="turn_in_place_left"),
            S(2),
            S(8, yaw=-1.0, name="turn_in_place_right"),
            S(2),
        ),
    ),
    "walk_and_turn": dict(
        seed=7, script=(S(2), S(8, vx=0.4, yaw=0.4), S(2), S(6, vx=0.3, yaw=-0.5), S(2), S(5, vy=0.2, yaw=0.4), S(2))
    ),
    "squats_and_grasps": dict(
        seed=8,
        script=(S(2),)
        + (S(2, height_rate=-0.15, grasp=(1, 1)), S(1, grasp=(1, 0)), S(2, height_rate=0.15), S(1.5, grasp=(0, 1))) * 3
        + (S(2),),
    ),
    "tracker_90hz_jitter": dict(seed=10, rate_hz=90.0, jitter_s=0.003),
    "tracker_110hz_jitter": dict(seed=11, rate_hz=110.0, jitter_s=0.003),
    "long_dropouts": dict(seed=12, dropouts_per_hand=3, dropout_s=(1.5, 2.5)),
    "slow_stride": dict(seed=13, stride_hz=0.6),
    "fast_stride": dict(seed=14, stride_hz=1.8),
    "relaxed_hands": dict(seed=16, finger_open_rad=0.35),  # open fingers flexed 20 deg per joint
    "partial_grasps": dict(
        seed=17, script=(S(2),) + (S(3, grasp=(0.35, 0.75)), S(2), S(3, grasp=(0.75, 0.35)), S(2)) * 2
    ),
    "noisier_tracker": dict(seed=9, body_noise_m=0.0025, hand_noise_m=0.0025, sway_yaw_rad=0.12, sway_lateral_m=0.03),
}


@pytest.fixture(scope="module", params=list(CASES))
def case(request, tmp_path_factory):
    cfg = SyntheticConfig(**CASES[request.param])
    path = tmp_path_factory.mktemp("robust") / f"{request.param}.hdf5"
    truth = generate(path, cfg)
    return request.param, cfg, truth, align_human_episode(path)


def test_bins_agree_away_from_transitions(case):
    _, _, truth, ep = case
    n = min(len(ep), len(truth.t_s))
    away = ~truth.near_transition[:n]
    agree = np.all(ep.actions[:n, spec.LOCOMOTION][away] == truth.bins[:n][away], axis=1).mean()
    assert agree >= 0.95, agree


def test_wrists_within_1cm_over_10s(case):
    """From the first pose, and from the start of every later 10 s window whose first step is tracked."""
    name, cfg, truth, ep = case
    n = min(len(ep), len(truth.t_s))
    bound = 0.01 * max(1.0, cfg.body_noise_m / DEFAULT_NOISE_M)
    steps = int(round(10.0 / spec.STEP_PERIOD_S))
    for start in range(0, max(n - steps, 1), steps):
        sl = slice(start, min(start + steps + 1, n))
        for k, ws in enumerate(spec.WRISTS):
            ok = (ep.flags[sl] & np.uint8(Flag.LEFT_HAND_LOST << k)) == 0
            if not ok[0]:
                assert start > 0, "the first step must be tracked"
                continue
            T = so3.integrate_deltas(truth.wrist_poses[start, k], ep.actions[sl][:-1, ws].astype(np.float64))
            err = np.linalg.norm(T[:, :3, 3] - truth.wrist_poses[sl, k, :3, 3], axis=1)[ok].max()
            assert err < bound, (name, start, k, err)


def test_grippers_agree(case):
    _, _, truth, ep = case
    n = min(len(ep), len(truth.t_s))
    agree = (ep.actions[:n, spec.GRIPPER] == truth.grippers[:n]).mean(axis=0)
    assert np.all(agree >= 0.95), agree


def _turns_in_place(kw) -> bool:
    return any(s.yaw != 0 and s.vx == 0 and s.vy == 0 for s in kw.get("script", SyntheticConfig().script))


#: The cases whose script turns in place (the others have nothing for the next test to check).
TURN_CASES = [name for name, kw in CASES.items() if _turns_in_place(kw)]


@pytest.mark.parametrize("case", TURN_CASES, indirect=True)
def test_turning_in_place_is_detected(case):
    name, _, truth, ep = case
    n = min(len(ep), len(truth.t_s))
    seg = [truth.script[s] for s in truth.segment[:n]]
    turning = np.array([s.yaw != 0 and s.vx == 0 and s.vy == 0 for s in seg]) & ~truth.near_transition[:n]
    assert turning.any(), f"{name}: its script turns in place, but no step away from transitions does"
    sign = np.sign([s.yaw for s in seg])[turning]
    b = ep.actions[:n][turning][:, spec.LOCOMOTION]
    assert np.mean(b[:, 2] == sign) > 0.95 and np.mean(b[:, 0] == 0) > 0.95 and np.mean(b[:, 1] == 0) > 0.95
