"""``egohumanoid run``: the C++ controller, the MuJoCo fake G1 and a policy client as real
processes over LCM, inside a private network namespace (so a sim run can never command a robot
on the network), recorded with lcm-logger, with a report and a trajectory plot at the end.

Exit status: 0 when the run completed, 1 when a process died (named, with the tail of its log),
2 for bad arguments, 130 on Ctrl-C. Every process is stopped on any exit.
"""

from __future__ import annotations

import argparse
import json
import logging
import select
import signal
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from egohumanoid.deploy import netns
from egohumanoid.paths import CONFIG_DIR, default_runs_dir
from egohumanoid.robot.registry import ROBOTS, get_robot, robots_help
from egohumanoid.transport.channels import Channels, connect, lcm_url

log = logging.getLogger(__name__)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scene", default="empty", help="sim scene: empty, table")
    p.add_argument(
        "--policy",
        default="scripted:demo",
        help="replay:PATH (.npy/.csv, 18 columns at 20 Hz), "
        "scripted:NAME (reach, walk, turn, squat, grasp, demo), vla:CHECKPOINT (the local VLA), "
        "python:MODULE:ATTR (your Policy) or "
        "openpi:ws://HOST:PORT (a policy served over openpi's websocket protocol)",
    )
    p.add_argument(
        "--prompt",
        default=None,
        help="task instruction given to the policy on every observation "
        "(default: the policy's own, for vla: the first task it was trained on)",
    )
    p.add_argument(
        "--duration", type=float, default=None, help="simulated seconds (default: the policy's length + 1 s, or 10 s)"
    )
    p.add_argument(
        "--lockstep", action="store_true", help="deterministic: the sim's clock drives controller and policy"
    )
    p.add_argument("--record", type=Path, default=None, help="run directory (default runs/<UTC time>)")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object on stdout")
    p.add_argument("--no-netns", action="store_true", help="do not enter a private network namespace")
    p.add_argument("--port", type=int, default=None, help="LCM UDP port (default from config/channels.yaml)")
    p.add_argument("--channel-suffix", default="", help="suffix for every channel name")
    p.add_argument("--controller-config", type=Path, default=CONFIG_DIR / "controller.yaml")
    p.add_argument("--sim-set", action="append", default=[], metavar="KEY=VALUE", help="sim config override")
    p.add_argument("--depth", action="store_true", help="the sim also publishes depth images")
    p.add_argument("--viewer", action="store_true", help="open MuJoCo's viewer on the sim (needs a display)")
    p.add_argument("--robot", choices=tuple(ROBOTS), default="sim", help=robots_help())
    p.add_argument("--bridge-config", type=Path, default=CONFIG_DIR / "dds_bridge.yaml", help="with --robot dds")
    p.add_argument("--no-plot", action="store_true", help="skip the PNG plot")
    p.add_argument(
        "--monitor",
        default=None,
        metavar="MODULE:ATTR",
        help="the sim's per-frame monitor, which may end the run (e.g. egohumanoid.tasks.monitor:TaskMonitor: "
        "the stage tracker ends it once the trial is decided); its result is in sim_summary.json",
    )
    p.add_argument(
        "--monitor-arg",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a keyword argument of the monitor's constructor (repeatable)",
    )
    p.add_argument(
        "--logger",
        choices=("recorder", "lcm-logger"),
        default="recorder",
        help="what records lcm.log: the project's recorder (default; LCM's lcm-logger keeps a "
        "30-message queue and drops messages on a loaded machine) or lcm-logger",
    )


def check_policy(policy: str, controller_config: Path):
    """Build the policy once here, before any process starts: a bad spec or action file (missing, wrong
    shape, non-finite, bins not in {-1, 0, 1}, deltas beyond the controller's chunk bounds) is a
    ValueError/FileNotFoundError saying what to fix, instead of a client that dies mid-start."""
    from egohumanoid.native.controller_config import load_controller_config
    from egohumanoid.policy.registry import make_policy
    from egohumanoid.policy.replay import ReplayPolicy, check_bounds

    pol = make_policy(policy)
    from egohumanoid.policy.openpi.remote import OpenpiRemotePolicy, check_server

    if isinstance(pol, OpenpiRemotePolicy):
        warning = check_server(pol.url, netns.in_netns())
        if warning:
            print(f"egohumanoid run: {warning}", file=sys.stderr)
    if isinstance(pol, ReplayPolicy):
        chunk = load_controller_config(controller_config).chunk  # the bounds the controller will enforce
        try:
            check_bounds(
                pol.actions, chunk.max_wrist_translation_m, chunk.max_wrist_rotation_rad, chunk.max_delta_height_m
            )
        except ValueError as e:
            raise ValueError(f"action file {pol.path}: {e}") from None
    return pol


