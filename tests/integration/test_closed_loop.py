"""The closed loop with real processes: C++ controller + MuJoCo fake G1 + policy client over LCM.

Lock-step runs (the simulator's clock drives the controller and the policy) are deterministic
and faster than real time here; one short run checks the real-time path.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import select
import signal
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from egohumanoid import spec as aspec
from egohumanoid.deploy.launcher import Launcher
from egohumanoid.deploy.report import analyse_log
from egohumanoid.paths import CONFIG_DIR
from egohumanoid.policy.replay import save_actions
from egohumanoid.transport.log import read_log

pytestmark = [pytest.mark.integration, pytest.mark.slow]
START_US = 1_000_000  # config/sim.yaml lockstep.start_time_us


def _wait_sim(launcher: Launcher, timeout_s: float) -> None:
    t0 = time.monotonic()
    while not launcher.sim_done():
        launcher.check()
        if time.monotonic() - t0 > timeout_s:
            raise TimeoutError(f"simulator not done within {timeout_s} s")
        time.sleep(0.05)


def _wait_running(
    la: Launcher,
    seen: list,
    pump,
    since_us: int,
    timeout_s: float = 60.0,
    t0: float | None = None,
    what: str = "the controller did not reach RUNNING",
) -> None:
    """Pump the status listener until the controller reports RUNNING at simulated time >= ``since_us``
    [us], checking the run's processes meanwhile; fails ``timeout_s`` after ``t0`` (default: now)."""
    t0 = time.monotonic() if t0 is None else t0
    while not (seen and seen[-1].mode_name == "RUNNING" and seen[-1].timestamp_us >= since_us):
        pump()
        la.check()
        assert time.monotonic() - t0 < timeout_s, f"{what} (at {since_us} us of sim time) within {timeout_s} s"


def _run(spec, timeout_s: float = 120.0) -> dict:
    with Launcher(spec) as la:
        la.start()
        _wait_sim(la, timeout_s)
    return json.loads(la.sim_summary.read_text())


def _status_listener(spec):
    import lcm

    from egohumanoid.transport.channels import Channels
    from egolcm import controller_status_t

    lc = lcm.LCM(spec.lcm_url)
    seen: list = []
    lc.subscribe(Channels(spec.suffix).controller_status, lambda c, d: seen.append(controller_status_t.decode(d)))

    def pump(seconds: float = 0.05) -> None:
        t_end = time.monotonic() + seconds
        while time.monotonic() < t_end:
            if select.select([lc.fileno()], [], [], 0.01)[0]:
                lc.handle()

    return lc, seen, pump


def _standing_left_wrist_rotation() -> tuple[np.ndarray, np.ndarray]:
    from egohumanoid.sim.config import load_sim_config
    from egohumanoid.sim.fake_robot import FakeRobot
    from egohumanoid.sim.scenes import get_scene

    cfg = load_sim_config()
    r = FakeRobot(get_scene("empty", cfg), cfg)
    r.forward_kinematics()
    left, right = r.ee_poses_base()
    return left, right


def test_replay_wrist_reach_then_walk(run_spec, tmp_path):
    """Left wrist +10 cm along the base x over 2 s, then walk forward 1 m (bins at 0.2 m/s for 5 s)."""
    left0, right0 = _standing_left_wrist_rotation()
    n_reach, n_walk, n_hold = 40, 100, 30
    a = aspec.empty_actions(n_reach + n_walk + n_hold)
    a[:n_reach, 0:3] = left0[:3, :3].T @ np.array([0.10, 0.0, 0.0]) / n_reach  # base-frame x in the wrist frame
    a[n_reach : n_reach + n_walk, aspec.LOCOMOTION] = (1, 0, 0)
    path = save_actions(tmp_path / "reach_walk.npy", a)
    spec = run_spec(policy=f"replay:{path}", lockstep=True, duration_s=len(a) / 20 + 1.0)
    summ = _run(spec)
    commanded_left = left0[:3, 3] + [0.10, 0.0, 0.0]
    final_left = np.array(summ["final_wrists_base"]["left"]["pos"])
    final_right = np.array(summ["final_wrists_base"]["right"]["pos"])
    err = np.linalg.norm(final_left - commanded_left)
    print(f"left wrist error {err * 1e3:.1f} mm, walked {summ['final_base']['pos'][0]:.3f} m")
    assert err < 0.015, f"left wrist {final_left} vs commanded {commanded_left}: {err * 100:.2f} cm off"
    assert np.linalg.norm(final_right - right0[:3, 3]) < 0.015, "the right wrist holds its pose"
    commanded_fwd = n_walk * aspec.STEP_PERIOD_S * aspec.LocomotionVelocity().vx_forward_m_s
    fwd = summ["final_base"]["pos"][0]
    assert abs(fwd - commanded_fwd) <= 0.10 * commanded_fwd, f"walked {fwd:.3f} m of {commanded_fwd:.3f} m"
    assert abs(summ["final_base"]["pos"][1]) < 0.02 and abs(summ["final_base"]["yaw_rad"]) < 0.02
    lg = analyse_log(spec.run_dir / "lcm.log", spec.suffix)
    ctl = lg["controller"]
    assert ctl["mode_name"] == "RUNNING" and ctl["chunks_rejected"] == 0 and ctl["messages_rejected"] == 0
    assert summ["rejected_total"] == 0 and summ["lockstep_waits"]["command_timeouts"] == 0


