"""`egohumanoid bench controller`: IK, full control cycle, ruckig smoothing and LCM chunk latency.

Runs the C++ benchmark executables (build/bin/ego_bench_ik, ego_bench_cycle, ego_bench_smoother,
ego_bench_udp), then the real ego_controller process over LCM in a private network namespace, and
prints one JSON object (with --json) holding every figure, the issue's targets and whether each is
met. Baselines are measured in the same run: KDL's ChainIkSolverPos_NR_JL on the same poses for
the IK, a raw UDP round trip on loopback (ego_bench_udp) for the LCM chunk latency.

The chunk latency is broken down (p50/p99 each, [us]):
  lcm_publisher_encode   the sender's encode of the chunk (Python LCM), before it is sent
  lcm_chunk_wire         sent -> the controller's LCM callback (kernel, LCM's receive thread, the
                         bridge's receive-thread wake-up); publish_timestamp_us is stamped at the send
  lcm_chunk_decode       callback -> handed to the control thread (decode off the wire, checks)
  lcm_chunk_latency      wire + decode: sent -> ready for the control thread (the issue's figure)
  lcm_chunk_pickup       handed over -> taken by the control thread's next cycle (by design up to
                         one period, 2 ms at 500 Hz: the cycle, not the transport, sets it)
with the machine's load average, since absolute figures on a shared machine drift.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import platform
import subprocess
import sys
import time
import uuid

import numpy as np

from egohumanoid.deploy import netns
from egohumanoid.paths import REPO_ROOT, build_binary
from egohumanoid.transport.channels import Channels, connect, free_port, lcm_url
from egohumanoid.transport.clock import wall_us
from egohumanoid.transport.controller_process import ControllerProcess
from egohumanoid.transport.messages import chunk_message, encode_chunk_at_send

log = logging.getLogger(__name__)

#: Targets of the foundation issue on the reference machine (2 cores, no GPU).
TARGETS = {
    "ik_cold_success_rate": (">=", 0.995),
    "ik_cold_mean_us": ("<=", 300.0),
    "ik_warm_mean_us": ("<=", 30.0),
    "ik_warm_p99_us": ("<=", 100.0),
    "cycle_p99_us": ("<=", 250.0),
    "lcm_chunk_latency_p99_us": ("<=", 200.0),  # on an idle machine (see load_average_1min)
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--ik-n", type=int, default=10000, help="random reachable poses for the cold IK figures")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--cycle-seconds", type=float, default=20.0, help="simulated seconds of control cycles")
    p.add_argument("--lcm-chunks", type=int, default=200, help="chunks sent to the real controller process")
    p.add_argument("--no-netns", action="store_true", help="use the host network for the LCM part")


def _run_json(cmd: list[str], what: str) -> dict:
    log.info("running %s", " ".join(cmd))
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO_ROOT)
    line = res.stdout.strip().splitlines()[-1] if res.stdout.strip() else ""
    try:
        out = json.loads(line)
    except json.JSONDecodeError:
        raise RuntimeError(f"{what} printed no JSON (exit {res.returncode}):\n{res.stderr[-2000:]}") from None
    if res.returncode != 0:
        raise RuntimeError(f"{what} failed (exit {res.returncode}): {line}\n{res.stderr[-2000:]}")
    return out


def lcm_chunk_latency(n_chunks: int, rate_hz: float = 20.0, config_overrides: dict | None = None) -> dict:
    """Send n chunks to a real ego_controller (wall clock) and read its transport-latency figures
    (config_overrides: controller.yaml sections to override, e.g. {"loop": {"receive_priority": 0}})."""
    from egolcm import controller_status_t

    url, suffix = lcm_url(free_port()), f"_B{uuid.uuid4().hex[:6]}"
    ch = Channels(suffix)
    lc = connect(url)
    status: list = []
    lc.subscribe(ch["controller_status"], lambda c, d: status.append(controller_status_t.decode(d)))
    actions = np.zeros((50, 18), np.float32)
    with ControllerProcess(
        url, suffix, clock="wall", log_dir=REPO_ROOT / "build" / "logs", config_overrides=config_overrides
    ) as proc:
        t_end = time.monotonic() + 10.0
        while not status and time.monotonic() < t_end:  # wait until the controller is up
            lc.handle_timeout(50)
        if not status:
            raise RuntimeError(f"ego_controller sent no status:\n{proc.log_tail()}")
        encode_us: list[float] = []
        for seq in range(1, n_chunks + 1):
            t0 = wall_us()
            # publish_timestamp_us is the send time (stamped after the encode, as the policy client
            # does); the encode is the publisher's own cost, reported on its own.
            data = encode_chunk_at_send(chunk_message(actions, seq, t0, t0), wall_us)
            t1 = wall_us()
            lc.publish(ch["action_chunk"], data)
            encode_us.append(float(t1 - t0))
            t_next = time.monotonic() + 1.0 / rate_hz
            while time.monotonic() < t_next:
                lc.handle_timeout(max(1, int((t_next - time.monotonic()) * 1000)))
        n0 = len(status)
        while len(status) < n0 + 3:
            lc.handle_timeout(50)
        st = status[-1]
    return {
        "lcm_chunk_latency_p50_us": st.chunk_latency_p50_us,
        "lcm_chunk_latency_p99_us": st.chunk_latency_p99_us,
        "lcm_publisher_encode_p50_us": float(np.percentile(encode_us, 50)),
        "lcm_publisher_encode_p99_us": float(np.percentile(encode_us, 99)),
        "lcm_chunk_wire_p50_us": st.chunk_wire_p50_us,
        "lcm_chunk_wire_p99_us": st.chunk_wire_p99_us,
        "lcm_chunk_decode_p50_us": st.chunk_decode_p50_us,
        "lcm_chunk_decode_p99_us": st.chunk_decode_p99_us,
        "lcm_chunk_pickup_p50_us": st.chunk_pickup_p50_us,
        "lcm_chunk_pickup_p99_us": st.chunk_pickup_p99_us,
        "lcm_chunks_sent": n_chunks,
        "lcm_chunks_received": st.chunks_received,
        "lcm_chunks_superseded": st.chunks_superseded,
        "controller_cycle_mean_us": st.cycle_mean_us,
        "controller_cycle_p99_us": st.cycle_p99_us,
        "controller_overruns": st.overruns,
        "controller_cycles": st.cycles,
        "controller_realtime_priority": bool(st.realtime_priority),
        "load_average_1min": os.getloadavg()[0],
    }


def run(args: argparse.Namespace) -> dict:
    urdf = str(REPO_ROOT / "models" / "g1" / "g1_29dof_dex3.urdf")
    out: dict = {
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "cores": __import__("os").cpu_count(),
    }
    steps = [
        (
            "IK (cold, warm, KDL NR_JL baseline)",
            [str(build_binary("ego_bench_ik")), "--urdf", urdf, "--n", str(args.ik_n), "--seed", str(args.seed)],
        ),
        (
            "control cycle",
            [str(build_binary("ego_bench_cycle")), "--seconds", str(args.cycle_seconds), "--seed", str(args.seed)],
        ),
        ("ruckig smoother", [str(build_binary("ego_bench_smoother")), "--seed", str(args.seed)]),
        ("raw UDP round trip (LCM baseline)", [str(build_binary("ego_bench_udp"))]),
    ]
    for i, (what, cmd) in enumerate(steps, 1):
        print(f"[{i}/{len(steps) + 1}] {what} ...", file=sys.stderr, flush=True)
        res = _run_json(cmd, what)
        if what == "ruckig smoother":  # its counters get the prefix too ("cycles" -> "ruckig_cycles")
            res = {k if k.startswith("ruckig_") else f"ruckig_{k}": v for k, v in res.items()}
        out.update(res)
    print(
        f"[{len(steps) + 1}/{len(steps) + 1}] LCM chunk latency through ego_controller ...", file=sys.stderr, flush=True
    )
    out.update(lcm_chunk_latency(args.lcm_chunks))
    checks = {}
    for key, (op, bound) in TARGETS.items():
        v = out.get(key)
        checks[key] = None if v is None else (v >= bound if op == ">=" else v <= bound)
    out["targets"] = {k: f"{op} {b}" for k, (op, b) in TARGETS.items()}
    out["targets_met"] = checks
    return out


def main(args: argparse.Namespace) -> int:
    if (rc := netns.cli_enter(args.no_netns)) is not None:
        return rc
    out = run(args)
    if args.json:
        print(json.dumps(out))
    else:
        width = max(len(k) for k in out)
        for k, v in out.items():
            print(f"{k:<{width}}  {v}")
    return 0
