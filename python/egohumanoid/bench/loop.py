"""``egohumanoid bench loop [--json]``: the closed loop's speed and latencies.

Runs the C++ controller, the MuJoCo fake G1 (head camera at 20 Hz, 224x224 RGB) and a policy
client (scripted:demo) as real processes over LCM in a private network namespace, in real time,
and reports from the recorded LCM log and the processes' summaries:

- ``real_time_factor``: simulated / wall time of the real-time run (paced: 1.0 = kept up), with
  the count of lag re-syncs and the physics step time;
- ``camera_to_first_joint_command_ms`` p50/p99: from a frame's capture time to the first joint
  command recorded after the chunk computed from it (CLOCK_REALTIME on both; includes rendering);
- ``image_message_latency_ms`` p50/p99: capture time to receipt by the policy client (includes the
  render, ``render_ms``), and ``image_transport_ms`` p50/p99: the sim's publish call to receipt by
  the recorder, per frame (LCM transport of a 150 kB image alone);
- baselines in the same run: ``lockstep_real_time_factor`` (the same processes driven by the
  sim clock, as fast as they go) and ``sim_alone_capacity_rtf`` (the fake robot stepping with
  the camera in-process, no LCM, no other processes: the simulator's own ceiling).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from egohumanoid.deploy import netns
from egohumanoid.deploy.launcher import Launcher, RunSpec
from egohumanoid.deploy.report import build_report
from egohumanoid.sim.config import load_sim_config
from egohumanoid.transport.channels import lcm_url
from egohumanoid.transport.controller_process import controller_binary
from egohumanoid.transport.log import read_log


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--duration", type=float, default=12.0, help="simulated seconds of the real-time run")
    p.add_argument("--lockstep-duration", type=float, default=6.0, help="simulated seconds of the lock-step run")
    p.add_argument("--no-netns", action="store_true")


def _pct(d: dict, key: str) -> dict:
    return {f"{key}_p50": d.get("p50"), f"{key}_p99": d.get("p99")}


def _sim_alone(seconds: float = 3.0) -> float:
    from egohumanoid.sim.camera import HeadCamera
    from egohumanoid.sim.fake_robot import FakeRobot
    from egohumanoid.sim.scenes import get_scene

    cfg = load_sim_config()
    sc = get_scene("empty", cfg)
    r = FakeRobot(sc, cfg)
    cam = HeadCamera(sc.model, cfg.model.head_camera, cfg.camera.width, cfg.camera.height)
    r.set_locomotion_command(0.2, 0.0, 0.0, sc.standing_height_m)
    n = int(seconds / r.dt)
    t0 = time.perf_counter()
    for k in range(n):
        if k % cfg.camera_every_n_steps == 0:
            r.forward_kinematics()
            cam.render(r.data)
        r.step()
    wall = time.perf_counter() - t0
    cam.close()
    return seconds / wall


def _image_transport_ms(run_dir: Path, suffix: str, sim: dict) -> dict:
    published = {seq: pub for seq, _, pub in sim.get("frame_publish_us", [])}
    lat = [
        (t_recv - published[m.seq]) / 1e3
        for _, t_recv, m in read_log(run_dir / "lcm.log", suffix, ("camera_rgb",))
        if m is not None and m.seq in published
    ]
    if not lat:
        return {}
    return {"p50": float(np.percentile(lat, 50)), "p99": float(np.percentile(lat, 99))}


def _run(run_dir: Path, lockstep: bool, duration: float, port: int) -> tuple[dict, dict]:
    spec = RunSpec(
        run_dir=run_dir,
        lcm_url=lcm_url(port),
        suffix="_BENCH",
        policy="scripted:demo",
        duration_s=duration,
        lockstep=lockstep,
    )
    with Launcher(spec) as la:
        la.start()
        while not la.sim_done():
            la.check()
            time.sleep(0.1)
    rep = build_report(run_dir, spec.suffix, {"lockstep": lockstep})
    sim = json.loads(la.sim_summary.read_text())
    rep["image_transport_ms"] = {} if lockstep else _image_transport_ms(run_dir, spec.suffix, sim)
    return rep, sim


def main(args: argparse.Namespace) -> int:
    if (rc := netns.cli_enter(args.no_netns)) is not None:
        return rc
    if not controller_binary().exists():
        print(f"bench loop: {controller_binary()} not built (make build)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="bench_loop_") as tmp:
        print(f"bench loop: real-time run, {args.duration:.0f} s ...", file=sys.stderr)
        rt, rt_sim = _run(Path(tmp) / "realtime", False, args.duration, 17610)
        print(f"bench loop: lock-step run, {args.lockstep_duration:.0f} s ...", file=sys.stderr)
        ls, ls_sim = _run(Path(tmp) / "lockstep", True, args.lockstep_duration, 17611)
    print("bench loop: simulator alone ...", file=sys.stderr)
    alone = _sim_alone()
    lat = rt["latency"]
    img = lat["image_message_ms"][0] if lat["image_message_ms"] else {}
    end = rt.get("last_state_timestamp_us") or 0
    holds = sum(1 for m in rt["mode_changes"] if m["mode"] == "HOLD" and m["timestamp_us"] < end)
    out = {
        "real_time_factor": rt_sim["real_time_factor"],
        "realtime_lag_resyncs": rt_sim["realtime_resyncs"],
        # paced to the wall clock the factor cannot exceed 1.0 (the last step's sleep is in the wall time):
        # the target (>= 1.0, camera at 20 Hz, controller and client beside it) is met when the run kept up
        # (no lag re-sync, factor within 1% of 1); lockstep_real_time_factor is the headroom
        "meets_real_time_target": bool(
            rt_sim["realtime_resyncs"] == 0
            and (rt_sim["real_time_factor"] or 0) >= 0.99
            and rt_sim["camera"]["rate_hz"] >= 20.0
        ),
        **_pct(lat["camera_to_first_joint_command_ms"], "camera_to_first_joint_command_ms"),
        **_pct(img, "image_message_latency_ms"),
        **_pct(rt["image_transport_ms"], "image_transport_ms"),
        **_pct(rt_sim["render_ms"], "render_ms"),
        **_pct(rt_sim["step_us"], "sim_step_us"),
        "chunk_transport_p50_us": lat["chunk_transport_us"]["p50"],
        "chunk_transport_p99_us": lat["chunk_transport_us"]["p99"],
        "controller_cycle_p99_us": (rt["controller"] or {}).get("cycle_p99_us"),
        "controller_overruns": (rt["controller"] or {}).get("overruns"),
        "controller_hold_events": holds,  # while the sim ran (a HOLD after it stops is expected)
        "camera_frames": rt_sim["camera_frames"],
        "camera": rt_sim["camera"],
        "lockstep_real_time_factor": ls_sim["real_time_factor"],
        "sim_alone_capacity_rtf": alone,
        "duration_s": args.duration,
        "cpus": os.cpu_count(),
    }
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k}: {v}")
    return 0
