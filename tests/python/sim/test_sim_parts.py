"""The parts of the fake robot's LCM node (sim/node.py split): pacing with an injected clock, the
bounded trajectory, command validation on a real FakeRobot, and a node whose memory does not grow
with the steps it runs (in-process LCM, memq://); the hooks the DDS face uses (a polled source
of the link, commands applied elsewhere, no LCM commands)."""

from __future__ import annotations

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from egohumanoid.sim.config import load_sim_config  # first: sets MUJOCO_GL=egl before mujoco loads
from egohumanoid.sim.pacing import Pacer  # noqa: E402
from egohumanoid.sim.scenes import model_path  # noqa: E402
from egohumanoid.sim.trajectory import COLUMNS, Trajectory  # noqa: E402

CFG = load_sim_config()
needs_model = pytest.mark.skipif(not model_path(CFG).exists(), reason="robot model not generated")


class FakeClock:
    def __init__(self):
        self.t = 100.0
        self.slept: list[float] = []

    def __call__(self) -> float:
        return self.t

    def sleep(self, s: float) -> None:
        self.slept.append(s)
        self.t += s


def test_pacer_keeps_absolute_deadlines_and_counts_resyncs():
    c = FakeClock()
    p = Pacer(0.002, resync_s=0.05, clock=c, sleep=c.sleep)
    p.start()
    c.t += 0.0005  # work took 0.5 ms: sleep the rest of the period
    p.wait()
    assert c.slept == [pytest.approx(0.0015)] and c.t == pytest.approx(100.002)
    c.t += 0.003  # 1 ms late: no sleep, no resync; the next deadline stays absolute
    p.wait()
    assert len(c.slept) == 1 and p.resyncs == 0 and p.deadline == pytest.approx(100.004)
    c.t += 0.2  # descheduled for 200 ms: re-sync instead of running fast
    p.wait()
    assert p.resyncs == 1 and p.deadline == c.t
    with pytest.raises(ValueError):
        Pacer(0.0)


def test_trajectory_keeps_the_newest_rows():
    t = Trajectory(max_rows=100)
    rows = np.arange(250 * len(COLUMNS), dtype=float).reshape(250, len(COLUMNS))
    for r in rows:
        t.add(r)
    assert t.rows == 250 and t.dropped == 150
    np.testing.assert_array_equal(t.array(), rows[-100:])
    assert Trajectory().array().shape == (0, len(COLUMNS)), "empty has the same columns as full"
    with pytest.raises(ValueError, match="13 values"):
        t.add(np.zeros(15))


@pytest.fixture()
def node():
    pytest.importorskip("lcm")
    pytest.importorskip("egolcm", reason="LCM types not generated (make build)")
    if not model_path(CFG).exists():
        pytest.skip("robot model not generated")
    from egohumanoid.sim.sim_node import SimNode

    n = SimNode(CFG, "empty", "memq://", "_PARTS", lockstep=True, duration_s=None)
    yield n
    n.close()


def _joint_command(node, ts, **change):
    from egolcm import joint_command_t

    s = node.robot.state()
    m = joint_command_t()
    m.timestamp_us, m.q, m.hand_q = ts, s["q"].tolist(), s["hand_q"].tolist()
    m.kp, m.kd = [0.0] * 12 + [100.0] * 17, [0.0] * 12 + [2.0] * 17
    m.hand_kp, m.hand_kd = [1.0] * 14, [0.1] * 14
    for k, v in change.items():
        setattr(m, k, v)
    return m.encode()


def test_commands_are_validated_counted_and_applied(node):
    ch = node.ch.joint_command
    now = node.now_us()
    node.inputs.on_joint(ch, b"\x00bad")
    node.inputs.on_joint(ch, _joint_command(node, now, kp=[-1.0] * 29))
    node.inputs.on_joint(ch, _joint_command(node, now + 2000))  # lock-step: after this step
    node.inputs.on_joint(ch, _joint_command(node, now, dq=[1e3] + [0.0] * 28))
    node.inputs.on_joint(ch, _joint_command(node, now))
    node.inputs.on_joint(ch, _joint_command(node, now - 2000))  # older than the accepted one
    assert node.rej.as_dict()[ch] == {"decode": 1, "range": 3, "stale": 1}
    assert node.inputs.joint_cmds == 1 and node.inputs.last_jc_ts == now and not node.inputs.cover(now)