def test_killing_the_client_holds_then_a_new_client_resumes(run_spec):
    chunk_timeout_s = yaml.safe_load((CONFIG_DIR / "controller.yaml").read_text())["timeouts"]["chunk_timeout_ms"] / 1e3
    # The sim gives up on the dead client after give_up_s of wall time (then steps on without it). Not
    # shorter: a live client that a loaded machine delays that long would be given up on too, and the
    # run would no longer be the one checked here (an early HOLD, chunk_timeouts 2).
    give_up_s = 30.0
    spec = run_spec(
        policy="scripted:walk", lockstep=True, duration_s=9.0, sim_overrides=[f"lockstep.chunk_timeout_s={give_up_s:g}"]
    )
    lc, seen, pump = _status_listener(spec)
    with Launcher(spec) as la:
        la.start()
        # 300 s: only a run that never gets there waits it out (an idle machine: seconds)
        _wait_running(la, seen, pump, START_US + 2_000_000, timeout_s=300, what="never reached 2 s of RUNNING")
        la.kill("client", signal.SIGKILL)
        t_kill = time.monotonic()
        while not (seen and seen[-1].mode_name == "HOLD"):
            pump()
            la.check()
            assert time.monotonic() - t_kill < give_up_s + 90, "the controller never went to HOLD after the client died"
        t_hold_seen = seen[-1].timestamp_us
        while seen[-1].timestamp_us < t_hold_seen + 300_000:  # stay in HOLD a while (sim time)
            pump()
            la.check()
        # Without the policy the sim no longer waits for chunks: pause it while the new client starts (until
        # its "ready" line), so the run cannot end before the new client is there, however slow its start.
        sim = la.procs["sim"]
        os.killpg(sim.pid, signal.SIGSTOP)
        try:
            la.restart_client()
        finally:
            os.killpg(sim.pid, signal.SIGCONT)
        _wait_running(
            la,
            seen,
            pump,
            t_hold_seen + 1,
            timeout_s=90,
            what="the controller did not resume RUNNING with a new client",
        )
        _wait_sim(la, 120)
    summ = json.loads(la.sim_summary.read_text())
    # From the recorded log: the last chunk of the first client, the first HOLD status, loco commands.
    chunks, statuses, loco = [], [], []
    for key, _, m in read_log(
        spec.run_dir / "lcm.log", spec.suffix, ("action_chunk", "controller_status", "locomotion_command")
    ):
        if m is None:
            continue
        (chunks if key == "action_chunk" else statuses if key == "controller_status" else loco).append(m)
    hold = next(s for s in statuses if s.mode_name == "HOLD")
    resume = next(s for s in statuses if s.mode_name == "RUNNING" and s.timestamp_us > hold.timestamp_us)
    last_before = max(c.obs_timestamp_us for c in chunks if c.obs_timestamp_us < hold.timestamp_us)
    first_zero = next(m for m in loco if m.timestamp_us > last_before and m.vx == 0 and m.vy == 0 and m.yaw_rate == 0)
    t_hold = (first_zero.timestamp_us - last_before) / 1e6
    print(
        f"zero velocity {t_hold * 1e3:.0f} ms (sim time) after the last chunk's observation; HOLD reported at "
        f"+{(hold.timestamp_us - last_before) / 1e3:.0f} ms"
    )
    assert t_hold <= chunk_timeout_s + 0.005, f"HOLD {t_hold * 1e3:.0f} ms after the last chunk"
    assert t_hold <= 0.1, f"HOLD must come within 100 ms of simulated time, took {t_hold * 1e3:.0f} ms"
    assert hold.timestamp_us - first_zero.timestamp_us <= 20_000, "status (50 Hz) reports the HOLD"
    in_hold = [m for m in loco if first_zero.timestamp_us <= m.timestamp_us < resume.timestamp_us - 20_000]
    assert len(in_hold) > 100 and all(m.vx == 0 and m.vy == 0 and m.yaw_rate == 0 for m in in_hold), (
        "zero velocity commands throughout HOLD"
    )
    walking_before = [m.vx for m in loco if last_before - 500_000 < m.timestamp_us < last_before]
    assert max(walking_before) > 0.15, "the robot was walking when the client died"
    q = summ["final_base"]["quat_wxyz"]
    assert abs(q[1]) < 1e-9 and abs(q[2]) < 1e-9 and summ["final_base"]["pos"][2] > 0.6, "upright"
    assert summ["lockstep_waits"]["chunk_timeouts"] == 1


