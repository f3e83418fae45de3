"""openpi-style quantile normalisation of the continuous action dimensions.

``x_norm = (x - q01) / (q99 - q01) * 2 - 1`` (openpi's quantile norm; the stats are the ones
``egohumanoid export lerobot`` writes in norm_stats.json, or the same function over the union of
the training datasets). Unnormalised outputs are clipped to the range the training data held
(``min`` / ``max``), so a sampled delta never leaves what the demonstrations did: the
controller rejects a chunk with one delta beyond its per-step bounds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from egohumanoid import spec
from egohumanoid.formats.lerobot_core import norm_stats

#: The continuous dimensions (wrist deltas and delta height), in action order.
CONTINUOUS_DIMS: tuple[int, ...] = tuple(d for d in range(spec.ACTION_DIM) if d not in spec.DISCRETE_DIMS)


@dataclass(frozen=True)
class QuantileNorm:
    q01: np.ndarray  # (C,) continuous dims
    q99: np.ndarray
    lo: np.ndarray  # (C,) smallest / largest value in the training data
    hi: np.ndarray

    @classmethod
    def from_actions(cls, actions: np.ndarray) -> QuantileNorm:
        a = np.asarray(actions, dtype=np.float64)
        st = norm_stats(a)["norm_stats"]["actions"]
        c = list(CONTINUOUS_DIMS)
        return cls(np.asarray(st["q01"])[c], np.asarray(st["q99"])[c], a[:, c].min(0), a[:, c].max(0))

    def to_dict(self) -> dict:
        """openpi's norm_stats.json layout for the continuous dims, plus the data range."""
        return {
            "dims": list(CONTINUOUS_DIMS),
            "q01": self.q01.tolist(),
            "q99": self.q99.tolist(),
            "min": self.lo.tolist(),
            "max": self.hi.tolist(),
        }

    @classmethod
    def from_dict(cls, d: dict) -> QuantileNorm:
        if list(d.get("dims", [])) != list(CONTINUOUS_DIMS):
            raise ValueError(
                f"norm stats are for dims {d.get('dims')}, this build's continuous dims are "
                f"{list(CONTINUOUS_DIMS)} (config/action_space.yaml changed?)"
            )
        return cls(*(np.asarray(d[k], dtype=np.float64) for k in ("q01", "q99", "min", "max")))

    def normalize(self, x: np.ndarray) -> np.ndarray:
        return ((x - self.q01) / (self.q99 - self.q01) * 2.0 - 1.0).astype(np.float32)

    def unnormalize(self, x: np.ndarray) -> np.ndarray:
        y = (np.asarray(x, dtype=np.float64) + 1.0) / 2.0 * (self.q99 - self.q01) + self.q01
        return np.clip(y, self.lo, self.hi)
