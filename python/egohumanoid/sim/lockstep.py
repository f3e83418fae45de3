"""The lock-step protocol of the fake robot (``--lockstep``): the sim's clock drives controller and policy.

Per physics step k at simulated time t_k = start_time_us + k * dt (sim time [us]; start_time_us =
1 s because the controller rejects timestamps <= 0):
  1. publish EGO_ROBOT_STATE(t_k), and on camera steps EGO_CAMERA_RGB(t_k, seq = frame number);
  2. if a policy frame is due (frame seq % await_chunk_every == 0, latency policy_latency_steps),
     wait for an EGO_ACTION_CHUNK with obs_timestamp_us >= its t (re-publishing the frame's state and
     the frame every retry_s; the client ignores frames it has answered, and waits for a frame's own
     state, which a loaded machine may have dropped on the way);
  3. publish EGO_SIM_CLOCK(t_k, k);
  4. wait for EGO_JOINT_CMD and EGO_LOCO_CMD stamped >= t_k (re-publishing state and clock every
     retry_s; the controller ignores a clock that does not advance), apply them, step physics.
A wait that times out is counted and the step goes on with the last command; a missing policy is
then no longer waited for until it sends a chunk again. With the same inputs two runs give the
same messages. (Timeouts are wall-clock: they only decide when to give up on a dead process.)
"""

from __future__ import annotations

import logging
import time
from collections import deque
from collections.abc import Callable

from egohumanoid.sim.config import LockstepConfig
from egohumanoid.sim.inputs import CommandInputs
from egohumanoid.sim.link import SimLink
from egohumanoid.transport.channels import message_type

log = logging.getLogger("egohumanoid.sim")

#: Capture times of this many recent frames are kept to recognise the chunks computed from them.
RECENT_FRAMES = 400


class Lockstep:
    """Steps 2 and 4 of the protocol; ``stopped()`` ends any wait (a signal asked the sim to stop)."""

    def __init__(
        self,
        cfg: LockstepConfig,
        link: SimLink,
        inputs: CommandInputs,
        await_every: int,
        stopped: Callable[[], bool],
        clock: Callable[[], float] = time.monotonic,
    ):
        self.cfg, self.link, self.inputs, self.stopped, self.clock = cfg, link, inputs, stopped, clock
        self.T_chunk = message_type("action_chunk")
        self.await_every = max(1, int(await_every))
        self.frame_times: deque[int] = deque(maxlen=RECENT_FRAMES)  # capture times of recent frames [us]
        self.pending: deque[tuple[int, int]] = deque()  # (due step, obs timestamp)
        self.last_chunk_obs_ts = -1
        self.chunks_seen = 0
        self.seen_chunk = False
        self.policy_absent = False
        self.waits = {
            "command_timeouts": 0,
            "chunk_timeouts": 0,
            "command_wait_s": 0.0,
            "chunk_wait_s": 0.0,
            "retries": 0,
        }

    def frame_captured(self, step: int, seq: int, ts: int) -> None:
        """A camera frame was published at ``step``: the policy's chunk for it becomes due."""
        self.frame_times.append(ts)
        if seq % self.await_every == 0:
            self.pending.append((step + self.cfg.policy_latency_steps, ts))

    def on_chunk(self, channel: str, data: bytes) -> None:  # noqa: ARG002
        try:
            m = self.T_chunk.decode(data)
        except Exception:  # noqa: BLE001 - the controller rejects and counts bad chunks; we only watch
            return
        if int(m.obs_timestamp_us) not in self.frame_times:
            return  # not computed from one of our frames (a stray or malformed chunk): no lock-step effect
        self.last_chunk_obs_ts = max(self.last_chunk_obs_ts, int(m.obs_timestamp_us))
        self.chunks_seen += 1
        self.seen_chunk = True
        if self.policy_absent:
            log.info("policy is back (chunk for t=%d us): waiting for its chunks again", m.obs_timestamp_us)
            self.policy_absent = False

    def wait_due_chunks(
        self, step: int, ts: int, frames: list[tuple[str, bytes]], resend_state: Callable[[], None] | None = None
    ) -> None:
        """Step 2 for every chunk due by ``step``; ``frames``: this step's camera messages and
        ``resend_state()`` its robot state (both re-sent while waiting)."""
        while self.pending and self.pending[0][0] <= step:
            _, obs = self.pending.popleft()
            now = obs == ts
            self.wait_chunk(obs, frames if now else [], resend_state if now else None)

    def wait_chunk(
        self, obs_ts: int, frames: list[tuple[str, bytes]], resend_state: Callable[[], None] | None = None
    ) -> None:
        if self.policy_absent or self.last_chunk_obs_ts >= obs_ts:
            return
        t0 = self.clock()
        limit = self.cfg.startup_timeout_s if not self.seen_chunk else self.cfg.chunk_timeout_s
        while self.last_chunk_obs_ts < obs_ts and not self.stopped():
            if self.clock() - t0 > limit:
                self.waits["chunk_timeouts"] += 1
                self.policy_absent = True
                log.warning(
                    "no chunk for the frame at t=%.3f s within %.1f s: going on without the policy "
                    "until it sends again",
                    obs_ts / 1e6,
                    limit,
                )
                break
            if not self.link.drain(self.cfg.retry_s) and self.last_chunk_obs_ts < obs_ts:
                self.waits["retries"] += 1
                if resend_state is not None and frames:  # the state first: the client pairs the frame with it
                    resend_state()
                for ch, raw in frames:  # the frame may have been sent before the client subscribed
                    self.link.publish(ch, raw)
        self.waits["chunk_wait_s"] += self.clock() - t0

    def wait_commands(self, ts: int, resend: Callable[[], None]) -> None:
        """Step 4: wait for both commands stamped >= ``ts``; ``resend()`` re-publishes state and clock."""
        t0 = self.clock()
        limit = self.cfg.startup_timeout_s if not self.inputs.seen_command else self.cfg.command_timeout_s
        while not self.inputs.cover(ts) and not self.stopped():
            if self.clock() - t0 > limit:
                self.waits["command_timeouts"] += 1
                log.warning(
                    "no controller command for t=%.3f s within %.1f s: stepping with the last one", ts / 1e6, limit
                )
                break
            if not self.link.drain(self.cfg.retry_s) and not self.inputs.cover(ts):
                self.waits["retries"] += 1
                resend()
        self.waits["command_wait_s"] += self.clock() - t0
