"""Bounded running statistics for processes that run for hours (timings, latencies).

Count, mean and max are exact over every sample; the percentiles are over the newest ``window``
samples (a ring buffer), so memory stays fixed however long the process runs.
"""

from __future__ import annotations

import numpy as np


class RunningStats:
    """``add(x)`` per sample; ``summary()`` -> {n, mean, p50, p99, max} (empty dict before the first)."""

    DEFAULT_WINDOW = 10_000

    def __init__(self, window: int = DEFAULT_WINDOW):
        if window < 1:
            raise ValueError(f"window must be >= 1 sample, got {window}")
        self._ring = np.empty(int(window))
        self.n = 0
        self._sum = 0.0
        self.max = float("-inf")

    @property
    def window(self) -> int:
        return len(self._ring)

    def add(self, x: float) -> None:
        x = float(x)
        self._ring[self.n % len(self._ring)] = x
        self.n += 1
        self._sum += x
        if x > self.max:
            self.max = x

    def recent(self) -> np.ndarray:
        """The newest min(n, window) samples, oldest first (a copy)."""
        w = len(self._ring)
        if self.n <= w:
            return self._ring[: self.n].copy()
        i = self.n % w
        return np.concatenate([self._ring[i:], self._ring[:i]])

    def __len__(self) -> int:
        return self.n

    def summary(self) -> dict:
        if self.n == 0:
            return {}
        r = self._ring[: min(self.n, len(self._ring))]
        return {
            "n": self.n,
            "mean": self._sum / self.n,
            "p50": float(np.percentile(r, 50)),
            "p99": float(np.percentile(r, 99)),
            "max": self.max,
        }
