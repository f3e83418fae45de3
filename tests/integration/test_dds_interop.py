"""ego_dds_bridge against an independent DDS participant: cyclonedds-python with the G1 types
declared from the reference's field lists (egohumanoid.robot.dds.unitree_types), not from idl/.

The test plays the robot (LowState_ with Unitree's CRC, hand states, the LocoClient and
motion_switcher services) and the controller (joint/locomotion commands on LCM), and checks what the
bridge writes: LowCmd_ fields and CRC, HandCmd_ mode bytes, RPC requests, robot_state_t on LCM, the
status channel. Then faults: bad CRC, malformed samples, each guard, silence, dry run, lowcmd refusal.
Everything runs on loopback (domain 1) inside the private network namespace.
"""

from __future__ import annotations

import json
import math
import os
import select
import signal
import subprocess
import time

import numpy as np
import pytest

pytestmark = pytest.mark.integration

cyclonedds = pytest.importorskip("cyclonedds", reason="cyclonedds-python is built by scripts/setup.sh")
lcm = pytest.importorskip("lcm")
egolcm = pytest.importorskip("egolcm")

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.internal import InvalidSample  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402

from egohumanoid.paths import BUILD_DIR, REPO_ROOT  # noqa: E402
from egohumanoid.robot.dds import unitree_types as T  # noqa: E402

BRIDGE = BUILD_DIR / "bin" / "ego_dds_bridge"
if not BRIDGE.exists():
    pytest.skip(
        f"{BRIDGE} is not built (needs cyclonedds-dev + cyclonedds-tools: scripts/setup.sh)", allow_module_level=True
    )

DOMAIN = 1
Q0 = np.array([0.01 * i - 0.1 for i in range(29)])  # a distinct measured angle per joint


class Robot:
    """Plays the G1's DDS interface (wall clock, single-threaded)."""

    def __init__(self):
        self.domain = T.open_domain(DOMAIN, "lo")
        self.dp = DomainParticipant(DOMAIN)
        rel = Qos(Policy.Reliability.Reliable(0), Policy.History.KeepLast(64))
        tp = lambda name, typ: Topic(self.dp, name, typ)  # noqa: E731
        self.w_state = DataWriter(self.dp, tp("rt/lowstate", T.LowState_), qos=rel)
        self.w_hand = [DataWriter(self.dp, tp(f"rt/dex3/{s}/state", T.HandState_), qos=rel) for s in ("left", "right")]
        self.w_resp = {
            s: DataWriter(self.dp, tp(f"rt/api/{s}/response", T.Response_), qos=rel)
            for s in ("sport", "motion_switcher")
        }
        self.r_req = {
            s: DataReader(self.dp, tp(f"rt/api/{s}/request", T.Request_), qos=rel) for s in ("sport", "motion_switcher")
        }
        self.r_arm = DataReader(self.dp, tp("rt/arm_sdk", T.LowCmd_), qos=rel)
        self.r_low = DataReader(self.dp, tp("rt/lowcmd", T.LowCmd_), qos=rel)
        self.r_hand = [DataReader(self.dp, tp(f"rt/dex3/{s}/cmd", T.HandCmd_), qos=rel) for s in ("left", "right")]
        self.tick = 1000
        self.arm: list[tuple[float, T.LowCmd_]] = []
        self.hand: list[list[T.HandCmd_]] = [[], []]
        self.requests: list[tuple[float, str, T.Request_]] = []
        self.switcher_name = "ai"

    def state(self, q=Q0, quat=(1.0, 0.0, 0.0, 0.0), gyro=(0.0, 0.0, 0.0), hot: int | None = None) -> T.LowState_:
        m = T.LowState_(mode_machine=5, tick=self.tick)
        m.imu_state.quaternion = list(quat)
        m.imu_state.gyroscope = list(gyro)
        for i in range(29):
            s = m.motor_state[i]
            s.q, s.dq, s.tau_est, s.temperature = float(q[i]), 0.0, 0.5, [40, 45]
        if hot is not None:
            m.motor_state[hot].temperature = [95, 100]
        m.crc = T.lowstate_crc(m)
        return m

    def publish(self, m: T.LowState_ | None = None, hands: bool = True) -> None:
        self.tick += 2
        self.w_state.write(m if m is not None else self.state())
        if hands:
            for side in range(2):
                self.w_hand[side].write(
                    T.HandState_(
                        motor_state=[T.MotorState_(q=0.1 * side + 0.01 * i) for i in range(7)],
                        press_sensor_state=[T.PressSensorState_() for _ in range(9)],
                    )
                )

    def serve(self) -> None:
        now = time.monotonic()
        for service, reader in self.r_req.items():
            for req in (x for x in reader.take(N=64) if not isinstance(x, InvalidSample)):
                self.requests.append((now, service, req))
                data = ""
                if service == "sport" and req.header.identity.api_id == 7005:
                    data = json.dumps({"data": 0.74})
                if service == "motion_switcher":
                    data = json.dumps({"name": self.switcher_name})
                self.w_resp[service].write(
                    T.Response_(
                        header=T.ResponseHeader_(identity=req.header.identity, status=T.ResponseStatus_(code=0)),
                        data=data,
                    )
                )
        for m in self.r_arm.take(N=256):
            if not isinstance(m, InvalidSample):
                self.arm.append((now, m))
        for side in range(2):
            self.hand[side] += [h for h in self.r_hand[side].take(N=256) if not isinstance(h, InvalidSample)]

    def sport(self, api_id: int) -> list[T.Request_]:
        return [r for _, s, r in self.requests if s == "sport" and r.header.identity.api_id == api_id]


