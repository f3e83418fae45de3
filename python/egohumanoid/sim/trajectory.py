"""The fake robot's base and wrist trajectory (what ``--trajectory`` writes), bounded in memory."""

from __future__ import annotations

import numpy as np

COLUMNS = (
    "t_s",
    "base_x",
    "base_y",
    "base_z",
    "yaw",
    "left_x",
    "left_y",
    "left_z",
    "right_x",
    "right_y",
    "right_z",
    "left_closure",
    "right_closure",
)
ROW_WIDTH = len(COLUMNS)
EVERY_N_STEPS = 10  # 50 Hz at the 500 Hz physics rate
#: The newest rows kept: one hour at 50 Hz (~22 MB); older rows are dropped and counted.
MAX_ROWS = 50 * 3600


class Trajectory:
    """Rows (t [s], base x y z [m], yaw [rad], left wrist xyz, right wrist xyz (base frame) [m], closures),
    the newest ``max_rows`` of them in a ring buffer."""

    def __init__(self, max_rows: int = MAX_ROWS, width: int = ROW_WIDTH):
        if max_rows < 1:
            raise ValueError(f"max_rows must be >= 1, got {max_rows}")
        self._buf = np.empty((0, width))
        self.max_rows, self.width = int(max_rows), width
        self.rows = 0  # rows ever added

    @property
    def dropped(self) -> int:
        return max(0, self.rows - self.max_rows)

    def add(self, row) -> None:
        row = np.asarray(row, dtype=float)
        if row.shape != (self.width,):
            raise ValueError(f"trajectory row must have {self.width} values, got shape {row.shape}")
        n = len(self._buf)
        if self.rows < self.max_rows and self.rows == n:  # grow geometrically up to the cap
            grown = np.empty((min(self.max_rows, max(64, 2 * n)), self.width))
            grown[:n] = self._buf
            self._buf = grown
        self._buf[self.rows % self.max_rows] = row
        self.rows += 1

    def array(self) -> np.ndarray:
        """(N, width), oldest first (N <= max_rows)."""
        if self.rows <= self.max_rows:
            return self._buf[: self.rows].copy()
        i = self.rows % self.max_rows
        return np.concatenate([self._buf[i:], self._buf[:i]])
