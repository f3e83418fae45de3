"""The stand/squat primitive of human episodes (align/locomotion.py ``height_commands``).

A walking human's pelvis bobs 1-2.5 cm at the step frequency (near 2 Hz). As plain step differences
of the pelvis height (the appendix's delta_height) that is a +-4 mm height command on every step of
every walk: the default-size human datasets had a non-zero delta height on 96 % of their steps, the
robot's on 1.5 %, and a policy co-trained on them learns to bob its base. The paper's main text
derives a stand/squat primitive by thresholding the height changes: here a walk gives none, a squat
keeps its timing and depth, on the gait and tracking noise the human episodes are recorded with.
"""

from __future__ import annotations

import numpy as np
import pytest
from human_gait import record, timeline

from egohumanoid import spec
from egohumanoid.align import align_human_episode, load_align_config
from egohumanoid.align.locomotion import height_commands

DH = spec.DELTA_HEIGHT
PLAIN = load_align_config(overrides={"locomotion": {"height_lowpass_hz": 0.0}})


def _plan(kind: str, squat_m: float, squat_s: float):
    tl = timeline().hold(0.8)
    if kind == "walk, squat, walk":  # walk 1.5 m, stand, squat and stand up again, walk on 1.5 m
        tl.walk_to((1.5, 0.0), 0.25).hold(0.5).move(squat_s, squat=squat_m).hold(1.5).move(squat_s, squat=0.0)
        return tl.hold(0.5).walk_to((3.0, 0.0), 0.25).hold(1.0)
    # squat where it stands, and walk off the moment it is up (the bob starts as the stand-up ends)
    return tl.move(squat_s, squat=squat_m).hold(1.0).move(squat_s, squat=0.0).walk_to((1.5, 0.0), 0.25).hold(1.0)


@pytest.mark.parametrize("kind", ["walk, squat, walk", "squat, walk off"])
@pytest.mark.parametrize("squat_m, squat_s, seed", [(0.25, 1.5, 1), (0.08, 2.5, 2), (0.3, 1.2, 3)])
def test_a_walk_gives_no_height_command_and_a_squat_keeps_its_depth(tmp_path, kind, squat_m, squat_s, seed):
    motion = record(tmp_path / "squat.hdf5", _plan(kind, squat_m, squat_s), seed)
    ep = align_human_episode(tmp_path / "squat.hdf5")
    t = ep.timestamps_s - ep.timestamps_s[0]
    pel, _ = motion.base(t)
    dz = ep.actions[:, DH]
    walking = np.any(ep.actions[:, spec.LOCOMOTION] != 0, axis=1)
    assert walking.sum() > 40, "the plan walks"
    truth = pel[:, 2] - pel[0, 2]
    up = np.flatnonzero(np.abs(np.gradient(truth)) > 1e-4).max()  # the stand-up's last step
    assert np.all(dz[walking & (np.arange(len(dz)) > up + 10)] == 0.0), "height commands while walking"
    if kind == "walk, squat, walk":
        assert np.all(dz[walking] == 0.0), f"height commands while walking: {np.flatnonzero(dz[walking])}"
    # the commanded height follows the human's sway-free pelvis height (its squat) within 1 cm; step k's
    # action is the change to step k + 1 (forward, as the wrist deltas), so the height at k sums those before it
    height = np.concatenate([[0.0], np.cumsum(dz)[:-1]])
    assert np.max(np.abs(height - truth)) < 0.01, np.max(np.abs(height - truth))
    assert abs(height.min() + squat_m) < 0.01, (height.min(), squat_m)
    assert abs(height[-1]) < 0.006, height[-1]
    # the commands sit where the pelvis moves (the squat's start and end to 0.5 s)
    moving = np.flatnonzero(dz)
    squat_t = t[np.flatnonzero(np.abs(np.gradient(truth)) > 1e-4)]
    assert squat_t.min() - 0.5 < t[moving].min() and t[moving].max() < squat_t.max() + 0.5
    # the appendix's plain differences: the gait's bob on every walking step
    plain = align_human_episode(tmp_path / "squat.hdf5", config=PLAIN).actions[:, DH]
    assert np.mean(plain[walking] != 0) > 0.9 and np.std(plain[walking]) > 0.002, np.std(plain[walking])


def test_height_commands_are_the_height_changes_where_the_height_moves():
    """On a clean ramp with a 2 Hz bob on both sides: 0 outside the ramp, the ramp's own steps inside."""
    rate, step = 100.0, 5
    t = np.arange(0, 8.0, 1 / rate)
    ramp = np.clip((t - 3.0) / 1.5, 0, 1) * -0.2  # 0.2 m down over 1.5 s
    z = 0.9 + ramp + 0.012 * np.cos(2 * np.pi * 2.0 * t) * ((t < 2.5) | (t > 5.0))
    steps = np.arange(0, len(t), step)
    cfg = load_align_config().locomotion
    d = height_commands(z, rate, steps, cfg)
    assert d[-1] == 0.0 and len(d) == len(steps)
    middle = (t[steps] > 3.3) & (t[steps] < 4.2)
    np.testing.assert_allclose(d[middle], -0.2 / 1.5 * step / rate, atol=3e-4)
    assert np.all(d[(t[steps] < 2.5) | (t[steps] > 5.0)] == 0.0)
    assert abs(np.sum(d) + 0.2) < 0.005
    off = load_align_config(overrides={"locomotion": {"height_lowpass_hz": 0.0}}).locomotion
    np.testing.assert_allclose(height_commands(z, rate, steps, off), np.r_[np.diff(z[steps]), 0.0])
