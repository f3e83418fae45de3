"""Co-training batches with an exact robot:human ratio.

Every batch of ``batch_size`` holds exactly ``batch_size * r / (r + h)`` robot samples and the
rest human samples (``ratio = (r, h)``; ``(1, 0)`` robot-only, ``(0, 1)`` human-only). Each source
is shuffled and cycled on its own: its samples are drawn in a random permutation, and when all of
them were drawn once (one epoch of that source) a new permutation starts. The permutation of
epoch ``e`` of source ``s`` depends only on ``(seed, s, e)``, so batch ``k`` is a pure function of
``(seed, k)``: resuming at step k needs no sampler state, and the processes of a distributed run
each take their slice of the same global batch.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np

SOURCES = ("robot", "human")


def split_counts(batch_size: int, ratio: tuple[int, int]) -> tuple[int, int]:
    """(robot, human) samples per batch; ValueError unless the ratio divides the batch exactly."""
    r, h = (int(x) for x in ratio)
    if r < 0 or h < 0 or r + h == 0:
        raise ValueError(f"ratio {ratio}: two non-negative integers robot:human, not both 0 (e.g. 1:1, 2:1, 1:0)")
    n_r = Fraction(batch_size * r, r + h)
    if n_r.denominator != 1:
        ok = [b for b in range(max(1, batch_size - 8), batch_size + 9) if (b * r) % (r + h) == 0]
        raise ValueError(
            f"batch_size {batch_size} cannot be split exactly {r}:{h} (robot:human); "
            f"use a multiple of {(r + h) // np.gcd(r + h, r) if r else 1}, e.g. {ok[:3]}"
        )
    return int(n_r), batch_size - int(n_r)


@dataclass(frozen=True)
class RatioSampler:
    """Indices into each source's sample list, ``batch(step) -> (robot_idx, human_idx)``."""

    n_robot: int
    n_human: int
    batch_size: int
    ratio: tuple[int, int] = (1, 1)
    seed: int = 0

    def __post_init__(self):
        nr, nh = split_counts(self.batch_size, self.ratio)
        if nr and not self.n_robot:
            raise ValueError(f"ratio {self.ratio} asks for robot samples but there are no robot frames in the data")
        if nh and not self.n_human:
            raise ValueError(f"ratio {self.ratio} asks for human samples but there are no human frames in the data")

    @property
    def per_batch(self) -> tuple[int, int]:
        return split_counts(self.batch_size, self.ratio)

    def _perm(self, source: int, epoch: int, n: int) -> np.ndarray:
        return np.random.default_rng([self.seed, source, epoch]).permutation(n)

    def _draw(self, source: int, n: int, k: int, step: int) -> np.ndarray:
        if k == 0:
            return np.zeros(0, dtype=np.int64)
        pos = np.arange(step * k, (step + 1) * k)  # positions in the source's endless stream
        epochs, within = pos // n, pos % n
        out = np.empty(k, dtype=np.int64)
        for e in np.unique(epochs):
            sel = epochs == e
            out[sel] = self._perm(source, int(e), n)[within[sel]]
        return out

    def batch(self, step: int) -> tuple[np.ndarray, np.ndarray]:
        nr, nh = self.per_batch
        return self._draw(0, self.n_robot, nr, step), self._draw(1, self.n_human, nh, step)

    def epoch_of(self, source: str, step: int) -> float:
        """How many epochs of ``source`` the first ``step`` batches covered."""
        nr, nh = self.per_batch
        k, n = (nr, self.n_robot) if source == "robot" else (nh, self.n_human)
        return step * k / n if n else 0.0
