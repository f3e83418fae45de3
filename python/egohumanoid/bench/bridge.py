"""`egohumanoid bench bridge`: LCM joint command in -> DDS LowCmd_ out, through the real ego_dds_bridge.

A harness plays the controller (EGO_JOINT_CMD at --rate-hz, absolute deadlines, stamped with
CLOCK_REALTIME) and the robot (LowState_ with Unitree's CRC at 100 Hz: enough to keep the bridge
armed, and the Python CRC costs ~1 ms; locomotion off) on loopback inside a private network namespace; the bridge runs with --stamp-commands, so
every LowCmd_ carries the time of the command it came from. A receiver thread takes rt/arm_sdk and
records receive time - command time. Baseline in the same run: the same harness receiving the LCM
command itself (one LCM hop, no bridge), so the ratio isolates the bridge. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from egohumanoid.deploy import netns
from egohumanoid.paths import BUILD_DIR, REPO_ROOT


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--seconds", type=float, default=10.0, help="measured seconds (after a 1.5 s warm-up)")
    p.add_argument("--rate-hz", type=float, default=500.0, help="command rate (the controller's)")
    p.add_argument("--port", type=int, default=17620, help="LCM UDP port")
    p.add_argument("--no-netns", action="store_true")


def _stats(v: list[float]) -> dict:
    if not v:
        return {}
    a = np.asarray(v)
    return {
        "n": int(a.size),
        "p50": float(np.percentile(a, 50)),
        "p99": float(np.percentile(a, 99)),
        "max": float(a.max()),
        "mean": float(a.mean()),
    }


def measure(seconds: float, rate_hz: float, port: int) -> dict:
    import lcm
    from cyclonedds.core import Policy, Qos
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic
    from cyclonedds.util import duration

    from egohumanoid.robot.dds import unitree_types as T
    from egolcm import joint_command_t

    exe = BUILD_DIR / "bin" / "ego_dds_bridge"
    if not exe.exists():
        raise FileNotFoundError(f"{exe} not built (needs Cyclone DDS: scripts/setup.sh)")
    url = f"udpm://239.255.76.67:{port}?ttl=0"
    suffix = f"_BENCH{os.getpid()}"
    tmp = Path(tempfile.mkdtemp(prefix="bench_bridge_"))
    cfg = tmp / "bridge.yaml"
    cfg.write_text(
        json.dumps(
            {"ramp": {"soft_start_s": 0.0}, "locomotion": {"enabled": False}, "guards": {"command_timeout_ms": 5000.0}}
        )
    )
    log = open(tmp / "bridge.log", "w")  # noqa: SIM115 - a child process log, closed when the process is stopped
    bridge = subprocess.Popen(
        [
            str(exe),
            "--config",
            str(cfg),
            "--lcm-url",
            url,
            "--channel-suffix",
            suffix,
            "--stamp-commands",
            "--summary",
            str(tmp / "summary.json"),
        ],
        stdout=log,
        stderr=subprocess.STDOUT,
        cwd=REPO_ROOT,
    )
    dom = T.open_domain(1, "lo")  # noqa: F841 - keeps the domain (loopback only) for the participant
    dp = DomainParticipant(1)
    qos = Qos(Policy.Reliability.Reliable(0), Policy.History.KeepLast(64))
    w_state = DataWriter(dp, Topic(dp, "rt/lowstate", T.LowState_), qos=qos)
    r_arm = DataReader(dp, Topic(dp, "rt/arm_sdk", T.LowCmd_), qos=qos)
    lc = lcm.LCM(url)
    lc_rx = lcm.LCM(url)
    dds_lat: list[tuple[int, float]] = []  # (command stamp, latency [us])
    lcm_lat: list[tuple[int, float]] = []
    stop = threading.Event()

    def dds_rx():
        while not stop.is_set():
            for m in r_arm.take_iter(timeout=duration(milliseconds=50)):
                now = time.time_ns() // 1000
                if not hasattr(m, "reserve"):  # an InvalidSample (the bridge's writer went away)
                    continue
                st = m.reserve[0] | (m.reserve[1] << 32)
                if st:
                    dds_lat.append((st, now - st))
                if stop.is_set():
                    break

    def lcm_rx():
        def on(_c, data):
            now = time.time_ns() // 1000
            ts = joint_command_t.decode(data).timestamp_us
            lcm_lat.append((ts, now - ts))

        lc_rx.subscribe("EGO_JOINT_CMD" + suffix, on)
        while not stop.is_set():
            if select.select([lc_rx.fileno()], [], [], 0.05)[0]:
                lc_rx.handle()

    threads = [threading.Thread(target=f, daemon=True) for f in (dds_rx, lcm_rx)]
    for t in threads:
        t.start()
    state = T.LowState_(mode_machine=5)
    for s in state.motor_state[:29]:
        s.temperature = [40, 45]
    cmd = joint_command_t()
    cmd.q, cmd.dq = [0.0] * 29, [0.0] * 29
    cmd.kp, cmd.kd = [0.0] * 12 + [60.0] * 17, [0.0] * 12 + [1.5] * 17
    cmd.hand_q, cmd.hand_kp, cmd.hand_kd = [0.0] * 14, [1.5] * 14, [0.2] * 14
    period = 1.0 / rate_hz
    warm = 1.5
    sent: list[int] = []
    overruns = 0
    t0 = time.monotonic()
    deadline = t0
    k = 0
    try:
        while time.monotonic() - t0 < warm + seconds:
            if k % max(1, int(round(rate_hz / 100))) == 0:
                state.tick = int((time.monotonic() - t0) * 1000) & 0xFFFFFFFF
                state.crc = T.lowstate_crc(state)
                w_state.write(state)
            cmd.timestamp_us, cmd.seq = time.time_ns() // 1000, k
            lc.publish("EGO_JOINT_CMD" + suffix, cmd.encode())
            if time.monotonic() - t0 >= warm:
                sent.append(cmd.timestamp_us)
            k += 1
            deadline += period
            delay = deadline - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif delay < -0.05:
                overruns += 1
                deadline = time.monotonic()
        time.sleep(0.2)
    finally:
        stop.set()
        for t in threads:
            t.join(timeout=2)
        bridge.send_signal(signal.SIGTERM)
        try:
            bridge.wait(timeout=10)
        except subprocess.TimeoutExpired:
            bridge.kill()
            bridge.wait()
        log.close()
    want = set(sent)
    d = [lat for st, lat in dds_lat if st in want]
    b = [lat for st, lat in lcm_lat if st in want]
    span = (sent[-1] - sent[0]) / 1e6 if len(sent) > 1 else float("nan")
    summary = json.loads((tmp / "summary.json").read_text()) if (tmp / "summary.json").exists() else {}
    bs, ds = _stats(b), _stats(d)
    return {
        "bench": "bridge",
        "rate_hz_target": rate_hz,
        "seconds": seconds,
        "commands_sent": len(sent),
        "sent_rate_hz": len(sent) / span if span > 0 else None,
        "lowcmd_received": len(d),
        "received_rate_hz": len(d) / span if span > 0 else None,
        "lowcmd_lost": len(want - {st for st, _ in dds_lat}),
        "harness_overruns": overruns,
        "latency_us": ds,
        "baseline_lcm_hop_us": bs,
        "ratio_p50": ds["p50"] / bs["p50"] if ds and bs and bs["p50"] > 0 else None,
        "bridge_overhead_p50_us": ds["p50"] - bs["p50"] if ds and bs else None,
        "bridge": {
            k: summary.get(k)
            for k in ("states", "joint_commands", "body_cmds_sent", "states_bad_crc", "tripped", "trip_reason")
        },
        "note": "wall-clock figures on a shared machine: compare the ratio, not absolute times",
    }


def main(args: argparse.Namespace) -> int:
    if (rc := netns.cli_enter(args.no_netns)) is not None:
        return rc
    try:
        r = measure(args.seconds, args.rate_hz, args.port)
    except FileNotFoundError as e:
        print(f"bench bridge: {e}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(r))
    else:
        lat, base = r["latency_us"], r["baseline_lcm_hop_us"]
        print(
            f"LCM joint command -> DDS LowCmd_: p50 {lat.get('p50', float('nan')):.0f} us, p99 "
            f"{lat.get('p99', float('nan')):.0f} us (baseline LCM hop p50 {base.get('p50', float('nan')):.0f} us); "
            f"sent {r['sent_rate_hz']:.1f} Hz, received {r['received_rate_hz']:.1f} Hz, lost {r['lowcmd_lost']}"
        )
    return 0