def _commands(spec) -> dict[str, list[tuple]]:
    """Joint and locomotion commands from the log, every field (seq included: the control thread
    numbers the commands, so the numbering is deterministic too)."""
    out: dict[str, list[tuple]] = {"joint_command": [], "locomotion_command": []}
    for key, _, m in read_log(spec.run_dir / "lcm.log", spec.suffix, tuple(out)):
        assert m is not None
        out[key].append(
            tuple(tuple(v) if isinstance(v, list) else v for f, v in ((f, getattr(m, f)) for f in m.__slots__))
        )
    return out


def test_two_lockstep_runs_record_the_same_commands(run_spec):
    specs = [run_spec(policy="scripted:demo", lockstep=True, duration_s=3.0) for _ in range(2)]
    for s in specs:
        _run(s)
    a, b = (_commands(s) for s in specs)
    n = int(round(3.0 / 0.002))
    for key in a:
        assert len(a[key]) == len(b[key]) == n, f"{key}: {len(a[key])} and {len(b[key])} recorded, {n} expected"
        diff = [i for i, (x, y) in enumerate(zip(a[key], b[key])) if x != y]
        assert not diff, f"{key}: {len(diff)} of {n} commands differ (first at step {diff[0]})"

    # and the same policy outputs and robot states (the sim may re-send a state while it waits: one per time)
    def chunks_and_states(spec):
        chunks, states = [], {}
        for key, _, m in read_log(spec.run_dir / "lcm.log", spec.suffix, ("action_chunk", "robot_state")):
            if key == "action_chunk":
                chunks.append(
                    (
                        m.seq,
                        m.obs_timestamp_us,
                        m.publish_timestamp_us,
                        m.policy,
                        np.asarray(m.actions, np.float32).tobytes(),
                    )
                )  # not inference_ms (wall time)
            else:
                states.setdefault(
                    m.timestamp_us,
                    (m.seq, *(tuple(getattr(m, f)) for f in ("q", "dq", "tau", "hand_q", "base_pos", "base_quat"))),
                )
        return chunks, states

    (ca, sa), (cb, sb) = (chunks_and_states(s) for s in specs)
    assert len(ca) == 60 and ca == cb, "the policy's chunks differ between the runs"
    assert len(sa) == n and sa == sb, "the robot states differ between the runs"
    moving = {m[2] for m in a["locomotion_command"]}  # vx (fields: timestamp_us, seq, vx, ...)
    assert len(moving) > 10, "the compared run moves (not a trivially constant command stream)"