class Controller:
    """Plays the controller on LCM and listens to what the bridge publishes there."""

    def __init__(self, url: str, suffix: str):
        self.lc = lcm.LCM(url)
        self.suffix = suffix
        self.states: list = []
        self.status: list = []
        self.lc.subscribe("EGO_ROBOT_STATE" + suffix, lambda c, d: self.states.append(egolcm.robot_state_t.decode(d)))
        self.lc.subscribe(
            "EGO_DDS_BRIDGE_STATUS" + suffix, lambda c, d: self.status.append(egolcm.dds_bridge_status_t.decode(d))
        )
        self.seq = 0

    def command(self, q, hand_q=None, vx=0.0) -> None:
        m = egolcm.joint_command_t()
        m.timestamp_us, m.seq = int(time.time() * 1e6), self.seq
        m.q = list(map(float, q))
        m.dq = [0.0] * 29
        m.kp = [0.0] * 12 + [60.0] * 17
        m.kd = [0.0] * 12 + [1.5] * 17
        m.hand_q = list(hand_q) if hand_q is not None else [0.0] * 14
        m.hand_kp, m.hand_kd = [1.5] * 14, [0.2] * 14
        lo = egolcm.locomotion_command_t()
        lo.timestamp_us, lo.seq, lo.vx, lo.vy, lo.yaw_rate, lo.base_height = (
            m.timestamp_us,
            self.seq,
            vx,
            0.0,
            0.0,
            0.74,
        )
        self.lc.publish("EGO_LOCO_CMD" + self.suffix, lo.encode())
        self.lc.publish("EGO_JOINT_CMD" + self.suffix, m.encode())
        self.seq += 1

    def drain(self) -> None:
        while select.select([self.lc.fileno()], [], [], 0)[0]:
            self.lc.handle()

    def last_status(self):
        return self.status[-1] if self.status else None


