"""The fake G1's DDS face in-process (MuJoCo fake + DdsFace) against a second participant: state out
with CRC, the arm_sdk weight blend, bad CRC / bad weight / rt/lowcmd before ReleaseMode rejected and
counted, the LocoClient RPC; and the Python CRC (the independent one) against known vectors."""

from __future__ import annotations

import json
import random
import time

import numpy as np
import pytest

pytestmark = pytest.mark.integration
pytest.importorskip("cyclonedds", reason="cyclonedds-python is built by scripts/setup.sh")

from egohumanoid.robot.dds import unitree_types as T  # noqa: E402


def test_python_crc_known_vectors():
    assert T.crc32_mpeg2(b"123456789") == 0x0376E6E7 == T.crc32_mpeg2_reference(b"123456789")
    rng = random.Random(3)
    for _ in range(50):
        d = bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 2100)))
        assert T.crc32_mpeg2(d) == T.crc32_mpeg2_reference(d)
    assert T.lowcmd_crc(T.LowCmd_()) == 0xFE172F9F  # the C++ test's vectors (tests/cpp/test_dds_crc.cpp)
    zero = T.LowState_()
    zero.imu_state.quaternion = [0.0] * 4
    assert T.lowstate_crc(zero) == 0xD64BB04A
    assert len(T.pack_lowcmd(T.LowCmd_())) == 1000 and len(T.pack_lowstate(zero)) == 2088


@pytest.fixture
def face(lcm_netns):
    from cyclonedds.core import Policy, Qos
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    from egohumanoid.robot.dds.face import DdsFace
    from egohumanoid.sim.config import load_sim_config
    from egohumanoid.sim.fake_robot import FakeRobot
    from egohumanoid.sim.scenes import get_scene

    cfg = load_sim_config()
    scene = get_scene("empty", cfg)
    robot = FakeRobot(scene, cfg)
    f = DdsFace(robot, scene, domain_id=1, interface="lo")
    dp = DomainParticipant(1)
    q = Qos(Policy.Reliability.Reliable(0), Policy.History.KeepLast(64))
    peer = {
        "arm": DataWriter(dp, Topic(dp, "rt/arm_sdk", T.LowCmd_), qos=q),
        "low": DataWriter(dp, Topic(dp, "rt/lowcmd", T.LowCmd_), qos=q),
        "req": DataWriter(dp, Topic(dp, "rt/api/sport/request", T.Request_), qos=q),
        "resp": DataReader(dp, Topic(dp, "rt/api/sport/response", T.Response_), qos=q),
        "state": DataReader(dp, Topic(dp, "rt/lowstate", T.LowState_), qos=q),
    }
    time.sleep(0.5)  # discovery
    yield f, robot, scene, peer
    f.close()


def _poll_until(f, pred, now_us=1_000_000, timeout=5.0):
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        f.poll(now_us)
        if pred():
            return True
        time.sleep(0.01)
    return False


def _cmd(q: float, weight: float) -> T.LowCmd_:
    m = T.LowCmd_()
    for i in range(12, 29):
        c = m.motor_cmd[i]
        c.q, c.kp, c.kd = q, 60.0, 1.5
    m.motor_cmd[29].q = weight
    m.crc = T.lowcmd_crc(m)
    return m