def _publish_malformed(spec, seen, pump) -> None:
    """One or more bad messages on every input channel of the controller, the sim and the client."""
    import lcm

    from egohumanoid.transport.channels import Channels
    from egolcm import (
        action_chunk_t,
        camera_image_t,
        joint_command_t,
        locomotion_command_t,
        operator_command_t,
        robot_state_t,
        sim_clock_t,
    )

    ch = Channels(spec.suffix)
    lc = lcm.LCM(spec.lcm_url)
    garbage = b"\x00\x01garbage"
    for name in (
        ch.joint_command,
        ch.locomotion_command,
        ch.action_chunk,
        ch.robot_state,
        ch.operator_command,
        ch.sim_clock,
        ch.camera_rgb,
        ch.camera_depth,
    ):
        lc.publish(name, garbage)
    jc = joint_command_t()
    jc.q = [float("nan")] * 29
    lc.publish(ch.joint_command, jc.encode())
    jc = joint_command_t()
    jc.kp = [1e6] * 29
    lc.publish(ch.joint_command, jc.encode())
    jc = joint_command_t()
    jc.dq = [0.0] * 28 + [1e4]  # velocity feed-forward far beyond any joint's
    lc.publish(ch.joint_command, jc.encode())
    jc = joint_command_t()
    jc.q = [0.0] * 15 + [10.0] + [0.0] * 13  # left shoulder pitch far outside its limits
    lc.publish(ch.joint_command, jc.encode())
    loco = locomotion_command_t()
    loco.vx, loco.base_height = float("nan"), 0.75
    lc.publish(ch.locomotion_command, loco.encode())
    loco = locomotion_command_t()
    loco.vx, loco.base_height = 100.0, 0.75
    lc.publish(ch.locomotion_command, loco.encode())
    now = seen[-1].timestamp_us - 7_000  # never a frame time (frames are 50 ms apart from 1 s)
    # well-formed commands stamped in the future (would satisfy every later lock-step wait) or out of order
    jc = joint_command_t()
    jc.timestamp_us, jc.q = 10**15, [0.0] * 29
    lc.publish(ch.joint_command, jc.encode())
    loco = locomotion_command_t()
    loco.timestamp_us, loco.base_height = now - 500_000, 0.75
    lc.publish(ch.locomotion_command, loco.encode())

    def chunk(steps=50, dim=18, fill=0.0):
        c = action_chunk_t()
        c.seq, c.obs_timestamp_us, c.publish_timestamp_us = 10**12, now, now
        c.step_period_s, c.num_steps, c.action_dim = 0.05, steps, dim
        c.actions = [[fill] * dim for _ in range(steps)]
        c.policy = "malformed"
        return c

    def after_some_cycles() -> None:
        """Chunks are latest-wins: let the control thread take one before the next is sent."""
        t, t_end = seen[-1].timestamp_us, time.monotonic() + 30
        while seen[-1].timestamp_us < t + 40_000:
            pump(0.01)
            assert time.monotonic() < t_end, "no controller status for 30 s"

    lc.publish(ch.action_chunk, chunk(fill=float("nan")).encode())
    after_some_cycles()
    lc.publish(ch.action_chunk, chunk(steps=3).encode())
    after_some_cycles()
    lc.publish(ch.action_chunk, chunk(fill=0.5).encode())  # 0.5 m per step: beyond the bounds (bins too)
    after_some_cycles()
    st = robot_state_t()
    st.timestamp_us, st.q, st.base_quat = now, [float("nan")] * 29, [1.0, 0, 0, 0]
    lc.publish(ch.robot_state, st.encode())
    op = operator_command_t()
    op.timestamp_us, op.command, op.reason = now, 99, "malformed"
    lc.publish(ch.operator_command, op.encode())
    st = robot_state_t()  # out of range: not a unit quaternion
    st.timestamp_us, st.base_quat = now, [0.0, 0, 0, 0]
    lc.publish(ch.robot_state, st.encode())
    st = robot_state_t()  # out of range: a timestamp <= 0
    st.timestamp_us, st.base_quat = 0, [1.0, 0, 0, 0]
    lc.publish(ch.robot_state, st.encode())
    c = chunk()  # stale: computed from an observation older than the current
    c.seq, c.obs_timestamp_us = 1, now - 1_000_000
    lc.publish(ch.action_chunk, c.encode())
    after_some_cycles()
    for t in (-5, now - 1_000_000):  # a negative and a backwards sim clock
        clk = sim_clock_t()
        clk.timestamp_us, clk.step = t, 0
        lc.publish(ch.sim_clock, clk.encode())
    img = camera_image_t()
    img.timestamp_us, img.seq, img.width, img.height, img.encoding = now, 10**9, 10, 10, "rgb8"
    img.size, img.data = 7, b"\x00" * 7
    lc.publish(ch.camera_rgb, img.encode())
    img = camera_image_t()  # right size, wrong encoding on the RGB channel
    img.timestamp_us, img.seq, img.width, img.height, img.encoding = now, 10**9, 224, 224, "bgr8"
    img.size, img.data = 224 * 224 * 3, bytes(224 * 224 * 3)
    lc.publish(ch.camera_rgb, img.encode())
    img = camera_image_t()  # depth: the byte count of an RGB image
    img.timestamp_us, img.seq, img.width, img.height, img.encoding = now, 10**9, 224, 224, "depth32f"
    img.size, img.data = 224 * 224 * 3, bytes(224 * 224 * 3)
    lc.publish(ch.camera_depth, img.encode())


