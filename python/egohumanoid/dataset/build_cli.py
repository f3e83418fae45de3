"""``egohumanoid dataset build --task T --robot-episodes N --human-episodes M --seed S --out DIR``:
robot teleoperation episodes (lab scenes, through the real stack) and human egocentric episodes
(lab-family tasks in generalized scenes), scored by the stage detectors, aligned, and exported as
one robot and one human LeRobot dataset per task (v2.1, or v3.0 with ``--format v3.0``).

Layout, seeds and resume: dataset/build.py. Exit status: 0 when every requested episode ran and
every dataset was written, 1 when something was skipped or failed to run (the summary says what),
2 for bad arguments.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

from egohumanoid.dataset.build import DEFAULT_ROBOT_PATH, REFEREE_EVERY, ROBOT_PATHS, BuildPlan, build, human_styles
from egohumanoid.dataset.jobs import HUMAN_RECORDINGS
from egohumanoid.executors import make_executor
from egohumanoid.tasks.config import TASKS, check_task


def add_arguments(p) -> None:
    p.add_argument("--task", required=True, help="a task name (pillow_placement, trash_disposal, toy_transfer, "
                   "cart_stowing) or 'all'")
    p.add_argument("--robot-episodes", type=int, default=50, help="robot teleoperation episodes per task (default 50)")
    p.add_argument("--human-episodes", type=int, default=150, help="human episodes per task (default 150)")
    p.add_argument("--human-styles", type=int, default=None,
                   help="use the first K non-held-out generalized styles for human episodes (default: all of them)")
    p.add_argument("--seed", type=int, default=0, help="seed of the trial seeds (see dataset/build.py)")
    p.add_argument("--out", type=Path, required=True, help="output folder (reused: finished episodes are skipped)")
    p.add_argument("--format", dest="fmt", choices=("v2.1", "v3.0"), default="v2.1",
                   help="LeRobot format: v2.1 (openpi reads it) or v3.0 (LeRobot 0.4.x reads it)")
    p.add_argument("--executor", default="local", help="local (a process pool), ray (a local Ray instance) or "
                   "ray:ADDRESS (a running cluster)")
    p.add_argument("--workers", type=int, default=max(1, (os.cpu_count() or 2) // 2),
                   help="parallel episodes (each robot episode runs controller + sim + client: ~1.2 cores)")
    p.add_argument("--tiers", default="proficient,mixed", help="operator tiers, alternating over robot episodes")
    p.add_argument("--depth", choices=("sim", "file", "moge"), default="sim", help="depth for human view alignment")
    p.add_argument("--human-recording", choices=HUMAN_RECORDINGS, default="steps",
                   help="how a human episode's head camera is recorded: steps (default: only the frames of the "
                        "aligned 20 Hz steps, at 320x180: half the CPU, the same labels) or full (every 30 fps "
                        "frame at 640x360, as a headset records; docs/human_episodes.md#cost)")
    p.add_argument("--no-plot", action="store_true", help="skip OUT/<task>/dataset.png")
    p.add_argument("--path", choices=ROBOT_PATHS, default=DEFAULT_ROBOT_PATH,
                   help="how robot episodes are run: inproc (default: sim, C++ controller and teleoperator in one "
                        "process, deploy/inproc.py) or lcm (the multi-process LCM stack, the deployment path); both "
                        "give the same episodes")
    p.add_argument("--referee-every", type=int, default=None, metavar="N",
                   help="re-simulate every Nth robot episode with the referee to check its score (0: none; default: "
                        f"{REFEREE_EVERY['inproc']} for --path inproc, {REFEREE_EVERY['lcm']} (all) for --path lcm)")
    p.add_argument("--replay-check", type=_replay_count, default=0, metavar="K|all",
                   help="re-execute the first K (or all) kept robot episodes per task open loop from their labels; "
                        "one that does not reproduce its stage success is kept out of the dataset and counted "
                        "(its labels would teach what the demonstration did not do)")
    p.add_argument("--keep-raw-logs", action="store_true",
                   help="keep each robot run's raw LCM log (~100 MB for a Pillow episode) and a step video ego.mp4, "
                        "and the logs of failed episodes and replays, instead of storing runs compact (the log "
                        "xz-compressed, its camera frames in a lossless video: ~15 MB; docs/datasets.md)")


def _replay_count(v: str) -> int:
    """--replay-check: a count >= 0, or 'all' (-1)."""
    import argparse

    if v == "all":
        return -1
    try:
        k = int(v)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--replay-check takes a count or 'all', got {v!r}") from None
    if k < 0:
        raise argparse.ArgumentTypeError(f"--replay-check must be >= 0 or 'all', got {k}")
    return k


def _check(args) -> list[str]:
    if args.task == "all":
        tasks = list(TASKS)
    else:
        tasks = [check_task(args.task)]
    for name in ("robot_episodes", "human_episodes", "workers"):
        v = getattr(args, name)
        if v < 0 or (name == "workers" and v < 1):
            raise ValueError(f"--{name.replace('_', '-')} must be {'>= 1' if name == 'workers' else '>= 0'}, got {v}")
    if args.robot_episodes == 0 and args.human_episodes == 0:
        raise ValueError("nothing to build: --robot-episodes and --human-episodes are both 0")
    if args.referee_every is not None and args.referee_every < 0:
        raise ValueError(f"--referee-every must be >= 0 (0: no referee), got {args.referee_every}")
    if args.out.exists() and not args.out.is_dir():
        raise ValueError(f"--out {args.out} is a file, not a folder")
    return tasks


def format_summary(reports: dict, wall_s: float) -> str:
    lines = [f"{'task':18s} {'kind':6s} {'asked':>5s} {'kept':>5s} {'failed':>6s} {'errors':>6s} {'yield':>6s} "
             f"{'frames':>7s}  dataset"]
    for r in reports.values():
        d = r.as_dict()
        for kind in ("robot", "human"):
            y = d["yield"][kind]
            errs = sum(1 for e in r.errors if e["episode"].startswith(kind))
            lines.append(f"{r.task:18s} {kind:6s} {d['requested'][kind]:5d} {d['ok'][kind]:5d} {d['failed'][kind]:6d} "
                         f"{errs:6d} {'-' if y is None else f'{100 * y:5.0f}%':>6s} {d['frames'][kind]:7d}  "
                         f"{d['datasets'].get(kind, '-')}")
        if r.seconds:
            lines.append("    wall s per stage (summed over episodes): " +
                         ", ".join(f"{k} {v:.1f}" for k, v in sorted(r.seconds.items())))
        if r.replay:
            rp = r.replay
            far = rp["final_base_distance_m_max"]
            lines.append(f"    replay check: {rp['reproduced']}/{rp['episodes']} robot episodes reproduce their stage success "
                         f"when re-executed" + (f" (final pelvis within {far:.3f} m)" if far is not None else "")
                         + f"; {rp['kept_out']} kept out of the dataset")
        for s in r.skipped:
            lines.append(f"    SKIPPED {s}")
        for e in r.errors:
            lines.append(f"    ERROR {e['episode']}: {e['error'][:400]}")
        for f in r.failures[:10]:
            lines.append(f"    kept out {f['episode']} ({f['tier'] or 'human'}): {f['reason']}")
        if len(r.failures) > 10:
            lines.append(f"    ... {len(r.failures) - 10} more kept out (summary.json lists them)")
    lines.append(f"total wall time {wall_s:.0f} s")
    return "\n".join(lines)


def write_summary(path: Path, run: dict, reports: dict) -> dict:
    """Write ``OUT/summary.json``: this run (``plan``, ``wall_time_s``, ...) at the top and one entry
    per task, each with the run that built it (``build``). Tasks an earlier run into the same folder
    built, and this one did not touch, keep their entries: building the tasks one at a time ends
    with the summary of all of them. An unreadable earlier summary is replaced, with a warning."""
    tasks: dict = {}
    if path.exists():
        try:
            old = json.loads(path.read_text())
            for t, entry in old.get("tasks", {}).items():
                if t not in reports:      # a summary from before "build" existed: its run is the file's
                    entry.setdefault("build", {k: v for k, v in old.items() if k != "tasks"})
                    tasks[t] = entry
        except (OSError, ValueError, AttributeError) as e:
            print(f"dataset build: replacing the unreadable {path} ({e})", file=sys.stderr)
            tasks = {}
    for t, r in reports.items():
        tasks[t] = {**r.as_dict(), "build": run}
    order = {t: i for i, t in enumerate(TASKS)}                  # the suite's order, unknown names last
    summary = {**run, "tasks": dict(sorted(tasks.items(), key=lambda kv: (order.get(kv[0], len(order)), kv[0])))}
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(summary, indent=1))
    tmp.replace(path)
    return summary


def main(args) -> int:
    try:
        tasks = _check(args)
        plan = BuildPlan(tasks=tasks, robot_episodes=args.robot_episodes, human_episodes=args.human_episodes,
                         human_styles=args.human_styles, seed=args.seed, out=args.out.resolve(), fmt=args.fmt,
                         tiers=tuple(t.strip() for t in args.tiers.split(",") if t.strip()), depth=args.depth,
                         human_recording=args.human_recording,
                         plot=not args.no_plot, replay_check=args.replay_check, robot_path=args.path,
                         referee_every=REFEREE_EVERY[args.path] if args.referee_every is None else args.referee_every,
                         compact=not args.keep_raw_logs)
        for t in tasks:       # bad --human-styles before any work
            if plan.human_episodes:
                human_styles(t, plan.human_styles)
        from egohumanoid.demos.teleop import get_tier
        for t in plan.tiers:
            get_tier(t)
        make_executor(args.executor, args.workers)
    except (ValueError, RuntimeError) as e:
        print(f"dataset build: {e}", file=sys.stderr)
        return 2
    plan.out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    reports = build(plan, args.executor, args.workers)
    wall = time.monotonic() - t0
    run = {"plan": {"tasks": tasks, "robot_episodes": plan.robot_episodes, "human_episodes": plan.human_episodes,
                    "human_styles": plan.human_styles, "seed": plan.seed, "format": plan.fmt,
                    "tiers": list(plan.tiers), "executor": args.executor, "workers": args.workers},
           "wall_time_s": wall, "load_average": list(os.getloadavg()),
           "finished": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    write_summary(plan.out / "summary.json", run, reports)
    print(format_summary(reports, wall))
    bad = any(r.errors or r.skipped for r in reports.values())
    return 1 if bad else 0
