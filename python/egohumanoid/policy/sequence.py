"""A policy that plays a fixed (T, 18) action sequence at 20 Hz, as chunks from the current step.

The first observation fixes the episode start t0; an observation at t gets the chunk
``actions[i : i + 50]`` with ``i = round((t - t0) / step)``. Past the end of the sequence the chunk
holds still: zero deltas and locomotion bins, the last gripper state.
"""

from __future__ import annotations

import numpy as np

from egohumanoid import spec
from egohumanoid.policy.base import Observation


def hold_row(last: np.ndarray | None) -> np.ndarray:
    row = np.zeros(spec.ACTION_DIM, dtype=np.float32)
    if last is not None:
        row[spec.GRIPPER] = last[spec.GRIPPER]
    return row


class SequencePolicy:
    """Plays ``actions`` (T, 18) from the first observation's time on."""

    uses_image = False  # a fixed sequence: the image is never read (policy/base.py)

    def __init__(self, actions: np.ndarray, name: str, rate_hz: float = spec.RATE_HZ):
        self.actions = spec.validate_actions(actions)
        self.name = name
        self.step_us = 1e6 / rate_hz
        self.t0_us: int | None = None

    def reset(self) -> None:
        self.t0_us = None

    def index(self, timestamp_us: int) -> int:
        if self.t0_us is None:
            self.t0_us = int(timestamp_us)
        return max(0, int(round((timestamp_us - self.t0_us) / self.step_us)))

    def infer(self, observation: Observation) -> np.ndarray:
        i = self.index(observation.timestamp_us)
        n = spec.CHUNK_LENGTH
        chunk = self.actions[i : i + n]
        if len(chunk) < n:
            last = self.actions[-1] if len(self.actions) else None
            pad = np.repeat(hold_row(last)[None], n - len(chunk), axis=0)
            chunk = np.concatenate([chunk, pad]) if len(chunk) else pad
        return np.ascontiguousarray(chunk, dtype=np.float32)

    @property
    def duration_s(self) -> float:
        return len(self.actions) * self.step_us / 1e6
