"""Pacing a loop to the wall clock with absolute deadlines (real-time mode of the fake robot)."""

from __future__ import annotations

import time
from collections.abc import Callable


class Pacer:
    """``wait()`` once per period sleeps until the next absolute deadline. A lag over ``resync_s``
    re-syncs the deadlines to now (instead of running fast to catch up) and is counted in ``resyncs``.
    The clock and the sleep are injectable (tests drive them)."""

    def __init__(
        self,
        period_s: float,
        resync_s: float = 0.05,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ):
        if period_s <= 0:
            raise ValueError(f"period_s must be > 0, got {period_s}")
        self.period_s, self.resync_s, self.clock, self.sleep = period_s, resync_s, clock, sleep
        self.resyncs = 0
        self.deadline = clock()

    def start(self) -> None:
        self.deadline = self.clock()

    def wait(self) -> None:
        self.deadline += self.period_s
        now = self.clock()
        if now < self.deadline:
            self.sleep(self.deadline - now)
        elif now - self.deadline > self.resync_s:
            self.resyncs += 1
            self.deadline = now