def default_duration(policy: str) -> float:
    from egohumanoid.policy.registry import make_policy
    from egohumanoid.policy.scripted import ScriptedPolicy, build_actions

    pol = make_policy(policy)
    if isinstance(pol, ScriptedPolicy):
        return len(build_actions(pol.script)) / 20.0 + 1.0
    if hasattr(pol, "duration_s"):
        return float(pol.duration_s) + 1.0
    return 10.0


def _progress(launcher, spec, quiet: bool) -> None:
    """Wait for the sim to finish, showing sim time and the controller's mode."""
    from tqdm import tqdm

    from egolcm import controller_status_t

    ch = Channels(spec.suffix)
    lc = connect(spec.lcm_url)
    state = {"t0": None, "t": 0.0, "mode": "?"}

    def on_status(_c, data):
        try:
            m = controller_status_t.decode(data)
        except Exception:  # noqa: BLE001 - the report counts undecodable messages
            return
        if state["t0"] is None:
            state["t0"] = m.timestamp_us
        state["t"] = (m.timestamp_us - state["t0"]) / 1e6
        state["mode"] = m.mode_name

    lc.subscribe(ch.controller_status, on_status)
    bar = tqdm(
        total=round(spec.duration_s, 2),
        unit="sim s",
        file=sys.stderr,
        disable=quiet or not sys.stderr.isatty(),
        mininterval=0.5,
        bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} sim s [{elapsed}] {postfix}",
    )
    plain = not quiet and not sys.stderr.isatty()
    next_line = time.monotonic() + 5.0
    try:
        while not launcher.sim_done():
            launcher.check()
            if select.select([lc.fileno()], [], [], 0.1)[0]:
                lc.handle()
            bar.n = min(spec.duration_s, round(state["t"], 2))
            bar.set_postfix_str(f"controller {state['mode']}")
            if plain and time.monotonic() > next_line:  # no terminal: a line every 5 s instead of a bar
                print(f"run: {state['t']:.1f}/{spec.duration_s:.1f} sim s, controller {state['mode']}", file=sys.stderr)
                next_line += 5.0
    finally:
        bar.close()


def main(args: argparse.Namespace) -> int:
    if (rc := netns.cli_enter(args.no_netns)) is not None:
        return rc
    from egohumanoid.deploy.launcher import Launcher, ProcessDied, RunSpec
    from egohumanoid.deploy.report import build_report, plot_trajectories

    try:
        check_policy(args.policy, args.controller_config)
        if args.duration is not None and not (args.duration > 0 and args.duration < float("inf")):
            raise ValueError(f"--duration must be a positive number of simulated seconds, got {args.duration}")
        duration = args.duration if args.duration is not None else default_duration(args.policy)
        from egohumanoid.sim.scenes import SCENES, get_scene  # noqa: F401 - validates the name below

        if args.scene not in SCENES:
            from egohumanoid.sim.config import load_sim_config

            get_scene(args.scene, load_sim_config())
    except (ValueError, FileNotFoundError) as e:
        print(f"egohumanoid run: {e}", file=sys.stderr)
        return 2
    run_dir = args.record or default_runs_dir() / datetime.now(timezone.utc).strftime("%Y%m%d-%H%M%S")
    old = [f for f in ("report.json", "lcm.log", "sim_summary.json") if (Path(run_dir) / f).exists()]
    if old:  # a new run would mix its files with the old run's (e.g. a client summary from a restart)
        print(
            f"egohumanoid run: {run_dir} already holds a run ({', '.join(old)}); give another --record "
            "directory or delete that one",
            file=sys.stderr,
        )
        return 2
    if Path(run_dir).exists() and not Path(run_dir).is_dir():
        print(f"egohumanoid run: --record {run_dir} is a file, not a directory", file=sys.stderr)
        return 2
    from egohumanoid.deploy.launcher import absolute_policy_spec

    spec = RunSpec(
        run_dir=Path(run_dir).resolve(),
        lcm_url=lcm_url(args.port),
        suffix=args.channel_suffix,
        scene=args.scene,
        policy=absolute_policy_spec(args.policy),
        duration_s=duration,
        lockstep=args.lockstep,
        controller_config=args.controller_config,
        sim_overrides=args.sim_set,
        depth=args.depth,
        logger=args.logger,
        viewer=args.viewer,
        prompt=args.prompt,
        robot=args.robot,
        bridge_config=args.bridge_config,
        monitor=args.monitor,
        monitor_args=list(args.monitor_arg),
    )
    meta = {
        "scene": spec.scene,
        "policy": spec.policy,
        "prompt": spec.prompt,
        "duration_s": duration,
        "lockstep": spec.lockstep,
        "lcm_url": spec.lcm_url,
        "channel_suffix": spec.suffix,
        "run_dir": str(spec.run_dir),
        "netns": netns.in_netns(),
        "robot": spec.robot,
    }
    rc = 0
    t0 = time.monotonic()

    def _term(signum, frame):  # noqa: ARG001 - SIGTERM / SIGHUP stop the run like Ctrl-C
        raise KeyboardInterrupt

    # SIGINT too: a launcher started in the background inherits SIGINT ignored, and `kill -INT` must
    # still stop the run
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _term)
    launcher = Launcher(spec)
    try:
        launcher.start()
        _progress(launcher, spec, quiet=False)
    except ProcessDied as e:
        print(f"egohumanoid run: {e}", file=sys.stderr)
        meta["failed"] = {"process": e.name, "exit_status": e.rc}
        rc = 1
    except FileNotFoundError as e:
        print(f"egohumanoid run: {e}", file=sys.stderr)
        launcher.stop()
        return 2
    except TimeoutError as e:  # a process never became ready
        print(f"egohumanoid run: {e}", file=sys.stderr)
        meta["failed"] = {"process": "client", "exit_status": None}
        rc = 1
    except KeyboardInterrupt:
        print("egohumanoid run: interrupted; stopping all processes", file=sys.stderr)
        meta["interrupted"] = True
        rc = 130
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # a second Ctrl-C must not cut stop() short
            signal.signal(sig, signal.SIG_IGN)
        meta["exit_codes"] = launcher.stop()
    meta["wall_time_s"] = time.monotonic() - t0
    meta.update(get_robot(spec.robot).report(spec.run_dir))
    report = build_report(spec.run_dir, spec.suffix, meta)
    (spec.run_dir / "report.json").write_text(json.dumps(report, indent=2))
    traj_path = spec.run_dir / "trajectory.npy"
    if not args.no_plot and traj_path.exists():
        import numpy as np

        plot_trajectories(
            np.load(traj_path),
            spec.run_dir / "trajectories.png",
            f"{spec.policy} in scene '{spec.scene}'" + (" (lock-step)" if spec.lockstep else ""),
        )
    if args.json:
        print(json.dumps(report))
    else:
        print(format_report(report))
    return rc