def test_malformed_messages_on_every_input_are_rejected_and_counted(run_spec):
    spec = run_spec(policy="scripted:walk", lockstep=True, duration_s=4.0)
    lc, seen, pump = _status_listener(spec)
    with Launcher(spec) as la:
        la.start()
        _wait_running(la, seen, pump, START_US + 1_500_000)
        before = seen[-1]
        _publish_malformed(spec, seen, pump)
        _wait_sim(la, 60)
        la.check()  # everyone still alive: the run went on
    summ = json.loads(la.sim_summary.read_text())
    rj = summ["rejected"]
    assert rj[f"EGO_JOINT_CMD{spec.suffix}"] == {"decode": 1, "nonfinite": 1, "range": 4}
    assert rj[f"EGO_LOCO_CMD{spec.suffix}"] == {"decode": 1, "nonfinite": 1, "range": 1, "stale": 1}
    client = json.loads((spec.run_dir / "client_summary.json").read_text())
    assert client["rejected"][f"EGO_CAMERA_RGB{spec.suffix}"] == {"decode": 1, "size": 1, "encoding": 1}
    assert client["rejected"][f"EGO_CAMERA_DEPTH{spec.suffix}"] == {"decode": 1, "size": 1}
    assert client["rejected"][f"EGO_ROBOT_STATE{spec.suffix}"] == {"decode": 1, "nonfinite": 1, "range": 2}
    lg = analyse_log(spec.run_dir / "lcm.log", spec.suffix)
    after = lg["controller"]
    # controller: state (garbage, NaN, zero quaternion, timestamp 0), operator (garbage, unknown command),
    # clock (garbage, negative, backwards), chunk (garbage); chunks: NaN, shape, bounds, stale
    assert after["messages_rejected"] - before.messages_rejected == 10
    # Chunks are latest-wins: a malformed chunk the policy's next chunk replaced before the control
    # thread's next cycle is counted as superseded instead of by its rule (rare: they are spaced).
    got = {
        k: after[k] - getattr(before, k) for k in ("reject_nonfinite", "reject_shape", "reject_bounds", "reject_stale")
    }
    superseded = after["chunks_superseded"] - before.chunks_superseded
    assert all(v <= 1 for v in got.values()), got
    assert sum(got.values()) + superseded >= 4, (got, superseded)
    assert after["mode_name"] == "RUNNING", "the run goes on"
    assert summ["final_base"]["pos"][0] > 0.5, "and the robot kept walking"
    assert summ["steps"] == int(round(4.0 / 0.002))
    assert summ["lockstep_waits"]["command_timeouts"] == 0


