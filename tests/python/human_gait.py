"""Record a human motion plan the way the human episodes are (demos/human_motion.py's gait: steps near
2 Hz with pelvis bob, lateral and heading sway; 3-8 mm body-tracking jitter; 100 Hz with jitter of the
sample times), without a scene: the body and its trackers only. Shared by the aligner's gait tests."""

from __future__ import annotations

import math

import numpy as np

from egohumanoid.demos.human_body import BodyShape, skeleton
from egohumanoid.demos.human_motion import CHANNELS, GaitConfig, Motion, Timeline
from egohumanoid.demos.human_record import TrackerNoise, sample_times, write_episode_hdf5


def record(path, tl: Timeline, seed: int) -> Motion:
    """Record a plan's timeline as the human episodes do (no scene: the body and its trackers only)."""
    rng = np.random.default_rng(seed)
    shape = BodyShape(float(rng.uniform(1.6, 1.8)))
    motion = tl.build(GaitConfig(), shape, rng)
    noise = TrackerNoise(dropouts_per_hand=(0, 0))
    t = sample_times(motion.duration_s, noise, rng)
    post = motion.posture(t)
    body, hands = skeleton(shape, post)
    write_episode_hdf5(path, t, 1_700_000_000_000_000_000, body, hands, post.heading, post.ee_world, noise, rng)
    return motion


def timeline(start_yaw: float = 0.0) -> Timeline:
    """A plan that starts at the origin, standing, hands in front at waist height."""
    start = {c: 0.0 for c in CHANNELS}
    start.update(yaw=start_yaw, lx=0.3, ly=0.2, lz=0.1, rx=0.3, ry=-0.2, rz=0.1, lrx=-math.pi / 2, rrx=math.pi / 2)
    return Timeline(start)
