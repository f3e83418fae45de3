"""The fake G1's DDS face: what a real G1 shows on its DDS interface, served from the MuJoCo fake.

- publishes ``rt/lowstate`` (``LowState_``, CRC set, ``mode_machine``, ``tick`` [ms]) and
  ``rt/dex3/{left,right}/state`` (``HandState_``);
- consumes ``rt/arm_sdk`` (``LowCmd_``): the weight ``motor_cmd[29].q`` blends the user's targets and
  gains for SDK joints 12-28 with the fake's own standing posture (weight 0: the built-in controller
  holds it; the real robot's blend law is not documented: linear here); a bad CRC, a weight outside
  [0, 1] or a non-finite value is rejected and counted;
- consumes ``rt/lowcmd`` only after ``ReleaseMode`` (the built-in controller off), as the robot;
- consumes ``rt/dex3/{left,right}/cmd`` (``HandCmd_``, 7 motors, Dex3 order; kp = kd = 0 stops);
- serves the LocoClient RPC (``rt/api/sport/request`` -> ``response``): SetFsmId, SetVelocity (drives
  the kinematic base for the request's duration; refused with 7301 before Start = FSM 500),
  SetStandHeight; and motion_switcher CheckMode / ReleaseMode.

Not the robot: legs stay with the fake's procedural gait (Unitree's walking policy), and on
``rt/lowcmd`` only the upper body and hands are dynamic (the base remains kinematic).
Faults for tests (``faults``): ``tilt``, ``hot_motor``, ``gyro``, ``stop_state``, ``bad_crc`` from a time on.
"""

from __future__ import annotations

import json
import logging
import math
from collections import defaultdict

import numpy as np
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.internal import InvalidSample
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from egohumanoid.robot.dds import unitree_types as T
from egohumanoid.sim.robot_model import NUM_BODY

log = logging.getLogger(__name__)

UPPER = np.arange(12, 29)
FAULT_KINDS = ("tilt", "hot_motor", "gyro", "stop_state", "bad_crc")
FSM_START = 500


def _take(reader, n: int = 64) -> list:
    """The valid samples pending on a reader (a writer that goes away leaves an InvalidSample)."""
    return [x for x in reader.take(N=n) if not isinstance(x, InvalidSample)]


def parse_fault(text: str) -> tuple[str, float]:
    """'KIND@T_S' -> (kind, time [s]); KIND one of FAULT_KINDS."""
    kind, _, at = text.partition("@")
    if kind not in FAULT_KINDS or not at:
        raise ValueError(f"fault {text!r}: expected KIND@SECONDS with KIND one of {', '.join(FAULT_KINDS)}")
    return kind, float(at)