def test_realtime_run(run_spec):
    """A wall-clock run, checked for what the design guarantees on a loaded machine too: the sim paces
    itself on the wall clock and may fall behind (real-time factor < 1), the controller may drop to HOLD
    when states or chunks arrive late, but it must reach RUNNING, say why every time it holds, never
    command motion while not RUNNING, and the camera streams follow simulated time. Wall-clock figures
    (real-time factor, latency) are measured by `egohumanoid bench loop`, not asserted here."""
    spec = run_spec(policy="scripted:walk", lockstep=False, duration_s=3.0, depth=True)
    summ = _run(spec, timeout_s=180)
    print(f"real-time factor {summ['real_time_factor']:.2f} (not asserted: the machine may be loaded)")
    statuses = [
        m for _, _, m in read_log(spec.run_dir / "lcm.log", spec.suffix, ("controller_status",)) if m is not None
    ]
    modes = [s.mode_name for s in statuses]
    assert "RUNNING" in modes, f"the controller never ran: modes {sorted(set(modes))}"
    for prev, cur in zip(statuses, statuses[1:]):
        if cur.mode_name == "HOLD" and prev.mode_name != "HOLD":
            # mode_reason, not last_error: on a starved machine the bridge's own errors (a queue to the
            # control thread full) come right after the HOLD they cause and are the newest error
            assert cur.mode_reason.startswith("RUNNING -> HOLD: "), (
                f"a HOLD at {cur.timestamp_us} us without its reason: {cur.mode_reason!r} (last error {cur.last_error!r})"
            )
            assert prev.timestamp_us < cur.mode_since_us <= cur.timestamp_us
    # the sim renders a frame every 50 ms of simulated time, whatever the wall clock did; the recorder keeps them
    from egohumanoid.sim.config import load_sim_config

    every = load_sim_config().camera_every_n_steps
    n_frames = summ["camera_frames"]
    assert n_frames == -(-summ["steps"] // every), (n_frames, summ["steps"], every)
    lg = analyse_log(spec.run_dir / "lcm.log", spec.suffix)
    assert lg["messages"]["camera_rgb"] >= 0.9 * n_frames
    depth = [m for k, _, m in read_log(spec.run_dir / "lcm.log", spec.suffix, ("camera_depth",))]
    assert len(depth) >= 0.9 * n_frames and depth[0].encoding == "depth32f" and depth[0].size == 224 * 224 * 4
    assert lg["messages"]["robot_state"] >= 0.9 * summ["steps"]
    # the walk policy's chunks made the controller command forward motion (how far it ramps depends
    # on how long a loaded machine let it stay RUNNING), and the base followed it
    loco = [m for _, _, m in read_log(spec.run_dir / "lcm.log", spec.suffix, ("locomotion_command",)) if m is not None]
    assert max(m.vx for m in loco) > 0.0 and min(m.vx for m in loco) >= 0.0
    assert summ["final_base"]["pos"][0] > 0.0
    lat = lg["camera_to_first_joint_command_ms"]
    assert 0 < lat["p50"] <= lat["p99"], lat


def test_scripted_grasp_lifts_the_box(run_spec):
    spec = run_spec(scene="table", policy="scripted:grasp", lockstep=True, duration_s=7.5)
    summ = _run(spec)
    assert [e["event"] for e in summ["grasp_events"]] == ["attach"] and summ["holding"]["left"] == "bottle"
    lift = summ["objects_world"]["bottle"][2] - summ["initial_objects_world"]["bottle"][2]
    assert lift > 0.08, f"the box rose {lift * 100:.1f} cm (commanded 10 cm)"


def test_a_dying_process_is_named_with_the_tail_of_its_log(run_spec, tmp_path):
    from egohumanoid.deploy.launcher import ProcessDied

    bad = tmp_path / "controller.yaml"
    bad.write_text("loop:\n  rate_hz: 500.0\n  rat_hz: 1\n")
    spec = run_spec(policy="scripted:walk", lockstep=True, duration_s=2.0, controller_config=bad)
    with pytest.raises(ProcessDied) as e, Launcher(spec) as la:
        la.start()
        _wait_sim(la, 30)
    assert e.value.name == "controller" and e.value.rc != 0
    assert "rat_hz" in e.value.tail, e.value.tail
    assert all(p.poll() is not None for p in la.procs.values()), "every process is stopped"


def test_chunks_further_apart_than_the_controllers_timeout_are_paired_or_refused(run_spec, tmp_path):
    """A client inferring on every 3rd frame (150 ms apart) with the 90 ms chunk timeout would leave the
    robot in HOLD between chunks. With the default config/controller.yaml the run gets a copy with the
    timeout raised (as eval does, said on stderr); a config the user gave is refused before any process
    starts, saying what to set; a config with the timeout raised is accepted as it is."""

    from egohumanoid.native.controller_config import config_for_chunk_every

    spec = run_spec(policy="scripted:walk", lockstep=True, duration_s=1.0, chunk_every_n_frames=3)
    Launcher(spec)  # nothing started
    assert spec.controller_config == (spec.run_dir / "config" / "controller.yaml").resolve()
    assert yaml.safe_load(spec.controller_config.read_text())["timeouts"]["chunk_timeout_ms"] == 190.0
    mine = tmp_path / "mine.yaml"
    mine.write_text((CONFIG_DIR / "controller.yaml").read_text())
    bad = run_spec(policy="scripted:walk", lockstep=True, duration_s=1.0, chunk_every_n_frames=3)
    bad.controller_config = mine
    with pytest.raises(ValueError, match=r"would HOLD between chunks; set it to at least 190 ms"):
        Launcher(bad)
    ok = run_spec(policy="scripted:walk", lockstep=True, duration_s=1.0, chunk_every_n_frames=3)
    ok.controller_config = config_for_chunk_every(3, tmp_path / "cfg")
    Launcher(ok)
    assert ok.controller_config == (tmp_path / "cfg" / "controller.yaml").resolve()


def test_run_cli_writes_report_and_plot(run_spec, tmp_path):
    import subprocess
    import sys

    out = tmp_path / "cli"
    port = 17690 + (hash(str(tmp_path)) % 9)
    a = aspec.empty_actions(20)
    a[:, 2] = 0.001  # left palm 2 cm along its z
    save_actions(tmp_path / "up.csv", a)
    # relative --record and replay paths, from another working directory (the children run in the repo root)
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "egohumanoid.cli",
            "run",
            "--policy",
            "replay:up.csv",
            "--lockstep",
            "--duration",
            "1.5",
            "--record",
            "cli",
            "--json",
            "--port",
            str(port),
            "--channel-suffix",
            "_CLI",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    rep = json.loads(r.stdout)
    assert rep["run"]["policy"] == f"replay:{tmp_path / 'up.csv'}" and rep["client"][0]["chunks"] == 30
    assert rep == json.loads((out / "report.json").read_text())
    assert rep["controller"]["mode_name"] == "RUNNING" and rep["final_base"]["pos"][2] > 0.6
    assert set(rep["final_wrists_base"]) == {"left", "right"} and (out / "trajectories.png").stat().st_size > 10_000
    assert (out / "lcm.log").stat().st_size > 100_000
    bad = subprocess.run(
        [sys.executable, "-m", "egohumanoid.cli", "run", "--policy", "scripted:rech"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert bad.returncode == 2 and "did you mean 'scripted:reach'" in bad.stderr
    again = subprocess.run(
        [sys.executable, "-m", "egohumanoid.cli", "run", "--policy", "scripted:reach", "--record", str(out)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert again.returncode == 2 and "already holds a run" in again.stderr, "a run directory is never mixed"
    # a bad action file is refused before any process starts, with --duration given too
    np.save(tmp_path / "wrong.npy", np.zeros((20, 17), np.float32))
    big = aspec.empty_actions(20)
    big[5, 0] = 0.2  # 20 cm in one step: the controller would reject every chunk
    np.save(tmp_path / "big.npy", big)
    for f, msg in (
        ("wrong.npy", r"shape \(T, 18\), got \(20, 17\)"),
        ("missing.npy", "does not exist"),
        ("big.npy", r"step 5 .*max_wrist_translation_m"),
    ):
        bad = subprocess.run(
            [
                sys.executable,
                "-m",
                "egohumanoid.cli",
                "run",
                "--policy",
                f"replay:{tmp_path / f}",
                "--duration",
                "2",
                "--record",
                str(tmp_path / f"r_{f}"),
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert bad.returncode == 2 and re.search(msg, bad.stderr), (f, bad.stderr[-1000:])
        assert not (tmp_path / f"r_{f}" / "controller.log").exists(), "nothing was started"


def _children(pid: int) -> list[int]:
    """PIDs of the live (not zombie) children of ``pid``."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            st = dict(ln.split(":\t", 1) for ln in (d / "status").read_text().splitlines() if ":\t" in ln)
        except OSError:
            continue
        if st.get("PPid", "").strip() == str(pid) and not st.get("State", "").startswith("Z"):
            out.append(int(d.name))
    return out


def _alive(pids: list[int]) -> list[int]:
    live = []
    for pid in pids:
        try:
            state = next(ln for ln in Path(f"/proc/{pid}/status").read_text().splitlines() if ln.startswith("State:"))
        except (OSError, StopIteration):
            continue
        if "Z" not in state.split(":", 1)[1].split()[0]:
            live.append(pid)
    return live


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_interrupting_or_killing_the_launcher_leaves_no_process(run_spec, tmp_path, sig):
    """Ctrl-C (SIGINT, here to a launcher in the background, which inherits SIGINT ignored) stops every
    child and still writes the report (exit 130); a launcher killed outright takes its children along."""
    import subprocess
    import sys

    suffix = f"_SIG{os.getpid()}_{int(sig)}"
    out = tmp_path / "run"
    port = 17680 + int(sig) % 9
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "egohumanoid.cli",
            "run",
            "--policy",
            "scripted:walk",
            "--duration",
            "60",
            "--record",
            str(out),
            "--port",
            str(port),
            "--channel-suffix",
            suffix,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN),
    )
    kids: list[int] = []
    try:
        t0 = time.monotonic()
        while len(kids := _children(p.pid)) < 4:  # recorder, controller, client, sim
            assert p.poll() is None, p.stderr.read()[-2000:]
            assert time.monotonic() - t0 < 60, "the run's processes never all started"
            time.sleep(0.2)
        time.sleep(1.0)
        p.send_signal(sig)
        p.wait(timeout=30)
        t1 = time.monotonic()
        while _alive(kids) and time.monotonic() - t1 < 15:
            time.sleep(0.2)
        assert not _alive(kids), f"left running after {signal.Signals(sig).name}: {_alive(kids)}"
    finally:  # a failing run must not leave processes behind for the rest of the suite
        for pid in [p.pid] * (p.poll() is None) + _alive(kids):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
    if sig == signal.SIGINT:
        assert p.returncode == 130, p.stderr.read()[-2000:]
        assert "interrupted" in p.stderr.read() and json.loads((out / "report.json").read_text())["run"]["interrupted"]


def test_a_sim_clock_jumping_ahead_is_rejected_and_the_run_goes_on(run_spec):
    """One well-formed sim clock message 100 ms ahead (beyond controller.yaml's max_clock_jump_ms) is
    rejected and counted; the controller's clock stays on the sim's real ticks, so the run goes on
    without a HOLD: one joint command per 2 ms tick, every one on the sim's grid (a controller that
    took the jump would stamp its commands 100 ms ahead). How long the sim waited for commands is
    wall-clock time, not asserted."""
    max_jump_ms = yaml.safe_load((CONFIG_DIR / "controller.yaml").read_text())["timeouts"]["max_clock_jump_ms"]
    assert max_jump_ms < 100.0, "the 100 ms jump below must exceed the configured limit"
    import lcm

    from egohumanoid.transport.channels import Channels
    from egolcm import sim_clock_t

    spec = run_spec(policy="scripted:walk", lockstep=True, duration_s=3.0)
    lc, seen, pump = _status_listener(spec)
    with Launcher(spec) as la:
        la.start()
        _wait_running(la, seen, pump, START_US + 1_500_000)
        before = seen[-1]
        clk = sim_clock_t()
        clk.timestamp_us, clk.step = before.timestamp_us + 100_000, 10**9  # well-formed, 100 ms ahead
        lcm.LCM(spec.lcm_url).publish(Channels(spec.suffix).sim_clock, clk.encode())
        _wait_sim(la, 60)
    summ = json.loads(la.sim_summary.read_text())
    ctl = analyse_log(spec.run_dir / "lcm.log", spec.suffix)
    ts = np.array([m.timestamp_us for k, _, m in read_log(spec.run_dir / "lcm.log", spec.suffix, ("joint_command",))])
    assert len(ts) == summ["steps"] and np.all(np.diff(ts) == 2000), "commands off the sim's 2 ms grid"
    assert ts[-1] <= START_US + summ["steps"] * 2000
    assert ctl["controller"]["messages_rejected"] - before.messages_rejected == 1
    assert [m["mode"] for m in ctl["mode_changes"]] == ["IDLE", "RUNNING"], ctl["mode_changes"]
    assert ctl["mode_changes"][1]["reason"] == "IDLE -> RUNNING: start", ctl["mode_changes"]


def test_bench_loop_reports_every_figure(run_spec):
    """`egohumanoid bench loop --json` (short): one JSON object with the real-time factor at a 20 Hz camera, the
    camera-frame-to-first-joint-command and image latencies (p50 <= p99), the baselines; no speed assert."""
    import subprocess
    import sys

    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "egohumanoid.cli",
            "bench",
            "loop",
            "--json",
            "--duration",
            "2",
            "--lockstep-duration",
            "1",
        ],
        capture_output=True,
        text=True,
        timeout=150,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout)
    assert out["camera"]["rate_hz"] == 20.0 and (out["camera"]["width"], out["camera"]["height"]) == (224, 224)
    assert 35 <= out["camera_frames"] <= 41
    for key in ("camera_to_first_joint_command_ms", "image_message_latency_ms", "image_transport_ms", "render_ms"):
        assert 0 < out[f"{key}_p50"] <= out[f"{key}_p99"], (key, out)
    for key in ("real_time_factor", "lockstep_real_time_factor", "sim_alone_capacity_rtf"):
        assert out[key] > 0, (key, out)
    assert isinstance(out["meets_real_time_target"], bool) and out["controller_cycle_p99_us"] > 0


def test_demo_walk_walks_turns_reaches_squats_and_stands(run_spec, tmp_path):
    """`egohumanoid demo --walk` (the controller smoke run): ~1 m forward, 90 degrees left, both hands forward and back,
    squat and stand, in lock-step; checked on the run's trajectory (t, base xyz, yaw, wrists, closures)."""
    import math
    import subprocess
    import sys

    out = tmp_path / "demo"
    r = subprocess.run(
        [sys.executable, "-m", "egohumanoid.cli", "demo", "--walk", "--record", str(out), "--json"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    rep = json.loads(r.stdout)
    assert rep["controller"]["mode_name"] == "RUNNING" and rep["controller"]["chunks_rejected"] == 0
    tr = np.load(out / "trajectory.npy")
    t, z, yaw, left = tr[:, 0], tr[:, 3], tr[:, 4], tr[:, 5:8]
    assert abs(rep["final_base"]["pos"][0] - 1.0) < 0.1 and abs(rep["final_base"]["pos"][1]) < 0.05
    assert abs(rep["final_base"]["yaw_rad"] - math.pi / 2) < 0.1
    assert z.min() < z[0] - 0.12 and abs(z[-1] - z[0]) < 0.01, "squats ~15 cm and stands up again"
    assert left[:, 0].max() > left[0, 0] + 0.08 and abs(left[-1, 0] - left[0, 0]) < 0.01, "reaches and comes back"
    assert t[np.argmax(yaw > 1.5)] < t[np.argmax(z < z[0] - 0.1)], "turns before it squats"
    assert (out / "trajectories.png").stat().st_size > 10_000
