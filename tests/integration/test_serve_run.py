"""``egohumanoid run --policy openpi:ws://...`` against ``egohumanoid serve``: the remote path drives
the sim through the controller exactly like the local policy (lock-step), and a server that stalls
or dies leaves the robot in HOLD (zero velocity, no chunk from before the failure) until the client
has reconnected (real time). Loopback inside the private network namespace."""

from __future__ import annotations

import json
import select
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from lockstep_waits import sim_set_args

from egohumanoid import spec as aspec
from egohumanoid.deploy.launcher import Launcher
from egohumanoid.policy.replay import save_actions
from egohumanoid.serve.process import ServerProcess
from egohumanoid.transport.log import read_log

pytestmark = [pytest.mark.integration, pytest.mark.slow]


def _run_cli(spec, policy: str, duration_s: float) -> dict:
    port = spec.lcm_url.rsplit(":", 1)[1].split("?")[0]
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "egohumanoid.cli",
            "run",
            "--policy",
            policy,
            "--lockstep",
            "--json",
            "--no-plot",
            "--duration",
            str(duration_s),
            "--record",
            str(spec.run_dir),
            "--port",
            port,
            "--channel-suffix",
            spec.suffix,
            *sim_set_args(),  # the waits give up only on a dead process: the runs compared are lock-step
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def _recorded(spec) -> dict[str, list]:
    out: dict[str, list] = {"joint_command": [], "locomotion_command": [], "action_chunk": []}
    for key, _, m in read_log(spec.run_dir / "lcm.log", spec.suffix, tuple(out)):
        assert m is not None
        if key == "action_chunk":  # not the policy's name (it differs) nor inference_ms (wall time)
            out[key].append(
                (m.seq, m.obs_timestamp_us, m.publish_timestamp_us, np.asarray(m.actions, np.float32).tobytes())
            )
        else:
            out[key].append(tuple(tuple(v) if isinstance(v, list) else v for v in (getattr(m, f) for f in m.__slots__)))
    return out


def test_remote_scripted_demo_reproduces_the_local_run_in_lockstep(run_spec, tmp_path):
    duration = 3.0
    local, remote = run_spec(), run_spec()
    rep_local = _run_cli(local, "scripted:demo", duration)
    with ServerProcess("scripted:demo", tmp_path / "serve.log") as server:
        # lock-step has no real-time deadline: the client's wall-clock timeouts (0.5 s reply, 1 s connect
        # in config/policy.yaml) must not drop a slow reply on a loaded machine and change the run
        slow_ok = "?reply_timeout_s=300&connect_timeout_s=300"
        rep_remote = _run_cli(remote, f"openpi:{server.url}{slow_ok}", duration)
    a, b = _recorded(local), _recorded(remote)
    n = int(round(duration / 0.002))
    for key in ("joint_command", "locomotion_command"):
        assert len(a[key]) == len(b[key]) == n, f"{key}: {len(a[key])} and {len(b[key])} recorded, {n} expected"
        diff = [i for i, (x, y) in enumerate(zip(a[key], b[key])) if x != y]
        assert not diff, f"{key}: {len(diff)} of {n} commands differ (first at step {diff[0]})"
    assert len(a["action_chunk"]) == 60 and a["action_chunk"] == b["action_chunk"], "the chunks differ"
    assert len({m[2] for m in a["locomotion_command"]}) > 10, "the compared run moves"
    client = rep_remote["client"][0]
    assert client["policy"] == f"openpi:{server.url}" and client["policy_unavailable"] == 0
    assert client["remote"]["replies"] == 60 and client["remote"]["connects"] == 1
    rt, srv = rep_remote["latency"]["policy_round_trip_ms"][0], rep_remote["latency"]["server_infer_ms"][0]
    assert rt["n"] == srv["n"] == 60 and rt["p50"] >= srv["p50"] > 0, (rt, srv)
    assert rep_local["latency"]["policy_round_trip_ms"] == [], "a local policy has no round trip"