@pytest.fixture
def rig(lcm_netns, tmp_path):
    """start(**config overrides, dry_run=False) -> (bridge process, Robot, Controller)."""
    procs = []
    robot = Robot()
    port = 18600 + (os.getpid() % 300) * 3

    def start(dry_run: bool = False, **sections):
        cfg = {"guards": {"command_timeout_ms": 3000.0}, "ramp": {"soft_start_s": 0.2, "ramp_out_s": 2.0}}
        for sec, kv in sections.items():
            cfg.setdefault(sec, {}).update(kv)
        path = tmp_path / f"bridge{len(procs)}.yaml"
        path.write_text(json.dumps(cfg))  # JSON is YAML
        suffix = f"_DDS{os.getpid()}_{len(procs)}"
        url = f"udpm://239.255.76.67:{port + len(procs)}?ttl=0"
        argv = [
            str(BRIDGE),
            "--config",
            str(path),
            "--lcm-url",
            url,
            "--channel-suffix",
            suffix,
            "--summary",
            str(tmp_path / f"bridge{len(procs)}.json"),
        ] + (["--dry-run"] if dry_run else [])
        log = open(tmp_path / f"bridge{len(procs)}.log", "w")  # noqa: SIM115 - a child process log, closed when the process is stopped
        p = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, cwd=REPO_ROOT)
        p.log_path = tmp_path / f"bridge{len(procs)}.log"
        procs.append(p)
        return p, robot, Controller(url, suffix)

    yield start
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
            try:
                p.wait(timeout=8)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        print(f"--- {p.log_path.name} (shown when the test fails) ---\n" + p.log_path.read_text()[-3000:])


def pump(
    robot: Robot, ctl: Controller, seconds: float, q_cmd=None, state=None, command=True, until=None, hands=True, vx=0.0
) -> None:
    """~500 Hz: robot state, controller command, serve RPC, read everything (wall clock)."""
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        robot.publish(state() if state else None, hands=hands) if state is not False else None
        if command:
            ctl.command(Q0 if q_cmd is None else q_cmd, vx=vx)
        robot.serve()
        ctl.drain()
        if until is not None and until():
            return
        time.sleep(0.002)


def wait_status(robot, ctl, pred, timeout=60.0, **kw):
    """Pump until the bridge's newest status satisfies ``pred``; the timeout only tells a broken bridge
    from a slow one (an idle machine returns in well under a second)."""
    pump(robot, ctl, timeout, until=lambda: ctl.last_status() is not None and pred(ctl.last_status()), **kw)
    s = ctl.last_status()
    assert s is not None and pred(s), f"status never matched; last: {s and (s.phase, s.trip_reason, s.last_error)}"
    return s


def test_lowcmd_fields_crc_hands_rpc_and_state_on_lcm(rig):
    p, robot, ctl = rig()
    q_cmd = Q0.copy()
    q_cmd[15:29] += 0.02  # arms move a little from the measured posture
    s = wait_status(robot, ctl, lambda s: s.phase == "ACTIVE", q_cmd=q_cmd, vx=0.2)
    # The ACTIVE status (LCM) may overtake the LowCmd_ samples (DDS) on a loaded machine: pump until the
    # commands made in ACTIVE have come, and a little longer (resent requests, forwarded states)
    pump(
        robot,
        ctl,
        60.0,
        q_cmd=q_cmd,
        vx=0.2,
        until=lambda: bool(robot.arm) and robot.arm[-1][1].motor_cmd[29].q >= 1.0 and all(robot.hand),
    )
    pump(robot, ctl, 0.3, q_cmd=q_cmd, vx=0.2)
    assert robot.arm, "no LowCmd_ on rt/arm_sdk"
    _, m = robot.arm[-1]
    assert m.crc == T.lowcmd_crc(m), "LowCmd_ CRC differs from the independent computation"
    assert m.mode_pr == 0 and m.mode_machine == 0  # arm_sdk: as Unitree's examples
    assert m.motor_cmd[29].q == pytest.approx(1.0)  # the weight after the soft start
    for i in range(12):
        assert m.motor_cmd[i].kp == 0 and m.motor_cmd[i].q == 0  # legs: Unitree's controller
    for i in range(12, 29):
        assert m.motor_cmd[i].q == pytest.approx(q_cmd[i], abs=1e-6), i
        assert (m.motor_cmd[i].kp, m.motor_cmd[i].kd) == (pytest.approx(60.0), pytest.approx(1.5))
        assert m.motor_cmd[i].mode == 0
    assert list(m.reserve) == [0, 0, 0, 0]  # no lock-step stamp in wall mode
    for side in range(2):
        h = robot.hand[side][-1]
        assert len(h.motor_cmd) == 7
        assert [c.mode for c in h.motor_cmd] == [T.dex3_mode(i, True) for i in range(7)]
        assert h.motor_cmd[0].kp == pytest.approx(1.5)
    assert robot.sport(7101) and json.loads(robot.sport(7101)[0].parameter) == {"data": 500}  # Start at start-up
    vel = robot.sport(7105)
    assert vel and json.loads(vel[-1].parameter)["velocity"] == pytest.approx([0.2, 0.0, 0.0])
    assert json.loads(vel[-1].parameter)["duration"] == pytest.approx(1.0)
    st = ctl.states[-1]  # robot_state_t from LowState_
    assert np.allclose(st.q, Q0.astype(np.float32), atol=1e-7)
    assert np.allclose(st.tau, 0.5)
    assert np.allclose(st.hand_q[:7], [0.01 * i for i in range(7)], atol=1e-7)
    assert np.allclose(st.hand_q[7:], [0.1 + 0.01 * i for i in range(7)], atol=1e-7)
    assert list(st.base_quat) == [1.0, 0.0, 0.0, 0.0]
    assert st.base_pos[2] == pytest.approx(0.74)  # GetStandHeight
    assert s.mode_machine == 5 and not s.tripped


