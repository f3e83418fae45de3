"""The real ego_controller process over LCM (inside the private network namespace of `make test`).

A small lock-step harness plays the robot: it publishes a robot state and the simulated clock for
every 2 ms step, waits for the controller's joint command for that step, and feeds the commanded
positions back as the next measured state (perfect tracking). Chunks go in over LCM like a policy's.
"""

from __future__ import annotations

import uuid

import numpy as np
import pytest

from egohumanoid import spec
from egohumanoid.paths import BUILD_DIR, MODELS_DIR
from egohumanoid.transport.channels import Channels, free_port, lcm_url, multicast_available
from egohumanoid.transport.clock import wall_us
from egohumanoid.transport.controller_process import ControllerProcess
from egohumanoid.transport.messages import chunk_message, state_message

lcm = pytest.importorskip("lcm")
egolcm = pytest.importorskip("egolcm")

pytestmark = pytest.mark.integration

if not (BUILD_DIR / "bin" / "ego_controller").exists():
    pytest.skip(f"{BUILD_DIR}/bin/ego_controller is not built (make build)", allow_module_level=True)
_ok, _why = multicast_available()
if not _ok:
    pytest.skip(_why, allow_module_level=True)

PERIOD_US = 2000


class LockstepRobot:
    """Plays the robot and the simulator clock for a controller started with --clock sim."""

    def __init__(self, url: str, suffix: str):
        self.lc = lcm.LCM(url)
        self.ch = Channels(suffix)
        self.t_us = 0
        q = np.zeros(29)
        q[[16, 18, 23, 25]] = [0.1, 0.3, -0.1, 0.3]  # the model's default arm pose
        self.q = q
        self.hand_q = np.zeros(14)
        self.joint_cmds: list = []
        self.loco_cmds: list = []
        self.status: list = []
        self.lc.subscribe(
            self.ch["joint_command"], lambda c, d: self.joint_cmds.append(egolcm.joint_command_t.decode(d))
        )
        self.lc.subscribe(
            self.ch["locomotion_command"], lambda c, d: self.loco_cmds.append(egolcm.locomotion_command_t.decode(d))
        )
        self.lc.subscribe(
            self.ch["controller_status"], lambda c, d: self.status.append(egolcm.controller_status_t.decode(d))
        )

    def wait_ready(self, timeout_s: float = 60.0) -> None:
        """The controller announces itself with status messages before the first clock tick (with
        --clock wall its loop publishes them from the start). Generous: a loaded machine may take
        seconds to start it; an idle one returns at the first status."""
        import time

        deadline = time.monotonic() + timeout_s
        while not self.status:
            self.lc.handle_timeout(50)
            if time.monotonic() > deadline:
                raise TimeoutError(f"the controller published no status within {timeout_s:g} s")

    def publish_chunk(self, actions: np.ndarray, seq: int, obs_us: int | None = None) -> None:
        obs = self.t_us if obs_us is None else obs_us
        self.lc.publish(self.ch["action_chunk"], chunk_message(actions, seq, obs).encode())

    def step(self, n: int = 1, timeout_ms: int = 30_000) -> None:
        """``n`` lock-step ticks; each waits for its joint command (the timeout only tells a dead or
        stuck controller from a slow one: the outcome never depends on how long a tick takes)."""
        for _ in range(n):
            self.t_us += PERIOD_US
            self.lc.publish(self.ch["robot_state"], state_message(self.t_us, self.q, self.hand_q).encode())
            clock = egolcm.sim_clock_t()
            clock.timestamp_us, clock.step = self.t_us, self.t_us // PERIOD_US
            self.lc.publish(self.ch["sim_clock"], clock.encode())
            waited = 0
            while not (self.joint_cmds and self.joint_cmds[-1].timestamp_us >= self.t_us):
                if self.lc.handle_timeout(50) == 0:
                    waited += 50
                    if waited >= timeout_ms:
                        raise TimeoutError(f"no joint command for t={self.t_us} us within {timeout_ms} ms")
            cmd = self.joint_cmds[-1]
            self.q = np.array(cmd.q)
            self.q[:12] = 0.0  # legs are not the controller's
            self.hand_q = np.array(cmd.hand_q)

    def drain(self, ms: int = 100) -> None:
        for _ in range(ms // 10):
            self.lc.handle_timeout(10)

    def latest_status(self):
        """The first status stamped at or after the current time (steps the clock until it comes:
        status is published at 50 Hz)."""
        t = self.t_us
        for _ in range(40):
            self.drain(10)
            if self.status and self.status[-1].timestamp_us >= t:
                return self.status[-1]
            self.step(1)
        raise TimeoutError(f"no controller status at or after t={t} us")


@pytest.fixture
def make_rig(tmp_path):
    """make_rig(**config_sections) -> (controller process, lock-step robot); stopped after the test."""
    started = []

    def make(**overrides):
        port, suffix = free_port(), f"_T{uuid.uuid4().hex[:8]}"
        url = lcm_url(port)
        overrides.setdefault("model", {"urdf": str(MODELS_DIR / "g1" / "g1_29dof_dex3.urdf")})
        proc = ControllerProcess(url, suffix, clock="sim", log_dir=tmp_path, config_overrides=overrides)
        robot = LockstepRobot(url, suffix)
        proc.start()
        started.append(proc)
        robot.wait_ready()
        return proc, robot

    yield make
    for proc in started:
        rc = proc.stop(timeout_s=30.0)  # a loaded machine may take more than the default 5 s to stop it
        print(proc.log_tail())
        assert rc == 0, f"controller exited with {rc}:\n{proc.log_tail()}"


@pytest.fixture
def rig(make_rig):
    return make_rig()


def test_chunk_drives_left_wrist_and_walk_command(make_rig):
    proc, robot = make_rig(timeouts={"chunk_timeout_ms": 5000.0})  # one chunk drives the whole motion
    from egohumanoid.native.kinematics import RobotModel

    robot.step(5)
    assert robot.latest_status().mode_name == "IDLE"
    q0 = robot.q.copy()
    actions = np.zeros((50, 18), np.float32)
    actions[:5, spec.LEFT_WRIST.start] = 0.01  # 5 cm along the wrist's x
    actions[:, spec.LOCOMOTION.start] = 1  # walk forward
    robot.publish_chunk(actions, seq=1)
    robot.step(500)  # 1 s
    st = robot.latest_status()
    assert st.mode_name == "RUNNING", st.last_error
    assert st.chunks_accepted == 1
    vx = [m.vx for m in robot.loco_cmds]
    assert max(vx) == pytest.approx(spec.LocomotionVelocity().vx_forward_m_s, abs=1e-6)
    assert all(v >= -1e-9 for v in vx)
    with RobotModel() as model:
        T0, T1 = model.fk(q0)["left_ee"], model.fk(robot.q)["left_ee"]
    moved = T1[:3, 3] - T0[:3, 3]
    np.testing.assert_allclose(moved, 0.05 * T0[:3, 0], atol=2e-3)
    # The right arm did not move.
    np.testing.assert_allclose(robot.q[22:29], q0[22:29], atol=1e-6)


def test_hold_when_chunks_stop_then_resume(rig):
    proc, robot = rig
    robot.step(2)
    walk = np.zeros((50, 18), np.float32)
    walk[:, spec.LOCOMOTION.start] = 1
    for k in range(10):  # a policy at 20 Hz for 0.5 s
        robot.publish_chunk(walk, seq=k + 1)
        robot.step(25)
    assert robot.latest_status().mode_name == "RUNNING"
    t_last = robot.t_us
    robot.step(60)  # 120 ms without chunks
    st = robot.latest_status()
    assert st.mode_name == "HOLD"
    hold_t = next(m.timestamp_us for m in robot.loco_cmds if m.timestamp_us > t_last and m.vx == 0.0)
    assert hold_t - t_last <= 102_000
    assert all(m.vx == 0.0 for m in robot.loco_cmds if m.timestamp_us >= hold_t)
    robot.publish_chunk(walk, seq=11)
    robot.step(5)
    assert robot.latest_status().mode_name == "RUNNING"


def test_bad_messages_are_rejected_counted_and_survived(rig):
    proc, robot = rig
    robot.step(3)
    good = np.zeros((50, 18), np.float32)
    robot.publish_chunk(good, seq=10)
    robot.step(2)
    # Chunks are latest-wins: one per clock step, so the control thread sees each of them.
    robot.publish_chunk(good, seq=10)  # stale (same seq)
    robot.step(1)
    nan = good.copy()
    nan[3, 2] = np.nan
    robot.publish_chunk(nan, seq=11)  # non-finite
    robot.step(1)
    robot.publish_chunk(good[:20], seq=12)  # wrong length
    robot.step(1)
    robot.publish_chunk(np.zeros((50, 17), np.float32), seq=13)  # wrong width
    far = good.copy()
    far[0, 6] = 0.5
    robot.publish_chunk(far, seq=14)  # 0.5 m in one step
    robot.step(1)
    bins = good.copy()
    bins[0, 12] = 0.5
    robot.publish_chunk(bins, seq=15)  # not a bin value
    robot.step(1)
    ch = robot.ch
    for name in ("action_chunk", "robot_state", "operator_command", "sim_clock"):
        robot.lc.publish(ch[name], b"\x00garbage")  # undecodable
    bad_state = state_message(robot.t_us + 1, q=np.full(29, np.nan))
    robot.lc.publish(ch["robot_state"], bad_state.encode())
    op = egolcm.operator_command_t()
    op.command = 42
    robot.lc.publish(ch["operator_command"], op.encode())
    robot.step(30)
    st = robot.latest_status()
    assert st.chunks_accepted == 1
    assert st.reject_stale == 1
    assert st.reject_nonfinite == 1
    assert st.reject_shape == 2
    assert st.reject_bounds == 2
    assert st.messages_rejected >= 6  # 4 undecodable + NaN state + unknown operator command
    assert proc.alive()
    robot.publish_chunk(good, seq=20)
    robot.step(5)
    assert robot.latest_status().chunks_accepted == 2


def test_newest_error_wins_with_a_growing_error_count(rig):
    """Issue 8 §3.6: once the control thread had reported an error of its own (even a routine
    RUNNING -> HOLD), last_error kept that text for ever and hid every later rejection. The newest
    error wins, and error_count (one per error, any thread) tells a new error from an old one;
    why the controller holds stays in mode_reason, which no error replaces.
    The sequence a new user tried: a non-unit-quaternion state, a NaN chunk, the same bad state
    again, an unknown operator command, undecodable bytes."""
    proc, robot = rig
    robot.step(3)
    good = np.zeros((50, 18), np.float32)
    robot.publish_chunk(good, seq=1)
    robot.step(60)  # RUNNING, then HOLD: no fresh chunk
    st = robot.latest_status()
    assert st.mode_name == "HOLD" and "no fresh chunk" in st.last_error, st.last_error
    assert st.mode_reason == "RUNNING -> HOLD: no fresh chunk", st.mode_reason
    held_since = st.mode_since_us
    nan = good.copy()
    nan[3, 2] = np.nan
    op = egolcm.operator_command_t()
    op.command = 42
    bad_state = state_message(robot.t_us + 1, q=robot.q, base_quat=(0.9, 0.0, 0.0, 0.0))
    steps = [
        (
            "non-unit quaternion",
            lambda: robot.lc.publish(robot.ch["robot_state"], bad_state.encode()),
            "not a unit quaternion",
        ),
        ("NaN chunk", lambda: robot.publish_chunk(nan, seq=2), "chunk seq 2 rejected"),
        (
            "the bad state again",
            lambda: robot.lc.publish(robot.ch["robot_state"], bad_state.encode()),
            "not a unit quaternion",
        ),
        (
            "unknown operator command",
            lambda: robot.lc.publish(robot.ch["operator_command"], op.encode()),
            "unknown command 42",
        ),
        ("undecodable bytes", lambda: robot.lc.publish(robot.ch["robot_state"], b"\x00garbage"), "undecodable"),
    ]
    for what, publish, text in steps:
        count, t_err = st.error_count, st.last_error_us
        publish()
        robot.step(1)
        st = robot.latest_status()
        assert text in st.last_error, f"after the {what}: last_error is {st.last_error!r}"
        assert st.error_count == count + 1, f"after the {what}: error_count {count} -> {st.error_count}"
        assert st.last_error_us >= t_err
        # the mode's own reason is not an error slot: no later error replaces it
        assert st.mode_name == "HOLD" and st.mode_reason == "RUNNING -> HOLD: no fresh chunk", (
            f"after the {what}: mode_reason is {st.mode_reason!r}"
        )
        assert st.mode_since_us == held_since
    assert proc.alive()


def test_chunk_burst_newest_wins_and_superseded_are_counted(rig):
    """Issue 8 §3.7: a burst of chunks filled the 8-slot queue to the control thread and the bridge
    dropped the newest ones, keeping older (obsolete) ones. The newest chunk supersedes every older
    one: the control thread takes only the newest, and the superseded ones are counted on the
    status channel (received = accepted + superseded when all are valid)."""
    proc, robot = rig
    robot.step(3)
    good = np.zeros((50, 18), np.float32)
    for seq in range(1, 13):  # 12 chunks while the controller waits for the next clock tick
        robot.publish_chunk(good, seq=seq)
    robot.drain(300)  # let the receive thread take them all
    robot.step(3)
    st = robot.latest_status()
    assert st.chunks_received == 12
    assert st.chunks_accepted == 1
    assert st.active_chunk_seq == 12, "the newest chunk of the burst must be the one executed"
    assert st.chunks_superseded == 11
    assert st.chunks_rejected == 0
    assert st.queue_drops == 0
    assert st.mode_name == "RUNNING"
    assert proc.alive()


def test_chunk_with_negative_or_huge_sizes_is_rejected_not_fatal(rig):
    """Review: the generated decoder resizes to num_steps before any check, so a chunk declaring
    num_steps = -1 threw std::length_error out of the LCM callback and killed the controller (and
    a huge one would allocate gigabytes). Sizes are checked on the wire before decoding."""
    proc, robot = rig
    robot.step(3)
    import struct

    base = chunk_message(np.zeros((0, 18), np.float32), seq=1, obs_timestamp_us=robot.t_us).encode()
    at = 8 + 3 * 8 + 4  # type hash, seq, obs and publish stamps, step period
    for n, d in ((-1, 18), (-5, 0), (2**31 - 1, 0), (2**31 - 1, 18), (3, -7)):
        raw = base[:at] + struct.pack(">ii", n, d) + base[at + 8 :]  # sizes only: no action data
        robot.lc.publish(robot.ch["action_chunk"], raw)
    # String lengths of 0 or < 0: the generated decoder assigns length - 1 chars (std::length_error).
    good = chunk_message(np.zeros((50, 18), np.float32), seq=1, obs_timestamp_us=robot.t_us).encode()
    at_policy = at + 8 + 50 * 18 * 4 + 4
    for n in (0, -3):
        robot.lc.publish(robot.ch["action_chunk"], good[:at_policy] + struct.pack(">i", n) + good[at_policy + 4 :])
    op = egolcm.operator_command_t()
    op.command = 2
    raw = op.encode()
    at_reason = 8 + 8 + 1
    robot.lc.publish(robot.ch["operator_command"], raw[:at_reason] + struct.pack(">i", -1) + raw[at_reason + 4 :])
    robot.drain(100)
    robot.step(3)
    assert proc.alive(), proc.log_tail()
    st = robot.latest_status()
    assert st.chunks_received == 5
    assert st.reject_shape == 5
    assert st.messages_rejected == 3
    assert st.mode_name == "IDLE"  # the bad HOLD was not executed
    robot.publish_chunk(np.zeros((50, 18), np.float32), seq=1)
    robot.step(3)
    assert robot.latest_status().chunks_accepted == 1


def test_operator_estop_and_reset(rig):
    proc, robot = rig
    robot.step(2)
    robot.publish_chunk(np.zeros((50, 18), np.float32), seq=1)
    robot.step(5)
    op = egolcm.operator_command_t()
    op.command = egolcm.operator_command_t.ESTOP
    robot.lc.publish(robot.ch["operator_command"], op.encode())
    robot.step(3)
    st = robot.latest_status()
    assert st.mode_name == "ESTOP"
    cmd = robot.joint_cmds[-1]
    assert all(k == 0.0 for k in cmd.kp) and max(cmd.kd) > 0
    op.command = egolcm.operator_command_t.RESET
    robot.lc.publish(robot.ch["operator_command"], op.encode())
    robot.step(3)
    assert robot.latest_status().mode_name == "IDLE"


def test_wall_clock_mode_publishes_at_control_rate(tmp_path):
    """--clock wall: the loop paces itself on absolute deadlines, so every command is stamped on the
    period grid, in order; a missed deadline (a loaded machine) skips to the next one, it never bunches
    commands up. Nothing here depends on how fast the machine is: the test feeds fresh states and, like
    a 20 Hz policy, fresh chunks until it has seen what it checks (RUNNING, and commands on consecutive
    periods), however long a loaded machine takes; how many cycles it completes per second is a figure
    for `bench controller`, not a test."""
    import time

    port, suffix = free_port(), f"_W{uuid.uuid4().hex[:8]}"
    url = lcm_url(port)
    robot = LockstepRobot(url, suffix)

    seen = {"consecutive": False, "running": False, "cmds": 0, "status": 0}

    def seen_all() -> bool:  # looks at the messages that came since the last call only
        cmds, st = robot.joint_cmds, robot.status
        for a, b in zip(cmds[max(seen["cmds"] - 1, 0) :], cmds[seen["cmds"] :]):
            seen["consecutive"] |= b.timestamp_us - a.timestamp_us == PERIOD_US
        seen["running"] |= any(m.mode_name == "RUNNING" for m in st[seen["status"] :])
        seen["cmds"], seen["status"] = len(cmds), len(st)
        return len(cmds) > 20 and seen["consecutive"] and seen["running"]

    with ControllerProcess(url, suffix, clock="wall", log_dir=tmp_path) as proc:
        robot.wait_ready()  # subscribed and running (the loop publishes status from its first cycle)
        deadline = time.monotonic() + 120.0
        seq, next_chunk = 0, time.monotonic()
        while not seen_all():
            assert proc.alive(), proc.log_tail()
            assert time.monotonic() < deadline, (
                f"in 120 s: {len(robot.joint_cmds)} joint commands, modes {sorted({s.mode_name for s in robot.status})}"
            )
            robot.lc.publish(robot.ch["robot_state"], state_message(wall_us(), robot.q).encode())
            if time.monotonic() >= next_chunk:
                seq += 1
                robot.publish_chunk(np.zeros((50, 18)), seq, obs_us=wall_us())
                next_chunk = time.monotonic() + 0.05
            robot.lc.handle_timeout(5)
        robot.drain(100)
        assert proc.alive(), proc.log_tail()
    ts = np.array([m.timestamp_us for m in robot.joint_cmds])
    d = np.diff(ts)
    assert np.all(d > 0) and np.all(d % PERIOD_US == 0), "commands off the period grid or out of order"


def test_sim_clock_jump_is_rejected_unless_confirmed(rig):
    """One clock tick far ahead is rejected and counted (the clock stays); a restarted simulator's
    new time base is taken after three consecutive ticks confirm it."""
    proc, robot = rig
    robot.step(5)
    before = robot.latest_status().messages_rejected
    clk = egolcm.sim_clock_t()
    clk.timestamp_us, clk.step = robot.t_us + 10_000_000, 1  # 10 s ahead: a stray tick
    robot.lc.publish(robot.ch["sim_clock"], clk.encode())
    robot.step(30)  # lock-step goes on
    st = robot.latest_status()
    assert st.messages_rejected - before == 1
    assert st.timestamp_us < robot.t_us + 1_000_000 and "jumped" in st.last_error
    robot.t_us += 5_000_000  # a new time base:
    for _ in range(2):  # 2 ticks rejected,
        robot.t_us += PERIOD_US
        robot.lc.publish(robot.ch["robot_state"], state_message(robot.t_us, robot.q, robot.hand_q).encode())
        clk.timestamp_us = robot.t_us
        robot.lc.publish(robot.ch["sim_clock"], clk.encode())
    robot.step(5)  # the 3rd confirms it
    st = robot.latest_status()
    assert st.timestamp_us >= robot.t_us - 100_000 and st.messages_rejected - before == 3
