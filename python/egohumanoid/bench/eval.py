"""``egohumanoid bench eval [--json]``: evaluation rollouts per hour on this machine, oracle on each
task that has one (tasks/oracle.py ``ORACLES``), through ``egohumanoid eval``'s own runner.

Per task: wall time of ``--trials`` oracle trials with ``--workers`` in parallel, rollouts per hour,
the projected wall time of 20 trials (target: <= 10 minutes on 2 cores), simulated seconds per
trial (trials end early once the tracker decides them) and CPU seconds per trial with a breakdown
(eval/trial.py: physics, rendering, task monitor, controller, policy, sim start-up, transport and
other, transport). The machine's load average is reported with the wall times, since other work shares it;
CPU seconds and the sim-time / CPU-time ratio are the figures that travel.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from egohumanoid.eval.cli import ALIASES
from egohumanoid.eval.runner import EvalPlan, Runner, pending_jobs
from egohumanoid.eval.starts import trial_starts
from egohumanoid.tasks.config import default_config
from egohumanoid.transport.controller_process import controller_binary

TARGET_TRIALS, TARGET_MIN = 20, 10.0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--trials", type=int, default=2, help="oracle trials per task")
    p.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    p.add_argument("--scene", default="lab", help="scene family")
    p.add_argument("--tasks", nargs="*", default=None, help="tasks (default: every task with an oracle)")
    p.add_argument("--seed", type=int, default=0)


def bench_task(task: str, family: str, trials: int, workers: int, seed: int, out: Path) -> dict:
    cfg = default_config().task(task)
    plan = EvalPlan(
        task,
        family,
        seed,
        [("oracle", ALIASES["oracle"])],
        trial_starts(task, family, seed, trials),
        out,
        cfg.instruction,
        cfg.time_limit_s,
        0,
        workers,
    )
    recs: list[dict] = []
    load0, t0 = os.getloadavg()[0], time.monotonic()
    Runner(plan, recs.append).run(pending_jobs(plan, []))
    wall = time.monotonic() - t0
    n = len(recs)
    parts: dict[str, float] = {}
    for r in recs:
        for k, v in (r.get("cpu_breakdown_s") or {}).items():
            parts[k] = parts.get(k, 0.0) + v / n
    headline = ("physics", "rendering", "controller", "policy", "transport")  # the breakdown
    cpu = sum((r.get("cpu_s") or {}).get("trial_total", 0.0) for r in recs) / max(1, n)
    sim_s = sum(r.get("sim_time_s") or 0.0 for r in recs) / max(1, n)
    per20 = wall / max(1, n) * TARGET_TRIALS / 60.0
    return {
        "trials": n,
        "workers": workers,
        "wall_s": wall,
        "load_avg_1min_start": load0,
        "load_avg_1min_end": os.getloadavg()[0],
        "rollouts_per_hour": 3600.0 * n / wall if wall > 0 else None,
        "projected_20_trials_min": per20,
        "meets_target_20_in_10_min": per20 <= TARGET_MIN,
        # the same from CPU seconds alone: 20 trials on this many free cores (no other load)
        "projected_20_trials_min_from_cpu": TARGET_TRIALS * cpu / min(workers, os.cpu_count() or 1) / 60.0,
        "success": sum(r["success"] for r in recs),
        "errors": sum(1 for r in recs if r.get("error")),
        "sim_s_per_trial": sim_s,
        "cpu_s_per_trial": cpu,
        "sim_s_per_cpu_s": sim_s / cpu if cpu > 0 else None,
        "breakdown_cpu_s_per_trial": parts,
        "breakdown_fraction": {k: parts[k] / cpu for k in headline if k in parts} if cpu > 0 else {},
        "trial_wall_s": [r.get("wall_s") for r in recs],
    }


def main(args: argparse.Namespace) -> int:
    from egohumanoid.tasks.oracle import ORACLES

    if not controller_binary().exists():
        print(f"bench eval: {controller_binary()} not built", file=sys.stderr)
        return 2
    tasks = args.tasks or list(ORACLES)
    bad = [t for t in tasks if t not in ORACLES]
    if bad:
        print(f"bench eval: no oracle for {', '.join(bad)} (oracles: {', '.join(ORACLES)})", file=sys.stderr)
        return 2
    out = {
        "cores": os.cpu_count(),
        "scene": args.scene,
        "target": f"{TARGET_TRIALS} trials in <= {TARGET_MIN:.0f} min",
        "tasks": {},
    }
    with tempfile.TemporaryDirectory(prefix="bench_eval_") as tmp:
        for task in tasks:
            print(f"bench eval: {task}, {args.trials} oracle trials, {args.workers} workers ...", file=sys.stderr)
            out["tasks"][task] = bench_task(task, args.scene, args.trials, args.workers, args.seed, Path(tmp) / task)
    if args.json:
        print(json.dumps(out))
    else:
        for task, r in out["tasks"].items():
            parts = ", ".join(f"{k} {100 * v:.0f}%" for k, v in r["breakdown_fraction"].items())
            print(
                f"{task}: {r['rollouts_per_hour']:.0f} rollouts/h ({r['trials']} trials, {r['workers']} workers, "
                f"{r['wall_s']:.0f} s wall, load {r['load_avg_1min_start']:.1f}); 20 trials ~{r['projected_20_trials_min']:.1f} min "
                f"(~{r['projected_20_trials_min_from_cpu']:.1f} min from CPU s on free cores); "
                f"per trial {r['sim_s_per_trial']:.1f} sim s, {r['cpu_s_per_trial']:.1f} CPU s ({parts})"
            )
    return 0