def test_bad_crc_dropped_and_counted_malformed_samples_survived(rig):
    p, robot, ctl = rig()
    wait_status(robot, ctl, lambda s: s.states > 10)
    n_before = len(ctl.states)
    bad = robot.state()
    bad.crc ^= 0xFFFF
    for _ in range(5):
        robot.publish(bad)
    nan = robot.state(q=np.full(29, np.nan))  # valid CRC over NaNs
    robot.publish(nan)
    robot.publish(robot.state(quat=(0.5, 0.0, 0.0, 0.0)))  # not a unit quaternion
    robot.w_hand[0].write(T.HandState_(motor_state=[T.MotorState_() for _ in range(3)]))
    robot.w_hand[1].write(T.HandState_())
    s = wait_status(
        robot, ctl, lambda s: s.states_bad_crc >= 5 and s.states_rejected >= 2 and s.hand_states_rejected >= 2
    )
    assert s.states_bad_crc == 5
    # good states go on being forwarded (however long a loaded machine takes for six of them)
    pump(robot, ctl, 60.0, until=lambda: len(ctl.states) > n_before + 5 or p.poll() is not None)
    assert p.poll() is None, "the bridge died on malformed samples"
    assert len(ctl.states) > n_before + 5 and np.all(np.isfinite(ctl.states[-1].q))
    assert not ctl.last_status().tripped


def _ramp_after_trip(robot: Robot, t_trip: float) -> list[tuple[float, float]]:
    return [(t, m.motor_cmd[29].q) for t, m in robot.arm if t >= t_trip]