def format_report(r: dict) -> str:
    lines = [
        f"run: {r['run']['policy']} in '{r['run']['scene']}' -> {r['run']['run_dir']} (report.json, trajectories.png)"
    ]
    if r.get("final_base"):
        b = r["final_base"]
        lines.append(
            f"final base: x {b['pos'][0]:+.3f} y {b['pos'][1]:+.3f} z {b['pos'][2]:.3f} m, yaw {b['yaw_rad']:+.3f} rad"
        )
        for h in ("left", "right"):
            p = r["final_wrists_base"][h]["pos"]
            lines.append(f"{h} wrist in base frame: ({p[0]:+.3f}, {p[1]:+.3f}, {p[2]:+.3f}) m")
    c = r.get("controller") or {}
    if c:
        lines.append(
            f"controller: {c.get('mode_name')} cycles {c.get('cycles')} chunks accepted "
            f"{c.get('chunks_accepted')} rejected {c.get('chunks_rejected')} msgs rejected "
            f"{c.get('messages_rejected')} cycle p99 {c.get('cycle_p99_us', 0):.0f} us"
        )
    left = [m for m in r.get("mode_changes", []) if m["mode"] not in ("IDLE", "RUNNING")]
    if left:
        lines.append(f"left RUNNING {len(left)} time(s); first: {left[0].get('reason') or left[0]['mode']}")
    lat = r["latency"]["camera_to_first_joint_command_ms"]
    if lat and r["run"].get("lockstep"):
        lines.append(
            "camera frame -> first joint command: 0 ms of simulated time by construction in lock-step "
            "(the sim waits for each chunk); run without --lockstep or `egohumanoid bench loop` for it"
        )
    elif lat:
        lines.append(
            f"camera frame -> first joint command: p50 {lat['p50']:.2f} ms p99 {lat['p99']:.2f} ms "
            f"({r['latency']['clock']})"
        )
    for rt, srv in zip(r["latency"].get("policy_round_trip_ms", []), r["latency"].get("server_infer_ms", [])):
        if rt:
            lines.append(
                f"remote policy: round trip p50 {rt['p50']:.2f} ms p99 {rt['p99']:.2f} ms, server "
                f"p50 {srv.get('p50', float('nan')):.2f} ms; frames without a chunk {r['policy_unavailable']}"
            )
    if r.get("sim"):
        lines.append(
            f"sim: {r['sim']['sim_time_s']:.1f} s in {r['sim']['wall_time_s']:.1f} s wall "
            f"(real-time factor {r['sim']['real_time_factor'] or 0:.2f}), rejected {r['sim']['rejected_total']}"
        )
    if r["run"].get("interrupted"):
        lines.append("INTERRUPTED before the end of the run (the figures cover the part that ran)")
    if r["run"].get("failed"):
        lines.append(f"FAILED: {r['run']['failed']['process']} died (status {r['run']['failed']['exit_status']})")
    return "\n".join(lines)