def test_a_stalled_or_dead_server_holds_the_robot_until_the_client_reconnects(run_spec, tmp_path):
    walk = np.zeros((12000, aspec.ACTION_DIM), np.float32)
    walk[:, aspec.LOCOMOTION.start] = 1  # walk forward for 600 s
    path = save_actions(tmp_path / "walk.npy", walk)
    server = ServerProcess(f"replay:{path}", tmp_path / "serve.log")
    # real time by nature (a stalled server is detected by wall-clock timeouts); the bounds below are
    # generous so that a loaded machine (slow start-up, late chunks flickering RUNNING/HOLD) only slows it
    spec = run_spec(policy=f"openpi:{server.url}", lockstep=False, duration_s=600.0)
    import lcm

    from egohumanoid.transport.channels import Channels
    from egolcm import controller_status_t

    lc = lcm.LCM(spec.lcm_url)
    seen: list = []
    lc.subscribe(Channels(spec.suffix).controller_status, lambda c, d: seen.append(controller_status_t.decode(d)))

    def wait_mode(mode: str, la: Launcher, after_us: int = 0, hold_for_s: float = 0.0, timeout_s: float = 240.0) -> int:
        t0, since = time.monotonic(), None
        while True:
            if select.select([lc.fileno()], [], [], 0.02)[0]:
                lc.handle()
            la.check()
            ok = bool(seen) and seen[-1].mode_name == mode and seen[-1].timestamp_us > after_us
            since = (since or time.monotonic()) if ok else None
            if since is not None and time.monotonic() - since >= hold_for_s:
                return seen[-1].timestamp_us
            assert time.monotonic() - t0 < timeout_s, (
                f"no {mode} within {timeout_s} s (last: {seen[-1].mode_name if seen else None})"
            )

    try:
        with Launcher(spec) as la:
            la.start()
            t = wait_mode("RUNNING", la, hold_for_s=1.0)
            server.signal(signal.SIGSTOP)  # the server stalls
            t_stall = wait_mode("HOLD", la, after_us=t, hold_for_s=1.0)
            server.signal(signal.SIGCONT)
            t = wait_mode("RUNNING", la, after_us=t_stall, hold_for_s=1.0)
            server.signal(signal.SIGKILL)  # the server dies ...
            server.stop()
            t_dead = wait_mode("HOLD", la, after_us=t, hold_for_s=1.0)
            server = ServerProcess(f"replay:{path}", tmp_path / "serve2.log", port=server.port)  # ... and comes back
            wait_mode("RUNNING", la, after_us=t_dead, hold_for_s=1.0)
    finally:
        server.stop()
    summ = json.loads((spec.run_dir / "client_summary.json").read_text())
    remote = summ["remote"]
    print(
        json.dumps(
            {
                k: remote[k]
                for k in (
                    "requests",
                    "replies",
                    "connects",
                    "connect_failures",
                    "timeouts",
                    "disconnects",
                    "round_trip_ms",
                )
            }
        )
    )
    assert remote["connects"] >= 3, "connected at the start, after the stall and after the restart"
    assert remote["timeouts"] >= 1, "the stall was detected by the reply timeout"
    assert remote["round_trip_ms"]["max"] <= 500 + 50, "no reply older than reply_timeout_s was used"
    assert summ["policy_unavailable"] >= 2
    # From the log: zero velocity throughout HOLD. Between two consecutive HOLD statuses less than the chunk
    # timeout (90 ms) apart the controller cannot have left HOLD (that needs a chunk, then 90 ms without one),
    # so every locomotion command stamped between them was made in HOLD.
    statuses, loco = [], []
    for key, _, m in read_log(spec.run_dir / "lcm.log", spec.suffix, ("controller_status", "locomotion_command")):
        (statuses if key == "controller_status" else loco).append(m)
    ts = np.array([m.timestamp_us for m in loco])
    for t_hold in (t_stall, t_dead):
        pairs = [
            (a.timestamp_us, b.timestamp_us)
            for a, b in zip(statuses, statuses[1:])
            if a.mode_name == b.mode_name == "HOLD"
            and b.timestamp_us - a.timestamp_us < 80_000
            and t_hold - 1_000_000 <= a.timestamp_us
            and b.timestamp_us <= t_hold
        ]
        in_hold = [loco[i] for t0, t1 in pairs for i in range(*np.searchsorted(ts, [t0, t1], side="right"))]
        moving = [(m.timestamp_us, m.vx, m.vy, m.yaw_rate) for m in in_hold if (m.vx, m.vy, m.yaw_rate) != (0, 0, 0)]
        assert len(in_hold) > 100 and not moving, (
            f"zero velocity throughout HOLD: {len(moving)} of {len(in_hold)} commands move, first {moving[:1]}"
        )
    walking = [m.vx for m in loco if m.timestamp_us > t_dead]
    assert max(walking) > 0.15, "walking again after the reconnect"