@pytest.mark.parametrize(
    "fault,expect",
    [
        ("tilt", "IMU tilt"),
        ("hot", "motor temperature"),
        ("gyro", "IMU gyro"),
        ("silent_robot", "rt/lowstate lost"),
        ("silent_controller", "controller silent"),
    ],
)
def test_each_guard_trips_and_the_weight_ramps_down(rig, fault, expect):
    # Only the guard under test has a shorter timeout: on a loaded machine this test's own publishers may
    # pause for a few hundred milliseconds, which must not trip the lost-state or silent-controller guard.
    # Not 300 ms either: with two test suites on 2 cores the publisher paused that long during the ramp-in
    # and the silent-controller guard tripped before ACTIVE. The guard's own timing is tested with an
    # injected clock (test_dds_safety); here only that it trips, and how the weight ramps down after it.
    p, robot, ctl = rig(
        guards={
            "state_timeout_ms": 1000.0 if fault == "silent_robot" else 3000.0,
            "command_timeout_ms": 1000.0 if fault == "silent_controller" else 3000.0,
        }
    )
    wait_status(robot, ctl, lambda s: s.phase == "ACTIVE")
    pump(robot, ctl, 0.2)
    faults = {
        "tilt": dict(state=lambda: robot.state(quat=(math.cos(0.6), 0.0, math.sin(0.6), 0.0))),
        "hot": dict(state=lambda: robot.state(hot=25)),
        "gyro": dict(state=lambda: robot.state(gyro=(0.0, 0.0, 7.0))),
        "silent_robot": dict(state=False, hands=False),
        "silent_controller": dict(command=False),
    }[fault]
    t_fault = time.monotonic()
    s = wait_status(robot, ctl, lambda s: s.tripped, **faults)
    assert expect in s.trip_reason, s.trip_reason
    n_vel = len(robot.sport(7105))
    s = wait_status(robot, ctl, lambda s: s.phase == "STOPPED", **faults)
    # the STOPPED status (LCM) may overtake the last LowCmd_ (DDS) on a loaded machine: read DDS on a while
    pump(robot, ctl, 60.0, until=lambda: bool(robot.arm) and robot.arm[-1][1].motor_cmd[29].q == 0.0, **faults)
    ramp = _ramp_after_trip(robot, t_fault)
    w = [x for _, x in ramp]
    assert w and w[-1] == 0.0 and max(w) > 0.5
    assert all(b <= a + 1e-6 for a, b in zip(w, w[1:])), "the weight must only go down"
    t_zero = next(t for t, x in ramp if x == 0.0)
    # The weight is a function of the time since the trip, which came after the fault: weight 0 can
    # only arrive >= ramp_out_s after the fault (a lower bound that load cannot break; the exact
    # timing is tested with an injected clock in test_dds_safety and in simulated time in
    # test_dds_closed_loop).
    assert t_zero - t_fault >= 2.0 - 0.01
    # locomotion zero at once, hands stopped at the end
    vel = robot.sport(7105)[n_vel - 1 :] if n_vel else robot.sport(7105)
    assert any(json.loads(r.parameter)["velocity"] == [0.0, 0.0, 0.0] for r in vel)
    last_hand = robot.hand[0][-1]
    assert all(c.kp == 0 and c.kd == 0 for c in last_hand.motor_cmd)
    n = len(robot.arm)
    pump(robot, ctl, 0.3)
    assert len(robot.arm) == n, "nothing more on rt/arm_sdk once stopped"


def test_dry_run_publishes_nothing_but_reports(rig):
    p, robot, ctl = rig(dry_run=True)
    s = wait_status(robot, ctl, lambda s: s.states > 50)
    pump(robot, ctl, 0.5)
    assert s.dry_run
    assert not robot.arm and not robot.hand[0] and not robot.requests, "dry run wrote to DDS"
    assert ctl.states and ctl.states[-1].base_pos[2] == pytest.approx(0.75)  # configured standing height
    assert ctl.last_status().joint_commands > 0


def test_lowcmd_mode_refused_while_the_builtin_controller_runs(rig):
    # the bridge waits up to 5 x rpc_timeout_ms (discovery included) for CheckMode's answer: 100 s here, not
    # the default 5 s a loaded machine may need for discovery alone (an idle one answers at once)
    p, robot, ctl = rig(dds={"mode": "lowcmd"}, locomotion={"rpc_timeout_ms": 20000.0})
    t_end = time.monotonic() + 120  # returns when the bridge exits (~5 s idle); only a hung bridge waits it out
    while p.poll() is None and time.monotonic() < t_end:
        robot.serve()
        time.sleep(0.01)
    assert p.returncode == 3
    assert "built-in controller is active" in p.log_path.read_text()
    assert not robot.r_low.take(N=10)
