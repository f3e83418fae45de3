"""``egohumanoid demo`` (``make demo``): the closed-loop demo in the sim.

The C++ controller, the MuJoCo fake G1 and the scripted demo policy run as separate processes
over LCM in a private network namespace: the robot walks about a metre, turns 90 degrees left,
reaches forward with both hands and back, squats and stands up; then the run report is printed
and the trajectory plot written next to it. Lock-step by default (deterministic, independent of
the machine's load); ``--realtime`` paces it to the wall clock instead.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--realtime", action="store_true", help="wall-clock pacing instead of lock-step")
    p.add_argument("--record", type=Path, default=None, help="run directory (default runs/<UTC time>)")
    p.add_argument("--json", action="store_true", help="print the report as JSON on stdout")
    p.add_argument("--no-netns", action="store_true", help="do not enter a private network namespace")


def main(args: argparse.Namespace) -> int:
    from egohumanoid.deploy import run_cli
    from egohumanoid.transport.controller_process import controller_binary
    if not controller_binary().exists():
        print(f"egohumanoid demo: {controller_binary()} is not built; the closed loop needs it (make build).",
              file=sys.stderr)
        try:
            bench = importlib.import_module("egohumanoid.bench.controller")
        except ModuleNotFoundError:
            return 2
        print("egohumanoid demo: running the controller benchmark instead", file=sys.stderr)
        bp = argparse.ArgumentParser()
        bench.add_arguments(bp)
        return int(bench.main(bp.parse_args([])) or 0)
    rp = argparse.ArgumentParser()
    run_cli.add_arguments(rp)
    argv = ["--scene", "empty", "--policy", "scripted:demo"]
    if not args.realtime:
        argv.append("--lockstep")
    if args.record:
        argv += ["--record", str(args.record)]
    if args.json:
        argv.append("--json")
    if args.no_netns:
        argv.append("--no-netns")
    rc = run_cli.main(rp.parse_args(argv))
    return rc