class DdsFace:
    """One participant; single-threaded (the sim's loop calls publish_state and poll)."""

    def __init__(
        self,
        robot,
        scene,
        domain_id: int = 1,
        interface: str = "lo",
        mode_machine: int = 5,
        faults: list[tuple[str, float]] | None = None,
        hand_state_every: int = 1,
    ):
        self.robot, self.scene = robot, scene
        self.hand_state_every = max(1, int(hand_state_every))  # hand states on every Nth LowState_
        self.mode_machine = mode_machine
        self.faults = list(faults or [])
        self.domain = T.open_domain(domain_id, interface)
        self.dp = DomainParticipant(domain_id)
        rel = Qos(Policy.Reliability.Reliable(0), Policy.History.KeepLast(32))
        be = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(32))
        # commands: only the newest matters (as for a motor driver), and deserialising every one of
        # a 500 Hz stream in Python would cost more than a physics step
        newest = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1))

        def topic(name, typ):
            return Topic(self.dp, name, typ)

        self.w_state = DataWriter(self.dp, topic("rt/lowstate", T.LowState_), qos=rel)
        self.w_hand = [
            DataWriter(self.dp, topic(f"rt/dex3/{s}/state", T.HandState_), qos=rel) for s in ("left", "right")
        ]
        self.w_resp = DataWriter(self.dp, topic("rt/api/sport/response", T.Response_), qos=rel)
        self.w_ms_resp = DataWriter(self.dp, topic("rt/api/motion_switcher/response", T.Response_), qos=rel)
        self.r_arm = DataReader(self.dp, topic("rt/arm_sdk", T.LowCmd_), qos=newest)
        self.r_low = DataReader(self.dp, topic("rt/lowcmd", T.LowCmd_), qos=newest)
        self.r_hand = [
            DataReader(self.dp, topic(f"rt/dex3/{s}/cmd", T.HandCmd_), qos=newest) for s in ("left", "right")
        ]
        self.r_req = DataReader(self.dp, topic("rt/api/sport/request", T.Request_), qos=be)
        self.r_ms_req = DataReader(self.dp, topic("rt/api/motion_switcher/request", T.Request_), qos=be)
        self.counts: dict[str, int] = defaultdict(int)
        self.rejected: dict[str, int] = defaultdict(int)
        self.last_error = ""
        self.fsm_id = 1  # Damp until SetFsmId(500)
        self.builtin_controller = True  # motion_switcher "ai"
        self.weight = 0.0
        self.last_stamp_us = -1  # lock-step stamp of the last applied LowCmd_ (reserve[0..1])
        self.velocity_until_us = 0
        self.height_m = scene.standing_height_m
        self.velocity = (0.0, 0.0, 0.0)
        self.hand = [None, None]  # last (q, kp, kd) per side
        self.weights: list[tuple[int, float]] = []  # (time [us], weight) of applied arm_sdk commands
        self.rpc_log: list[tuple[int, int, str, int]] = []  # (time, api_id, parameter, code)

    # ---- state out -------------------------------------------------------------------------
    def _fault(self, kind: str, t_s: float) -> bool:
        return any(k == kind and t_s >= at for k, at in self.faults)

    def publish_state(self, ts_us: int, t_s: float) -> bool:
        """Publish LowState_ and both HandState_ (False when a stop_state fault silences them)."""
        if self._fault("stop_state", t_s):
            return False
        s = self.robot.state()
        m = T.LowState_(mode_machine=self.mode_machine, tick=(ts_us // 1000) & 0xFFFFFFFF)
        w, x, y, z = (float(v) for v in s["base_quat"])
        if self._fault("tilt", t_s):  # pitch the IMU by 1.2 rad
            c, sn = math.cos(0.6), math.sin(0.6)
            w, x, y, z = w * c - y * sn, x * c + z * sn, y * c + w * sn, z * c - x * sn
        imu = m.imu_state
        imu.quaternion = [w, x, y, z]
        imu.gyroscope = [float(v) for v in s["base_ang_vel"]]
        if self._fault("gyro", t_s):
            imu.gyroscope = [0.0, 7.0, 0.0]
        # gravity in the pelvis frame (the accelerometer at rest)
        imu.accelerometer = [2 * (x * z - w * y) * 9.81, 2 * (y * z + w * x) * 9.81, (1 - 2 * (x * x + y * y)) * 9.81]
        imu.rpy = [
            math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
            math.asin(max(-1, min(1, 2 * (w * y - z * x)))),
            math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)),
        ]
        imu.temperature = 40
        for i in range(NUM_BODY):
            ms = m.motor_state[i]
            ms.q, ms.dq, ms.tau_est = float(s["q"][i]), float(s["dq"][i]), float(s["tau"][i])
            ms.temperature = [40, 45]
            ms.vol = 48.0
        if self._fault("hot_motor", t_s):
            m.motor_state[25].temperature = [90, 100]  # right elbow casing above 85 C
        m.crc = T.lowstate_crc(m)
        if self._fault("bad_crc", t_s):
            m.crc ^= 0x1
        self.w_state.write(m)
        self.counts["lowstate"] += 1
        if (self.counts["lowstate"] - 1) % self.hand_state_every:
            return True
        for side in range(2):
            hs = T.HandState_(
                motor_state=[
                    T.MotorState_(
                        q=float(s["hand_q"][7 * side + i]), dq=float(s["hand_dq"][7 * side + i]), temperature=[35, 35]
                    )
                    for i in range(7)
                ],
                press_sensor_state=[T.PressSensorState_() for _ in range(9)],
                power_v=24.0,
            )
            self.w_hand[side].write(hs)
        return True

    # ---- commands in -----------------------------------------------------------------------
    def _reject(self, what: str, why: str) -> None:
        self.rejected[what] += 1
        self.last_error = f"{what}: {why}"
        if self.rejected[what] <= 5:
            log.warning("DDS fake rejected %s: %s", what, why)

    def _check_lowcmd(self, what: str, m: T.LowCmd_) -> bool:
        crc = T.lowcmd_crc(m)
        if crc != m.crc:
            self._reject(what, f"CRC 0x{m.crc:08x}, computed 0x{crc:08x}")
            self.rejected["bad_crc"] += 1
            return False
        vals = [v for c in m.motor_cmd for v in (c.q, c.dq, c.tau, c.kp, c.kd)]
        if not all(math.isfinite(v) for v in vals):
            self._reject(what, "non-finite value")
            return False
        return True

    def _apply_body(self, m: T.LowCmd_, now_us: int, whole_body: bool) -> None:
        r, sc = self.robot, self.scene
        mc = m.motor_cmd
        q = np.array([c.q for c in mc[:NUM_BODY]], dtype=float)
        dq = np.array([c.dq for c in mc[:NUM_BODY]], dtype=float)
        kp = np.array([c.kp for c in mc[:NUM_BODY]], dtype=float)
        kd = np.array([c.kd for c in mc[:NUM_BODY]], dtype=float)
        w = 1.0 if whole_body else float(mc[29].q)
        q_c, dq_c, kp_c, kd_c = sc.standing_q.copy(), np.zeros(NUM_BODY), sc.default_kp.copy(), sc.default_kd.copy()
        idx = np.arange(NUM_BODY) if whole_body else UPPER
        q_c[idx] = w * q[idx] + (1 - w) * sc.standing_q[idx]
        dq_c[idx] = w * dq[idx]
        kp_c[idx] = w * kp[idx] + (1 - w) * sc.default_kp[idx]
        kd_c[idx] = w * kd[idx] + (1 - w) * sc.default_kd[idx]
        hq, hkp, hkd = r.hand_q_cmd.copy(), r.hand_kp.copy(), r.hand_kd.copy()
        for side, h in enumerate(self.hand):
            if h is not None:
                sl = slice(7 * side, 7 * side + 7)
                hq[sl], hkp[sl], hkd[sl] = h
        r.set_joint_command(q_c, dq_c, kp_c, kd_c, hq, hkp, hkd)
        self.weight = w
        self.weights.append((now_us, w))
        stamp = m.reserve[0] | (m.reserve[1] << 32)
        if stamp:
            self.last_stamp_us = max(self.last_stamp_us, stamp)

    def _serve(self, reader, writer, now_us: int, handler) -> int:
        n = 0
        for req in _take(reader):
            n += 1
            code, data = handler(req, now_us)
            self.rpc_log.append((now_us, int(req.header.identity.api_id), req.parameter, code))
            if not req.header.policy.noreply:
                writer.write(
                    T.Response_(
                        header=T.ResponseHeader_(identity=req.header.identity, status=T.ResponseStatus_(code=code)),
                        data=data,
                    )
                )
        return n

    def _sport(self, req: T.Request_, now_us: int) -> tuple[int, str]:
        api = int(req.header.identity.api_id)
        try:
            p = json.loads(req.parameter) if req.parameter else {}
        except json.JSONDecodeError:
            self._reject("sport request", f"parameter is not JSON: {req.parameter[:60]!r}")
            return 3103, ""
        self.counts[f"sport_{api}"] += 1
        if api == 7101:  # SetFsmId
            self.fsm_id = int(p.get("data", -1))
            return (0 if self.fsm_id in (0, 1, 2, 3, 4, FSM_START) else 7302), ""
        if api == 7105:  # SetVelocity
            if self.fsm_id != FSM_START:
                return 7301, ""
            v = p.get("velocity", [0, 0, 0])
            if len(v) != 3 or not all(isinstance(x, (int, float)) and math.isfinite(x) for x in v):
                self._reject("sport request", f"bad velocity {v!r}")
                return 3103, ""
            self.velocity = tuple(float(x) for x in v)
            self.velocity_until_us = now_us + int(float(p.get("duration", 1.0)) * 1e6)
            self.robot.set_locomotion_command(*self.velocity, self.height_m)
            return 0, ""
        if api == 7104:  # SetStandHeight
            self.height_m = float(p.get("data", self.height_m))
            self.robot.set_locomotion_command(*self.velocity, self.height_m)
            return 0, ""
        if api == 7001:  # GetFsmId
            return 0, json.dumps({"data": self.fsm_id})
        if api == 7005:  # GetStandHeight: where the pelvis is
            return 0, json.dumps({"data": float(self.robot.base.pos[2])})
        return 3102, ""  # not served by the fake

    def _motion_switcher(self, req: T.Request_, now_us: int) -> tuple[int, str]:  # noqa: ARG002
        api = int(req.header.identity.api_id)
        if api == 1001:  # CheckMode
            return 0, json.dumps({"name": "ai" if self.builtin_controller else "", "form": "0"})
        if api == 1003:  # ReleaseMode
            self.builtin_controller = False
            return 0, ""
        return 3102, ""

    def poll(self, now_us: int) -> bool:
        """Take every pending command and request; True if a body command was applied."""
        applied = False
        for side in range(2):
            for h in _take(self.r_hand[side]):
                if len(h.motor_cmd) != 7:
                    self._reject("hand cmd", f"{len(h.motor_cmd)} motors, expected 7")
                    continue
                q = np.array([c.q for c in h.motor_cmd], dtype=float)
                kp = np.array([c.kp for c in h.motor_cmd], dtype=float)
                kd = np.array([c.kd for c in h.motor_cmd], dtype=float)
                if not (np.all(np.isfinite(q)) and np.all(np.isfinite(kp)) and np.all(np.isfinite(kd))):
                    self._reject("hand cmd", "non-finite value")
                    continue
                self.hand[side] = (q, kp, kd)
                self.counts["hand_cmd"] += 1
        for what, reader, whole in (("arm_sdk", self.r_arm, False), ("lowcmd", self.r_low, True)):
            for m in _take(reader):
                if not self._check_lowcmd(what, m):
                    continue
                if not whole and not 0.0 <= m.motor_cmd[29].q <= 1.0:
                    self._reject(what, f"weight {m.motor_cmd[29].q} outside [0, 1]")
                    continue
                if whole and self.builtin_controller:
                    self._reject(what, "rt/lowcmd while the built-in controller runs (ReleaseMode first)")
                    continue
                self._apply_body(m, now_us, whole)
                self.counts[what] += 1
                applied = True
        self._serve(self.r_req, self.w_resp, now_us, self._sport)
        self._serve(self.r_ms_req, self.w_ms_resp, now_us, self._motion_switcher)
        if self.velocity_until_us and now_us > self.velocity_until_us:  # the request's duration ran out
            self.velocity, self.velocity_until_us = (0.0, 0.0, 0.0), 0
            self.robot.set_locomotion_command(0.0, 0.0, 0.0, self.height_m)
        return applied

    def summary(self) -> dict:
        return {
            "counts": dict(self.counts),
            "rejected": dict(self.rejected),
            "last_error": self.last_error,
            "fsm_id": self.fsm_id,
            "weight": self.weight,
            "builtin_controller": self.builtin_controller,
            "weights": self.weights[-20000:],
            "rpc": [list(x) for x in self.rpc_log[-500:]],
        }

    def close(self) -> None:
        # cyclonedds-python deletes entities when the objects go; drop the references in order
        for name in ("r_arm", "r_low", "r_hand", "r_req", "r_ms_req", "w_state", "w_hand", "w_resp", "w_ms_resp", "dp"):
            setattr(self, name, None)
