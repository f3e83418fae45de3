"""The clocks of a run [us]. In lock-step the simulator's clock replaces both (sim_clock_t)."""

from __future__ import annotations

import time


def wall_us() -> int:
    """CLOCK_REALTIME [us]: the controller's wall clock base (cpp/src/loop/clock.hpp) and the
    time stamp of every message in a run that is not lock-step."""
    return time.time_ns() // 1000


def monotonic_us() -> int:
    """CLOCK_MONOTONIC [us]: durations and pacing (and the sim's stamps with ``realtime.clock: monotonic``)."""
    return time.monotonic_ns() // 1000
