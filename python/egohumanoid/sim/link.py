"""The fake robot's LCM link: its channels (with the run's suffix), subscriptions, and the encoding
of what it publishes (robot state, camera frames, the lock-step clock). No validation, no timing."""

from __future__ import annotations

import select
from typing import Callable

import numpy as np

from egohumanoid.transport.channels import Channels, connect, message_type
from egohumanoid.transport.messages import image_message, state_message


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

    def subscribe(self, key: str, handler: Callable[[str, bytes], None]) -> None:
        self.lc.subscribe(self.ch[key], handler)

    def drain(self, timeout_s: float = 0.0) -> bool:
        """Handle pending LCM messages; wait up to timeout_s for the first. True if any handled."""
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

    def publish(self, channel: str, raw: bytes) -> None:
        self.lc.publish(channel, raw)

    def publish_state(self, ts: int, seq: int, s: dict) -> None:
        """``s``: FakeRobot.state() (q, dq, tau, hand_q, hand_dq, base pose and velocities)."""
        self._state_msg = state_message(ts, s["q"], s["hand_q"], s["base_pos"], s["base_quat"], seq=seq, dq=s["dq"],
                                        tau=s["tau"], hand_dq=s["hand_dq"], base_lin_vel=s["base_lin_vel"],
                                        base_ang_vel=s["base_ang_vel"], out=self._state_msg)
        self.lc.publish(self.ch.robot_state, self._state_msg.encode())

    def encode_frames(self, ts: int, seq: int, camera, rgb: np.ndarray, depth: np.ndarray | None) -> list[tuple[str, bytes]]:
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
