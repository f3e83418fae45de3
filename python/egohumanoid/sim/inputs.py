"""Validation of the commands the fake robot receives (joint and locomotion), and their application.

Malformed input (undecodable, wrong sizes, non-finite values, gains or velocities out of range,
timestamps <= 0, in the future or out of order) is rejected, counted per channel and reason
(transport.messages.Rejections), logged, and reported in the summary; the sim goes on.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from egohumanoid.sim.config import SimConfig
from egohumanoid.sim.robot_model import LEG_IDX, NUM_BODY
from egohumanoid.transport import messages as msgs
from egohumanoid.transport.channels import message_type

#: Joint targets may exceed the joint's range by this much before they are rejected [rad].
LIMIT_MARGIN_RAD = 0.05


class CommandInputs:
    """Handlers for the joint and locomotion command channels; ``now_us`` is the sim's wire clock."""

    FUTURE_TOLERANCE_US = 1_000_000  # real time: the controller's clock may lead ours by this much

    def __init__(self, robot, cfg: SimConfig, rej: msgs.Rejections, now_us: Callable[[], int], lockstep: bool):
        self.T_jc, self.T_lc = message_type("joint_command"), message_type("locomotion_command")
        self.robot, self.cfg, self.rej, self.now_us, self.lockstep = robot, cfg, rej, now_us, lockstep
        self.last_jc_ts = -1
        self.last_lc_ts = -1
        self.joint_cmds = 0
        self.loco_cmds = 0
        self.seen_command = False
        self._upper = np.setdiff1d(np.arange(NUM_BODY), LEG_IDX)
        self._joint_bounds = self._joint_bounds_vectors()

    def _joint_bounds_vectors(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of every value ``_joint_problem`` checks, in the order of
        ``_joint_values``: one comparison of a whole command against them finds a command with no
        problem (almost every one) at the cost of a few numpy calls instead of some twenty."""
        pd, j, up, margin = self.cfg.pd, self.robot.j, self._upper, LIMIT_MARGIN_RAD
        nb, nh = NUM_BODY, len(j.hand_range)
        lo = np.concatenate(
            [
                np.zeros(nb + nh),  # kp, hand_kp
                np.zeros(nb + nh),  # kd, hand_kd
                np.full(nb, -pd.max_dq),  # dq
                j.body_range[up, 0] - margin,  # q of the upper body
                j.hand_range[:, 0] - margin,  # hand_q
            ]
        )
        hi = np.concatenate(
            [
                np.full(nb + nh, pd.max_kp),
                np.full(nb + nh, pd.max_kd),
                np.full(nb, pd.max_dq),
                j.body_range[up, 1] + margin,
                j.hand_range[:, 1] + margin,
            ]
        )
        return lo, hi

    def _joint_values(self, a: dict) -> np.ndarray:
        return np.concatenate([a["kp"], a["hand_kp"], a["kd"], a["hand_kd"], a["dq"], a["q"][self._upper], a["hand_q"]])

    def cover(self, ts: int) -> bool:
        """Both commands for the step stamped ``ts`` have arrived."""
        return self.last_jc_ts >= ts and self.last_lc_ts >= ts

    def applied_elsewhere(self, ts: int) -> None:
        """A body command was validated and applied through another face (the DDS face's LowCmd_,
        robot/dds/face.py): count it; its stamp ``ts`` [us] (lock-step: the step it answers) covers
        both the joint and the locomotion command of that step (locomotion RPCs carry no stamp)."""
        self.joint_cmds += 1
        self.seen_command = True
        if self.lockstep:
            self.last_jc_ts = max(self.last_jc_ts, ts)
            self.last_lc_ts = max(self.last_lc_ts, ts)

    def _joint_problem(self, a: dict) -> tuple[str, str] | None:
        lo, hi = self._joint_bounds
        v = self._joint_values(a)
        if not (np.less(v, lo).any() or np.greater(v, hi).any()):  # the checks below would all pass
            return None
        pd = self.cfg.pd
        for k in ("kp", "hand_kp"):
            if np.any(a[k] < 0) or np.any(a[k] > pd.max_kp):
                return "range", f"{k} outside [0, {pd.max_kp}]"
        for k in ("kd", "hand_kd"):
            if np.any(a[k] < 0) or np.any(a[k] > pd.max_kd):
                return "range", f"{k} outside [0, {pd.max_kd}]"
        if np.any(np.abs(a["dq"]) > pd.max_dq):
            bad = int(np.argmax(np.abs(a["dq"])))
            return "range", f"dq[{bad}] = {a['dq'][bad]:.3g} rad/s beyond {pd.max_dq}"
        j, up, margin = self.robot.j, self._upper, LIMIT_MARGIN_RAD
        q = a["q"][up]
        lo, hi = j.body_range[up, 0] - margin, j.body_range[up, 1] + margin
        if np.any(q < lo) or np.any(q > hi):
            bad = up[np.argmax((q < lo) | (q > hi))]
            return "range", f"q[{bad}] = {a['q'][bad]:.3f} outside the joint's limits"
        hq = a["hand_q"]
        if np.any(hq < j.hand_range[:, 0] - margin) or np.any(hq > j.hand_range[:, 1] + margin):
            return "range", "hand_q outside the joints' limits"
        return None

    def on_joint(self, channel: str, data: bytes) -> None:
        m, bad = msgs.decode(self.T_jc, data)
        if bad is not None:
            self.rej.reject(channel, *bad)
            return
        self.accept_joint(channel, m)

    def accept_joint(self, channel: str, m) -> None:
        """A decoded joint command (a ``joint_command_t``): checked and applied as ``on_joint`` does (the
        in-process run, deploy/inproc.py, hands over the message it also records, without decoding it)."""
        arrays, bad = msgs.joint_command_arrays(m)
        self._accept_joint(channel, int(m.timestamp_us), arrays, bad)

    def accept_joint_arrays(self, channel: str, ts: int, arrays: dict) -> None:
        """A joint command as the float64 arrays of its ``joint_command_t`` fields (q, dq, kp, kd, hand_q,
        hand_kp, hand_kd) stamped ``ts`` [us]: the same checks and application as ``accept_joint`` of the
        message carrying them (the in-process run when it records no log: no message is built)."""
        arrays = {k: np.asarray(arrays[k], dtype=float) for k in msgs.JOINT_COMMAND_ARRAYS}
        self._accept_joint(channel, int(ts), arrays, msgs.check_joint_command_arrays(arrays))

    def _accept_joint(self, channel: str, ts: int, arrays: dict, bad) -> None:
        if bad is None:
            bad = self._joint_problem(arrays) or self._stamp_problem(ts, self.last_jc_ts)
        if bad is not None:
            self.rej.reject(channel, *bad)
            return
        self.robot.set_joint_command(
            arrays["q"],
            arrays["dq"],
            arrays["kp"],
            arrays["kd"],
            arrays["hand_q"],
            arrays["hand_kp"],
            arrays["hand_kd"],
        )
        self.last_jc_ts = max(self.last_jc_ts, ts)
        self.joint_cmds += 1
        self.seen_command = True

    def _loco_problem(self, v: np.ndarray) -> tuple[str, str] | None:
        if not np.all(np.isfinite(v)):
            return "nonfinite", "a velocity or the height is non-finite"
        b = self.cfg.base
        if np.hypot(v[0], v[1]) > b.accept_speed_m_s or abs(v[2]) > b.accept_yaw_rate_rad_s:
            return "range", (
                f"velocity ({v[0]:.3g}, {v[1]:.3g}, {v[2]:.3g}) beyond the accepted "
                f"{b.accept_speed_m_s} m/s, {b.accept_yaw_rate_rad_s} rad/s"
            )
        lo, hi = b.accept_height_range_m
        if not lo <= v[3] <= hi:
            return "range", f"base_height {v[3]:.3g} m outside [{lo}, {hi}]"
        return None

    def on_loco(self, channel: str, data: bytes) -> None:
        m, bad = msgs.decode(self.T_lc, data)
        if bad is not None:
            self.rej.reject(channel, *bad)
            return
        self.accept_loco(channel, m)

    def accept_loco(self, channel: str, m) -> None:
        """A decoded locomotion command (a ``locomotion_command_t``), as ``on_loco`` takes it."""
        self.accept_loco_values(channel, int(m.timestamp_us), m.vx, m.vy, m.yaw_rate, m.base_height)

    def accept_loco_values(
        self, channel: str, ts: int, vx: float, vy: float, yaw_rate: float, base_height: float
    ) -> None:
        """A locomotion command as its fields, stamped ``ts`` [us]: checked and applied as ``accept_loco``."""
        v = np.array([vx, vy, yaw_rate, base_height], dtype=float)
        bad = self._loco_problem(v) or self._stamp_problem(int(ts), self.last_lc_ts)
        if bad is not None:
            self.rej.reject(channel, *bad)
            return
        self.robot.set_locomotion_command(*v)
        self.last_lc_ts = max(self.last_lc_ts, int(ts))
        self.loco_cmds += 1

    def _stamp_problem(self, ts: int, last: int) -> tuple[str, str] | None:
        """A command stamped <= 0 or in the future (lock-step: after the current step; real time: more
        than 1 s ahead) is out of range; one older than the last accepted is stale (out of order). Either
        would break the lock-step wait or override a newer command."""
        now = self.now_us()
        ahead = 0 if self.lockstep else self.FUTURE_TOLERANCE_US
        if ts <= 0 or ts > now + ahead:
            return "range", f"timestamp_us {ts} is <= 0 or in the future (now {now})"
        if ts < last:
            return "stale", f"timestamp_us {ts} older than the last accepted command ({last})"
        return None