def test_a_long_run_holds_no_growing_list(node):
    """Statistics stream into bounded summaries: nothing in the node grows with the step count
    (step times, render times and the trajectory used to be lists of every sample)."""
    from egolcm import locomotion_command_t

    node.protocol.policy_absent = True  # no policy in this test: do not wait for chunks
    steps = 300
    for _ in range(steps):  # play the controller: both commands for each step
        ts = node.now_us()
        node.inputs.on_joint(node.ch.joint_command, _joint_command(node, ts))
        lo = locomotion_command_t()
        lo.timestamp_us, lo.base_height = ts, CFG.base.standing_height_m
        node.inputs.on_loco(node.ch.locomotion_command, lo.encode())
        node.step()
    assert node.robot.step_count == steps and node.rej.total() == 0
    assert node.protocol.waits["command_timeouts"] == 0
    summ = node.summary()
    assert summ["step_us"]["n"] == steps and summ["render_ms"]["n"] == steps // CFG.camera_every_n_steps
    assert node.trajectory().shape == (steps // 10, len(COLUMNS))

    def sized(obj, seen=None, depth=0):
        seen = seen if seen is not None else set()
        if id(obj) in seen or depth > 2:
            return
        seen.add(id(obj))
        for name, v in vars(obj).items():
            if isinstance(v, (list, dict)) and len(v) >= steps // CFG.camera_every_n_steps:
                yield f"{type(obj).__name__}.{name}", len(v)
            if (
                hasattr(v, "__dict__")
                and type(v).__module__.startswith("egohumanoid.sim.")
                and not type(v).__module__.endswith(("fake_robot", "scenes", "camera"))
            ):
                yield from sized(v, seen, depth + 1)

    assert list(sized(node)) == []


def test_link_drains_its_added_sources_with_lcm():
    """A source (the DDS face's readers) is polled by every drain: at once, and through a wait
    until it has something; LCM messages are still handled with it."""
    pytest.importorskip("lcm")
    pytest.importorskip("egolcm", reason="LCM types not generated (make build)")
    from egohumanoid.sim.link import SimLink

    link = SimLink("memq://", "_SRC")
    polls, ready_after, handled = [], 5, []

    def source() -> bool:
        polls.append(1)
        return len(polls) == ready_after

    link.add_source(source)
    assert not link.drain(0.0) and len(polls) == 1
    assert link.drain(5.0), "the wait ends when the source has something"
    assert len(polls) == ready_after + 1, "then it is polled until it has nothing more"
    assert not link.drain(0.003)
    link.subscribe("sim_clock", lambda ch, data: handled.append(data))
    link.publish_clock(1_000_000, 0)
    n = len(polls)
    assert link.drain(0.0) and len(handled) == 1 and len(polls) > n


def test_commands_applied_through_another_face_cover_the_step(node):
    now = node.now_us()
    node.inputs.applied_elsewhere(now)
    assert node.inputs.cover(now) and node.inputs.joint_cmds == 1 and node.inputs.seen_command
    assert not node.inputs.cover(now + node.dt_us)


def test_a_node_without_lcm_commands_does_not_apply_them():
    pytest.importorskip("lcm")
    pytest.importorskip("egolcm", reason="LCM types not generated (make build)")
    if not model_path(CFG).exists():
        pytest.skip("robot model not generated")
    from egohumanoid.sim.sim_node import SimNode

    for lcm_commands, applied in ((True, 1), (False, 0)):
        n = SimNode(CFG, "empty", "memq://", "_NOCMD", lockstep=True, duration_s=None, lcm_commands=lcm_commands)
        try:
            n.link.publish(n.ch.joint_command, _joint_command(n, n.now_us()))
            n.link.drain(0.0)
            assert n.inputs.joint_cmds == applied and n.rej.total() == 0
        finally:
            n.close()


def test_a_frame_waiting_for_its_chunk_is_resent_with_its_state():
    """Lock-step: while the sim waits for the chunk of a frame it re-sends the frame's robot state before
    the frame (the client pairs a frame only with the state stamped at its time, and LCM may have
    dropped that state on a loaded machine), and a frame step has a state even when states are
    published only every Nth step."""
    import dataclasses

    pytest.importorskip("lcm")
    pytest.importorskip("egolcm", reason="LCM types not generated (make build)")
    if not model_path(CFG).exists():
        pytest.skip("robot model not generated")
    from egohumanoid.sim.sim_node import SimNode
    from egolcm import camera_image_t, robot_state_t

    ls = dataclasses.replace(CFG.lockstep, startup_timeout_s=0.4, command_timeout_s=0.001, retry_s=0.05)
    phys = dataclasses.replace(CFG.physics, state_every_n_steps=7)  # 7 does not divide the camera's 25
    cfg = dataclasses.replace(CFG, lockstep=ls, physics=phys)
    n = SimNode(cfg, "empty", "memq://", "_RESEND", lockstep=True, duration_s=None)
    seen: list[tuple[str, int]] = []
    try:
        n.link.lc.subscribe(
            n.ch.robot_state, lambda ch, d: seen.append(("state", robot_state_t.decode(d).timestamp_us))
        )
        n.link.lc.subscribe(
            n.ch.camera_rgb, lambda ch, d: seen.append(("frame", camera_image_t.decode(d).timestamp_us))
        )
        n.protocol.waits["command_timeouts"] = 0
        for _ in range(2 * cfg.camera_every_n_steps):  # no policy, no controller: every wait times out
            n.inputs.seen_command = True
            n.step()
            n.protocol.policy_absent = False  # ... and is waited for again on the next frame
    finally:
        n.close()
    frames = [i for i, (kind, _) in enumerate(seen) if kind == "frame"]
    assert len(frames) >= 6, f"the chunk waits re-sent the frames: {seen[:20]}"
    for i in frames:
        assert i > 0 and seen[i - 1] == ("state", seen[i][1]), (
            f"frame at {i} not preceded by its state: {seen[i - 3 : i + 1]}"
        )
