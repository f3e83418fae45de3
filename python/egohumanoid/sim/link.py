"""The fake robot's LCM link: its channels (with the run's suffix), subscriptions, and the encoding
of what it publishes (robot state, camera frames, the lock-step clock). No validation, no timing.

Other inputs that have no file descriptor to wait on (the DDS face's readers, robot/dds/face.py) are
added with :meth:`SimLink.add_source`; :meth:`SimLink.drain` then polls them with LCM."""

from __future__ import annotations

import select
import time
from collections.abc import Callable

import numpy as np

from egohumanoid.transport.channels import Channels, connect, message_type
from egohumanoid.transport.messages import image_message, state_message

#: How often a wait in :meth:`SimLink.drain` polls the added sources [s].
SOURCE_POLL_S = 0.001


class SimLink:
    """One LCM instance on ``url``; single-threaded (handlers run inside :meth:`drain`)."""

    def __init__(self, url: str, suffix: str):
        try:
            self.T_clock = message_type("sim_clock")
        except ImportError as e:
            raise SystemExit(str(e)) from e
        self.ch = Channels(suffix)
        self.lc = connect(url)
        self._state_msg = None
        self._sources: list[Callable[[], bool]] = []

    def add_source(self, poll: Callable[[], bool]) -> None:
        """Drain ``poll`` with LCM: it handles what is pending there and says whether it handled
        anything. With a source, a wait in :meth:`drain` checks it every :data:`SOURCE_POLL_S`."""
        self._sources.append(poll)

    def subscribe(self, key: str, handler: Callable[[str, bytes], None]) -> None:
        self.lc.subscribe(self.ch[key], handler)

    def drain(self, timeout_s: float = 0.0) -> bool:
        """Handle pending LCM messages (and sources); wait up to timeout_s for the first. True if any handled."""
        if self._sources:
            return self._drain_with_sources(timeout_s)
        got = False
        fd = self.lc.fileno()
        t = timeout_s
        while True:
            r, _, _ = select.select([fd], [], [], t)
            if not r:
                return got
            self.lc.handle()
            got = True
            t = 0.0

    def _drain_with_sources(self, timeout_s: float) -> bool:
        got = False
        fd = self.lc.fileno()
        t_end = time.monotonic() + timeout_s
        while True:
            wait = 0.0 if got else min(SOURCE_POLL_S, max(0.0, t_end - time.monotonic()))
            r, _, _ = select.select([fd], [], [], wait)
            if r:
                self.lc.handle()
                got = True
                continue
            if any([poll() for poll in self._sources]):
                got = True
                continue
            if got or time.monotonic() >= t_end:
                return got

    def publish(self, channel: str, raw: bytes) -> None:
        self.lc.publish(channel, raw)

    def publish_state(self, ts: int, seq: int, s: dict) -> None:
        """``s``: FakeRobot.state() (q, dq, tau, hand_q, hand_dq, base pose and velocities)."""
        self._state_msg = state_message(
            ts,
            s["q"],
            s["hand_q"],
            s["base_pos"],
            s["base_quat"],
            seq=seq,
            dq=s["dq"],
            tau=s["tau"],
            hand_dq=s["hand_dq"],
            base_lin_vel=s["base_lin_vel"],
            base_ang_vel=s["base_ang_vel"],
            out=self._state_msg,
        )
        self.lc.publish(self.ch.robot_state, self._state_msg.encode())

    def encode_frames(
        self, ts: int, seq: int, camera, rgb: np.ndarray, depth: np.ndarray | None
    ) -> list[tuple[str, bytes]]:
        """The camera messages of one capture (rgb8, and depth32f when rendered), ready to publish."""
        out = []
        for ch, img, enc in ((self.ch.camera_rgb, rgb, "rgb8"), (self.ch.camera_depth, depth, "depth32f")):
            if img is None:
                continue
            m = image_message(ts, seq, img, enc, camera.fx, camera.fy, camera.cx, camera.cy)
            out.append((ch, m.encode()))
        return out

    def publish_clock(self, ts: int, step: int) -> None:
        m = self.T_clock()
        m.timestamp_us, m.step = ts, step
        self.lc.publish(self.ch.sim_clock, m.encode())
