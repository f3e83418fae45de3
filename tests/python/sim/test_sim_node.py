"""The simulator process alone over LCM, driven by a minimal stand-in for the controller and the
policy written in this test (the real controller is exercised in tests/integration): the
lock-step protocol, state and camera streams, following locomotion commands, rejection counts."""

from __future__ import annotations

import json
import os
import select
import subprocess
import sys
import time

import pytest
from lockstep_waits import OVERRIDES, WAIT_S

from egohumanoid.sim.config import load_sim_config
from egohumanoid.sim.scenes import model_path

lcm = pytest.importorskip("lcm")
pytest.importorskip("egolcm", reason="LCM types not generated (make build)")
pytestmark = [
    pytest.mark.skipif(not model_path(load_sim_config()).exists(), reason="robot model not generated"),
    pytest.mark.integration,
]


@pytest.fixture(scope="module")
def netns_ok():
    from egohumanoid.deploy import netns

    try:
        netns.enter_netns()
    except (OSError, FileNotFoundError, RuntimeError) as e:
        pytest.skip(f"no private network namespace for LCM ({e})")


def test_lockstep_protocol_with_a_stand_in_controller(tmp_path, netns_ok):
    from egohumanoid.transport.channels import Channels, lcm_url
    from egolcm import action_chunk_t, camera_image_t, joint_command_t, locomotion_command_t, robot_state_t, sim_clock_t

    url, ch = lcm_url(17650 + os.getpid() % 50), Channels("_SIMNODE")
    lc = lcm.LCM(url)
    states, frames, clocks = [], [], []
    last_state = {}

    def on_state(c, d):
        m = robot_state_t.decode(d)
        states.append(m.timestamp_us)
        last_state["m"] = m

    def on_frame(c, d):
        m = camera_image_t.decode(d)
        if frames and frames[-1][0] == m.seq:
            return  # a re-send while the sim waits for the chunk (retry_s): already answered, as the client does
        frames.append((m.seq, m.timestamp_us, m.width, m.height, len(m.data)))
        chunk = action_chunk_t()  # the stand-in policy answers every frame
        chunk.seq, chunk.obs_timestamp_us, chunk.publish_timestamp_us = m.seq, m.timestamp_us, m.timestamp_us
        chunk.step_period_s, chunk.num_steps, chunk.action_dim = 0.05, 50, 18
        chunk.actions = [[0.0] * 18 for _ in range(50)]
        lc.publish(ch.action_chunk, chunk.encode())

    def on_clock(c, d):
        m = sim_clock_t.decode(d)
        if clocks and clocks[-1] == m.timestamp_us:
            return  # a re-send while the sim waits: already answered
        clocks.append(m.timestamp_us)
        s = last_state["m"]
        if len(clocks) == 10:  # malformed commands: rejected, the sim goes on
            bad = joint_command_t()
            bad.q = [float("nan")] * 29
            lc.publish(ch.joint_command, bad.encode())
            lc.publish(ch.locomotion_command, b"\x00bad")
        lo = locomotion_command_t()
        lo.timestamp_us, lo.vx, lo.yaw_rate, lo.base_height = m.timestamp_us, 0.3, 0.0, 0.78
        lc.publish(ch.locomotion_command, lo.encode())
        jc = joint_command_t()
        jc.timestamp_us, jc.q, jc.hand_q = m.timestamp_us, list(s.q), list(s.hand_q)
        jc.kp = [0.0] * 12 + [200.0] * 3 + [80.0] * 14
        jc.kd = [0.0] * 12 + [5.0] * 3 + [3.0] * 14
        jc.hand_kp, jc.hand_kd = [1.5] * 14, [0.2] * 14
        lc.publish(ch.joint_command, jc.encode())

    lc.subscribe(ch.robot_state, on_state)
    lc.subscribe(ch.camera_rgb, on_frame)
    lc.subscribe(ch.sim_clock, on_clock)
    summary = tmp_path / "sim.json"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "egohumanoid.sim.node",
            "--lockstep",
            "--duration",
            "1.0",
            "--lcm-url",
            url,
            "--channel-suffix",
            "_SIMNODE",
            "--summary",
            str(summary),
            *(a for o in OVERRIDES for a in ("--set", o)),  # no wait gives up on this test's slow stand-ins
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        t0 = time.monotonic()
        while proc.poll() is None:
            assert time.monotonic() - t0 < WAIT_S, f"the sim did not finish its 500 steps in {WAIT_S:g} s"
            if select.select([lc.fileno()], [], [], 0.05)[0]:
                lc.handle()
        out = proc.communicate(timeout=60)[0]
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, out
    s = json.loads(summary.read_text())
    assert s["steps"] == 500 and s["lockstep_waits"]["command_timeouts"] == 0
    assert s["lockstep_waits"]["chunk_timeouts"] == 0 and s["chunks_seen"] == 20
    assert clocks == [1_000_000 + 2000 * k for k in range(500)], "one clock per step, 2 ms apart from 1 s"
    assert sorted(set(states)) == clocks, "a state for every step, stamped with its time"
    assert [f[0] for f in frames] == list(range(20)) and {f[2:] for f in frames} == {(224, 224, 224 * 224 * 3)}
    assert [f[1] for f in frames] == clocks[::25], "frames at 20 Hz with the step's time"
    assert s["rejected"] == {"EGO_JOINT_CMD_SIMNODE": {"nonfinite": 1}, "EGO_LOCO_CMD_SIMNODE": {"decode": 1}}
    # the base followed 0.3 m/s for 1 s behind its 0.15 s lag
    assert 0.3 * (1.0 - 0.25) < s["final_base"]["pos"][0] < 0.3
