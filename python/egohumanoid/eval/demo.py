"""``egohumanoid demo`` (``make demo``): one of the paper's tasks done in its scene, scored and filmed.

By default the Pillow Placement oracle (the task's privileged scripted policy) carries the pillow
to the bed and places it, in a lab scene, through the whole deployment stack: the C++ controller,
the MuJoCo fake G1 and the policy client as separate processes over LCM in a private network
namespace, lock-step (deterministic, independent of the machine's load). It is an
``egohumanoid eval`` of one trial: the stage scores are printed (the paper's stages and Average
Score) and a video (head camera | third-person view) is written, with the trial's logs, beside
``results.json`` and ``results.png``.

    egohumanoid demo                                   # Pillow Placement, oracle, lab scene
    egohumanoid demo --task trash_disposal --scene generalized --seed 3
    egohumanoid demo --policy vla:models/checkpoints/<task>_robot_only   # a trained checkpoint
    egohumanoid demo --walk                            # the controller smoke run: walk, turn, reach, squat

``--walk`` is the scripted walk in an empty scene (about a metre forward, 90 degrees left, both
hands forward and back, a squat), with its run report and trajectory plot.
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
from pathlib import Path

DEFAULT_TASK = "pillow_placement"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--task", default=DEFAULT_TASK, help=f"the task (default {DEFAULT_TASK})")
    p.add_argument("--scene", default="lab", help="scene family: lab, generalized or heldout (default lab)")
    p.add_argument(
        "--policy",
        default="oracle",
        help="oracle (default), or any `egohumanoid eval` policy spec, e.g. vla:CHECKPOINT",
    )
    p.add_argument("--seed", type=int, default=0, help="which start of the scene family (default 0)")
    p.add_argument(
        "--out",
        "--record",
        dest="out",
        type=Path,
        default=None,
        help="output folder (default runs/demo-<UTC time> in the current folder)",
    )
    p.add_argument(
        "--walk", action="store_true", help="the scripted walk in an empty scene instead (the controller smoke run)"
    )
    p.add_argument("--realtime", action="store_true", help="--walk only: wall-clock pacing instead of lock-step")
    p.add_argument("--json", action="store_true", help="print the results (or the --walk report) as JSON on stdout")
    p.add_argument("--no-netns", action="store_true", help="do not enter a private network namespace")


def _default_out() -> Path:
    return Path("runs") / ("demo-" + datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%dT%H%M%SZ"))


def _walk(args: argparse.Namespace) -> int:
    from egohumanoid.deploy import run_cli

    rp = argparse.ArgumentParser()
    run_cli.add_arguments(rp)
    argv = ["--scene", "empty", "--policy", "scripted:demo"]
    if not args.realtime:
        argv.append("--lockstep")
    if args.out:
        argv += ["--record", str(args.out)]
    if args.json:
        argv.append("--json")
    if args.no_netns:
        argv.append("--no-netns")
    return run_cli.main(rp.parse_args(argv))


def main(args: argparse.Namespace) -> int:
    from egohumanoid.transport.controller_process import controller_binary

    if not controller_binary().exists():
        print(
            f"egohumanoid demo: {controller_binary()} is not built; the closed loop needs it: run `make build` "
            "(or `make demo`, which builds first)",
            file=sys.stderr,
        )
        return 2
    if args.walk:
        return _walk(args)
    if args.realtime:
        print("egohumanoid demo: --realtime is for --walk; a task demo runs lock-step", file=sys.stderr)
        return 2
    from egohumanoid.eval import cli as eval_cli

    out = (args.out or _default_out()).resolve()
    ep = argparse.ArgumentParser()
    eval_cli.add_arguments(ep)
    argv = [
        "--task",
        args.task,
        "--scene",
        args.scene,
        "--policy",
        args.policy,
        "--trials",
        "1",
        "--seed",
        str(args.seed),
        "--video",
        "1",
        "--workers",
        "1",
        "--path",
        "lcm",  # the demo shows the deployment stack
        "--out",
        str(out),
    ]
    if args.no_netns:
        argv.append("--no-netns")
    print(
        f"egohumanoid demo: {args.task} in a {args.scene} scene, policy {args.policy}, through controller + "
        f"fake G1 + policy client over LCM (lock-step; about a minute) -> {out}",
        file=sys.stderr,
    )
    rc = eval_cli.main(ep.parse_args(argv + (["--json"] if args.json else [])))
    results = out / "results.json"
    if not results.exists():
        return rc or 1
    res = json.loads(results.read_text())
    pol = res["policies"][0]
    if not args.json:
        trial = pol["per_trial"][0]
        stages = ", ".join(
            f"{name} {'passed' if ok else 'failed'}"
            + (f" at {trial['stage_times_s'][name]:.1f} s" if trial["stage_times_s"].get(name) else "")
            for name, ok in trial["stages"].items()
        )
        print(
            f"\n{args.task} ({trial['style']}): {stages}; score {trial['score']:.2f} "
            f"({'success' if trial['success'] else trial['ended']})"
        )
        for v in pol["videos"]:
            print(f"  video: {v}")
        print(f"  stage plot: {out / 'results.png'}\n  results: {results}\n  logs: {out / 'runs'}")
    return rc
