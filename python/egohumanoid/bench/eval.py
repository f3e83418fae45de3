"""``egohumanoid bench eval [--json]``: what an evaluation trial costs, per task, policy and path.

Per task (default: every task with an oracle, tasks/oracle.py ``ORACLES``), per policy (default: the
task's oracle and a learned policy, the local VLA from an untrained checkpoint of the default config:
its weights do not change its cost) and per path (``--paths``, default both: ``inproc``, one process
per worker slot, and ``lcm``, the deployment stack's processes, the old path and the baseline), the
same ``--trials`` starts run through ``egohumanoid eval``'s own runner, each path right after the
other so that both see the same load on a shared machine.

Per (task, policy, path): CPU seconds per trial (every process of the trial, eval/trial.py
``cpu_s.trial_total``, plus the in-process workers' one-off start-up spread over the trials they
ran), the policy's own inference CPU seconds per trial (its ``infer`` calls), the overhead (total -
inference) and the part of it beyond physics and rendering, the breakdown by part (physics, rendering, task monitor, controller, ...), simulated
seconds per trial (trials end once the tracker decides them), wall time, rollouts per hour and the
load average beside them. Targets: an oracle trial <= ``ORACLE_TARGET_CPU_S`` CPU s, a learned
policy's overhead <= ``LEARNED_OVERHEAD_TARGET_CPU_S`` CPU s per trial. CPU seconds are the figures
that travel between machines and loads; wall times move with the load.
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
from egohumanoid.eval.trial import PATHS
from egohumanoid.tasks.config import default_config
from egohumanoid.transport.controller_process import controller_binary

TARGET_TRIALS, TARGET_MIN = 20, 10.0
#: Issue targets [CPU s per trial]: an oracle trial in all; a learned policy's trial beyond its inference.
ORACLE_TARGET_CPU_S, LEARNED_OVERHEAD_TARGET_CPU_S = 4.0, 5.0
#: ``--policy`` value for an untrained VLA checkpoint of the default config, made for the bench.
UNTRAINED = "vla:untrained"
DEFAULT_POLICIES = ("oracle", f"vla={UNTRAINED}")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--trials", type=int, default=2, help="trials per task, policy and path")
    p.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    p.add_argument("--scene", default="lab", help="scene family")
    p.add_argument("--tasks", nargs="*", default=None, help="tasks (default: every task with an oracle)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--policy",
        action="append",
        default=None,
        metavar="[LABEL=]SPEC",
        help="policies to measure (default: oracle and vla=vla:untrained); oracle is the task's oracle, "
        f"{UNTRAINED} an untrained VLA checkpoint of the default config; any `egohumanoid eval` spec, "
        "e.g. vla:CHECKPOINT; a policy other than oracle counts as learned (the overhead target)",
    )
    p.add_argument(
        "--chunk-every",
        type=int,
        default=1,
        metavar="N",
        help="the policies infer on every Nth camera frame, as `eval --chunk-every` (default 1: every frame)",
    )
    p.add_argument(
        "--paths",
        default=",".join(PATHS),
        help=f"comma-separated trial paths to measure, in this order (default {','.join(PATHS)})",
    )


def _policies(items: list[str], tmp: Path) -> list[tuple[str, str]]:
    out = []
    for it in items:
        label, sep, spec = it.partition("=")
        if not sep or ":" in label:
            label, spec = it.split(":", 1)[0] if ":" in it else it, it
        if spec == UNTRAINED:
            from egohumanoid.bench.policy import untrained_checkpoint

            spec = f"vla:{untrained_checkpoint(tmp / 'untrained_vla')}"
        out.append((label, ALIASES.get(spec, spec)))
    return out


def summarize(recs: list[dict], wall: float, workers: int, learned: bool) -> dict:
    """The figures of one (task, policy, path) from its trial records."""
    n = len(recs)
    parts: dict[str, float] = {}
    for r in recs:
        for k, v in (r.get("cpu_breakdown_s") or {}).items():
            parts[k] = parts.get(k, 0.0) + v / n
    startup = sum((r.get("cpu_s") or {}).get("worker_startup", 0.0) for r in recs)
    trial_cpu = sum((r.get("cpu_s") or {}).get("trial_total", 0.0) for r in recs)
    cpu = (trial_cpu + startup) / max(1, n)
    inference = parts.get("policy", 0.0)
    overhead = cpu - inference
    sim_s = sum(r.get("sim_time_s") or 0.0 for r in recs) / max(1, n)
    per20 = wall / max(1, n) * TARGET_TRIALS / 60.0
    target = LEARNED_OVERHEAD_TARGET_CPU_S if learned else ORACLE_TARGET_CPU_S
    return {
        "trials": n,
        "workers": workers,
        "success": sum(bool(r["success"]) for r in recs),
        "errors": sum(1 for r in recs if r.get("error")),
        "ended": [r.get("ended") for r in recs],
        "sim_s_per_trial": sim_s,
        "cpu_s_per_trial": cpu,
        "inference_cpu_s_per_trial": inference,
        "overhead_cpu_s_per_trial": overhead,
        # what of the overhead is neither the MuJoCo step (with the fake's PD, base and grasp) nor rendering
        "overhead_beyond_physics_and_rendering_cpu_s_per_trial": overhead
        - parts.get("physics", 0.0)
        - parts.get("rendering", 0.0),
        "target": f"{'overhead' if learned else 'total'} <= {target:g} CPU s per trial",
        "meets_target": (overhead if learned else cpu) <= target,
        # in-process workers: their start-up (interpreter, imports), in cpu_s_per_trial spread over these trials
        "worker_startup_cpu_s": startup,
        "trial_cpu_s": [(r.get("cpu_s") or {}).get("trial_total") for r in recs],
        "sim_s_per_cpu_s": sim_s / cpu if cpu > 0 else None,
        "breakdown_cpu_s_per_trial": parts,
        "breakdown_fraction": {k: v / cpu for k, v in parts.items()} if cpu > 0 else {},
        "wall_s": wall,
        "trial_wall_s": [r.get("wall_s") for r in recs],
        "rollouts_per_hour": 3600.0 * n / wall if wall > 0 else None,
        "projected_20_trials_min": per20,
        # the same from CPU seconds alone: 20 trials on this many free cores (no other load)
        "projected_20_trials_min_from_cpu": TARGET_TRIALS * cpu / min(workers, os.cpu_count() or 1) / 60.0,
    }


def bench_one(
    task: str,
    family: str,
    policy: tuple[str, str],
    path: str,
    trials: int,
    workers: int,
    seed: int,
    out: Path,
    chunk_every: int = 1,
) -> dict:
    cfg = default_config().task(task)
    plan = EvalPlan(
        task,
        family,
        seed,
        [policy],
        trial_starts(task, family, seed, trials),
        out,
        cfg.instruction,
        cfg.time_limit_s,
        0,
        workers,
        path=path,
        chunk_every=chunk_every,
    )
    recs: list[dict] = []
    load0, t0 = os.getloadavg()[0], time.monotonic()
    Runner(plan, recs.append).run(pending_jobs(plan, []))
    wall = time.monotonic() - t0
    r = summarize(sorted(recs, key=lambda x: x["index"]), wall, workers, policy[1] != ALIASES["oracle"])
    r.update({"load_avg_1min_start": load0, "load_avg_1min_end": os.getloadavg()[0]})
    return r


def main(args: argparse.Namespace) -> int:
    from egohumanoid.tasks.oracle import ORACLES

    if not controller_binary().exists():
        print(f"bench eval: {controller_binary()} not built", file=sys.stderr)
        return 2
    tasks = args.tasks or list(ORACLES)
    paths = [p.strip() for p in str(args.paths).split(",") if p.strip()]
    bad = [t for t in tasks if t not in ORACLES]
    if bad:
        print(f"bench eval: no oracle for {', '.join(bad)} (oracles: {', '.join(ORACLES)})", file=sys.stderr)
        return 2
    if not paths or any(p not in PATHS for p in paths):
        print(f"bench eval: --paths takes {', '.join(PATHS)} (comma-separated), got {args.paths!r}", file=sys.stderr)
        return 2
    if args.trials < 1 or args.workers < 1 or args.chunk_every < 1:
        print("bench eval: --trials, --workers and --chunk-every must be >= 1", file=sys.stderr)
        return 2
    out = {
        "benchmark": "eval",
        "cores": os.cpu_count(),
        "scene": args.scene,
        "trials": args.trials,
        "workers": args.workers,
        "paths": paths,
        "chunk_every": args.chunk_every,
        "targets": {
            "oracle_cpu_s_per_trial": ORACLE_TARGET_CPU_S,
            "learned_overhead_cpu_s_per_trial": LEARNED_OVERHEAD_TARGET_CPU_S,
            "wall": f"{TARGET_TRIALS} trials in <= {TARGET_MIN:.0f} min",
        },
        "tasks": {},
    }
    with tempfile.TemporaryDirectory(prefix="bench_eval_") as tmp:
        policies = _policies(args.policy or list(DEFAULT_POLICIES), Path(tmp))
        out["policies"] = dict(policies)
        for task in tasks:
            out["tasks"][task] = {}
            for label, spec in policies:
                row = out["tasks"][task][label] = {}
                for path in paths:
                    print(
                        f"bench eval: {task}, {label}, --path {path}: {args.trials} trials, {args.workers} workers ...",
                        file=sys.stderr,
                    )
                    d = Path(tmp) / task / label / path
                    row[path] = bench_one(
                        task, args.scene, (label, spec), path, args.trials, args.workers, args.seed, d, args.chunk_every
                    )
                if "inproc" in row and "lcm" in row and row["inproc"]["cpu_s_per_trial"] > 0:
                    row["lcm_over_inproc_cpu"] = row["lcm"]["cpu_s_per_trial"] / row["inproc"]["cpu_s_per_trial"]
    if args.json:
        print(json.dumps(out))
    else:
        for task, pols in out["tasks"].items():
            for label, row in pols.items():
                for path in paths:
                    r = row[path]
                    print(
                        f"{task} {label} --path {path}: {r['cpu_s_per_trial']:.2f} CPU s/trial (inference "
                        f"{r['inference_cpu_s_per_trial']:.2f}, overhead {r['overhead_cpu_s_per_trial']:.2f}; "
                        f"{r['target']}: {'met' if r['meets_target'] else 'NOT met'}), {r['sim_s_per_trial']:.1f} sim s, "
                        f"{r['success']}/{r['trials']} success, {r['errors']} errors, {r['wall_s']:.0f} s wall "
                        f"(load {r['load_avg_1min_start']:.1f})"
                    )
    return 0
