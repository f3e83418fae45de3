"""The fake G1 as an LCM process: ``python -m egohumanoid.sim.node [options]``.

The command line of :class:`egohumanoid.sim.sim_node.SimNode` (see there for what it publishes and
subscribes, sim/lockstep.py for the lock-step protocol, sim/inputs.py for what input is rejected).
At exit it writes a JSON summary (``--summary``) and the trajectory (``--trajectory``).
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
from pathlib import Path

import numpy as np

from egohumanoid.sim.config import load_sim_config
from egohumanoid.sim.scenes import scene_names
from egohumanoid.sim.sim_node import SimNode
from egohumanoid.transport.channels import lcm_url


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scene", default="empty", help=f"scene name ({', '.join(scene_names())})")
    p.add_argument("--config", default=None, help="sim config YAML (default config/sim.yaml)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config value")
    p.add_argument("--lcm-url", default=lcm_url(), help="LCM URL (udpm with ttl=0)")
    p.add_argument("--channel-suffix", default="", help="suffix appended to every channel name")
    p.add_argument("--lockstep", action="store_true", help="publish EGO_SIM_CLOCK and wait for the controller")
    p.add_argument("--duration", type=float, default=None, help="simulated seconds to run (default: until stopped)")
    p.add_argument(
        "--await-chunk-every",
        type=int,
        default=1,
        help="lock-step: the policy answers every Nth camera frame; wait for those chunks",
    )
    p.add_argument("--depth", action="store_true", help="also publish depth images")
    p.add_argument("--viewer", action="store_true", help="open MuJoCo's viewer (needs a display)")
    p.add_argument("--summary", type=Path, default=None, help="write a JSON summary here at exit")
    p.add_argument("--trajectory", type=Path, default=None, help="write the base/wrist trajectory (.npy) here")
    p.add_argument(
        "--monitor",
        default=None,
        metavar="MODULE:ATTR",
        help="per-frame monitor that may end the run (e.g. egohumanoid.tasks.monitor:TaskMonitor); "
        "its summary goes under 'monitor' in --summary",
    )
    p.add_argument(
        "--monitor-arg",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="keyword argument (a string) for the monitor's constructor",
    )


def monitor_kwargs(items: list[str]) -> dict[str, str]:
    out = {}
    for it in items:
        k, sep, v = it.partition("=")
        if not sep or not k:
            raise SystemExit(f"--monitor-arg wants KEY=VALUE, got {it!r}")
        out[k] = v
    return out


def run_node(node: SimNode, args: argparse.Namespace) -> tuple[int, dict]:
    """Run a node until its duration or SIGTERM/SIGINT; then write ``--summary`` and ``--trajectory``
    and close it, also when the run raised. Returns (exit code, summary)."""

    def _stop(signum, frame):  # noqa: ARG001
        node.stop_requested = True

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    try:
        rc = node.run()
    finally:
        summ = node.summary()
        if args.summary:
            args.summary.parent.mkdir(parents=True, exist_ok=True)
            args.summary.write_text(json.dumps(summ, indent=2))
        if args.trajectory:
            np.save(args.trajectory, node.trajectory())
        node.close()
    return rc, summ


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m egohumanoid.sim.node", description=__doc__.splitlines()[0])
    add_arguments(p)
    p.add_argument("-v", "--verbose", action="store_true")
    args = p.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(asctime)s %(levelname)s sim: %(message)s",
        stream=sys.stderr,
    )
    overrides = list(args.set) + (["camera.depth=true"] if args.depth else [])
    cfg = load_sim_config(args.config, overrides)
    node = SimNode(
        cfg,
        args.scene,
        args.lcm_url,
        args.channel_suffix,
        args.lockstep,
        args.duration,
        args.await_chunk_every,
        args.viewer,
        monitor=args.monitor,
        monitor_args=monitor_kwargs(args.monitor_arg),
    )

    rc, summ = run_node(node, args)
    print(
        f"sim done: {summ['sim_time_s']:.2f} s simulated in {summ['wall_time_s']:.2f} s "
        f"(real-time factor {summ['real_time_factor'] or 0:.2f}), rejected {summ['rejected_total']}",
        file=sys.stderr,
    )
    return rc


if __name__ == "__main__":
    sys.exit(main())