def test_state_weight_blend_rejections_and_rpc(face):
    f, robot, scene, peer = face
    assert f.publish_state(1_234_000, 0.0)
    got = []
    t_end = time.monotonic() + 5
    while not got and time.monotonic() < t_end:
        got = peer["state"].take(N=4)
        time.sleep(0.01)
    assert got, "no LowState_"
    st = got[-1]
    assert st.crc == T.lowstate_crc(st) and st.mode_machine == 5 and st.tick == 1234
    assert np.allclose([m.q for m in st.motor_state[:29]], robot.state()["q"], atol=1e-6)

    bad = _cmd(0.3, 1.0)
    bad.crc ^= 1
    peer["arm"].write(bad)
    assert _poll_until(f, lambda: f.rejected.get("bad_crc") == 1)
    assert f.counts.get("arm_sdk", 0) == 0
    peer["arm"].write(_cmd(0.3, 1.5))  # weight outside [0, 1]
    assert _poll_until(f, lambda: f.rejected.get("arm_sdk") == 2)
    peer["low"].write(_cmd(0.3, 0.0))  # before ReleaseMode
    assert _poll_until(f, lambda: f.rejected.get("lowcmd") == 1)
    peer["arm"].write(_cmd(0.3, 0.5))
    assert _poll_until(f, lambda: f.counts.get("arm_sdk") == 1)
    assert robot.q_cmd[20] == pytest.approx(0.5 * 0.3 + 0.5 * scene.standing_q[20], abs=1e-6)
    assert robot.kp[20] == pytest.approx(0.5 * 60.0 + 0.5 * scene.default_kp[20], abs=1e-4)
    assert robot.kp[3] == 0.0  # legs: the fake's own gait

    def rpc(i, api, param):
        peer["req"].write(
            T.Request_(
                header=T.RequestHeader_(identity=T.RequestIdentity_(id=i, api_id=api)), parameter=json.dumps(param)
            )
        )
        out = []
        assert _poll_until(
            f, lambda: out.extend(r for r in peer["resp"].take(N=8)) or any(r.header.identity.id == i for r in out)
        )
        return next(r for r in out if r.header.identity.id == i)

    assert rpc(1, 7105, {"velocity": [0.2, 0, 0], "duration": 1.0}).header.status.code == 7301  # before Start
    assert rpc(2, 7101, {"data": 500}).header.status.code == 0
    assert rpc(3, 7105, {"velocity": [0.2, 0.0, 0.1], "duration": 0.5}).header.status.code == 0
    assert list(robot.base.target[:3]) == pytest.approx([0.2, 0.0, 0.1])
    h = rpc(4, 7005, {})
    assert json.loads(h.data)["data"] == pytest.approx(robot.base.pos[2])
    f.poll(1_000_000 + 600_000)  # the request's duration ran out
    assert list(robot.base.target[:3]) == [0.0, 0.0, 0.0]


def test_node_takes_its_commands_from_dds_and_ignores_lcm_ones(lcm_netns):
    """DdsSimNode on the split SimNode (in-process LCM, memq://; DDS on loopback): the LowCmd_ is
    drained with LCM, applied, and its lock-step stamp lets the step go on; the LCM joint command
    is counted as ignored, not applied; a step waits for the bridge's echo of the state."""
    from cyclonedds.core import Policy, Qos
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.pub import DataWriter
    from cyclonedds.topic import Topic

    from egohumanoid.robot.dds.node import DdsSimNode
    from egohumanoid.sim.config import load_sim_config
    from egolcm import joint_command_t, robot_state_t

    node = DdsSimNode(load_sim_config(), "empty", "memq://", "_DDSNODE", lockstep=True, duration_s=None)
    try:
        dp = DomainParticipant(1)
        arm = DataWriter(dp, Topic(dp, "rt/arm_sdk", T.LowCmd_), qos=Qos(Policy.Reliability.Reliable(0)))
        ts = node.now_us()
        jc = joint_command_t()
        jc.timestamp_us = ts
        node.link.publish(node.ch.joint_command, jc.encode())
        node.link.drain(0.0)
        assert node.lcm_commands_ignored == 1 and node.inputs.joint_cmds == 0 and node.rej.total() == 0
        assert not node.inputs.cover(ts)

        time.sleep(0.5)  # discovery
        m = _cmd(0.3, 0.5)
        m.reserve = [ts & 0xFFFFFFFF, ts >> 32, 0, 0]  # the bridge's lock-step stamp (--clock sim)
        m.crc = T.lowcmd_crc(m)
        arm.write(m)
        t_end = time.monotonic() + 5
        while not node.inputs.cover(ts) and time.monotonic() < t_end:
            node.link.drain(0.05)  # the DDS face is a source of the LCM link
        assert node.inputs.cover(ts) and node.inputs.joint_cmds == 1 and node.face.counts["arm_sdk"] == 1

        echo = robot_state_t()
        echo.timestamp_us = ts  # what the bridge forwards of LowState_(t_k)
        node.link.publish(node.ch.robot_state, echo.encode())
        node.link.drain(0.0)
        assert node.echo_ts == ts
        node.protocol.policy_absent = True  # no policy here: do not wait for chunks
        node.step()
        s = node.summary()
        assert node.robot.step_count == 1 and node.echo_timeouts == 0
        assert s["lockstep_waits"]["command_timeouts"] == 0 and s["joint_commands"] == 1
        assert s["dds"]["lcm_commands_ignored"] == 1 and s["dds"]["counts"]["arm_sdk"] == 1
    finally:
        node.close()
