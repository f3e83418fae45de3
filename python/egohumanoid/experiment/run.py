"""Running a plan's stages (experiment/stages.py) in order, resumably, with the cost first.

``run_plan`` prints the estimate of the work left (measured rates where there are some), refuses a
plan over the budget unless forced, then runs every stage that is not done, one at a time, each in
a child process whose output is forwarded line by line (prefixed) and kept in
``<plan dir>/logs/<stage>.log``. A stage's CPU is its child's (and their children's) rusage; each
finished stage adds a ledger line and its measured rate. One run of a plan at a time (a lock in the
plan folder); ``status`` reads that lock to say what is running.
"""

from __future__ import annotations

import fcntl
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

from egohumanoid.experiment import cost
from egohumanoid.experiment.plan import Plan
from egohumanoid.experiment.stages import Stage, TrainStage, plan_dir, stages

LOCK_FILE, RUNNING_FILE = "run.lock", "running.json"


class StageFailed(RuntimeError):
    """A stage's command exited non-zero; the message names it and its log."""


def _children_cpu_s() -> float:
    u = resource.getrusage(resource.RUSAGE_CHILDREN)
    return u.ru_utime + u.ru_stime


def estimate(plan: Plan, data_dir: Path, workers: int = 2, rates: cost.Rates | None = None) -> list[dict]:
    """Per stage: key, kind, done, estimated CPU-s left and the rate's source (``rates``: those
    measured under ``data_dir`` by default)."""
    rates = rates or cost.Rates(data_dir)
    out = []
    for s in stages(plan, data_dir, workers):
        d = s.done()
        c, src = (0.0, "-") if d else s.estimate_cpu_s(rates)
        out.append({"key": s.key, "kind": s.kind, "done": d, "cpu_s": c, "source": src})
    return out


def format_estimate(rows: list[dict], cores: int) -> str:
    by: dict[str, list] = {}
    for r in rows:
        by.setdefault(r["kind"], []).append(r)
    lines = ["estimated cost of the work left (CPU rates: measured here where any, else the stated defaults):"]
    total = 0.0
    for kind, rs in by.items():
        c = sum(r["cpu_s"] for r in rs)
        total += c
        left = sum(not r["done"] for r in rs)
        srcs = sorted({r["source"] for r in rs if not r["done"]} - {"-"})
        lines.append(
            f"  {kind:8s} {left:4d} of {len(rs):4d} left  {cost.fmt_hours(c):>14s}  ({', '.join(srcs) or 'done'})"
        )
    lines.append(
        f"  total {cost.fmt_hours(total)}, ~{total / 3600 / max(1, cores):.2f} h of wall time on {cores} idle cores"
    )
    return "\n".join(lines)


def _run_one(stage: Stage, log_path: Path, rates: cost.Rates, ledger: cost.Ledger, prefix: str) -> None:
    if isinstance(stage, TrainStage):
        stage.prepare()
    cmd = stage.command()
    before = stage.before()
    log_path.parent.mkdir(parents=True, exist_ok=True)
    t0, c0 = time.monotonic(), _children_cpu_s()
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    with open(log_path, "a") as log:
        log.write(f"$ {' '.join(cmd)}\n")
        log.flush()
        p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, bufsize=1)
        for line in p.stdout:
            log.write(line)
            log.flush()
            print(f"{prefix}| {line.rstrip()[:300]}", file=sys.stderr, flush=True)
        rc = p.wait()
    cpu, wall = _children_cpu_s() - c0, time.monotonic() - t0
    if rc != 0:
        raise StageFailed(f"{stage.key}: `{' '.join(cmd[2:5])} ...` exited with status {rc}; its log: {log_path}")
    stage.after()
    if not stage.done():
        raise StageFailed(f"{stage.key}: the command finished but the stage is not complete; its log: {log_path}")
    units = stage.measure(rates, cpu, before)
    ledger.add(stage.kind, stage.key, cpu, wall, **units)


def run_plan(plan: Plan, data_dir: Path, budget_h: float | None, force: bool, workers: int = 2) -> int:
    """Run what is left of ``plan``; 0 when all is done, 3 refused over budget, 1 a stage failed."""
    pd = plan_dir(data_dir, plan)
    pd.mkdir(parents=True, exist_ok=True)
    rows = estimate(plan, data_dir, workers)
    print(format_estimate(rows, os.cpu_count() or 1), file=sys.stderr)
    left_h = sum(r["cpu_s"] for r in rows) / 3600
    if budget_h is not None and left_h > budget_h and not force:
        print(
            f"experiment run: the plan's work left is estimated at {left_h:.2f} CPU-h, over --budget {budget_h:g}; "
            "pass --force to run it anyway, or a smaller --scale",
            file=sys.stderr,
        )
        return 3
    lock = open(pd / LOCK_FILE, "w")  # noqa: SIM115 - held for the whole run
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        print(f"experiment run: another run of this plan is going on ({pd / RUNNING_FILE})", file=sys.stderr)
        return 1
    from egohumanoid.experiment.results import collect, provenance, write_json

    started = provenance()  # the code that runs the stages is the checkout's now, not at the end
    rates, ledger = cost.Rates(data_dir), cost.Ledger(pd / "ledger.jsonl")
    todo = [s for s in stages(plan, data_dir, workers) if not s.done()]
    try:
        for i, s in enumerate(todo):
            est, _ = s.estimate_cpu_s(rates)
            (pd / RUNNING_FILE).write_text(json.dumps({"pid": os.getpid(), "stage": s.key, "since": time.time()}))
            print(
                f"experiment: [{i + 1}/{len(todo)}] {s.key} (estimated {cost.fmt_hours(est)})",
                file=sys.stderr,
                flush=True,
            )
            t0 = time.monotonic()
            _run_one(s, pd / "logs" / f"{s.key.replace('/', '_')}.log", rates, ledger, "  ")
            print(f"experiment: [{i + 1}/{len(todo)}] {s.key} done in {time.monotonic() - t0:.0f} s", file=sys.stderr)
    except StageFailed as e:
        print(f"experiment run: {e}", file=sys.stderr)
        return 1
    finally:
        (pd / RUNNING_FILE).unlink(missing_ok=True)
        lock.close()
    res = collect(plan, data_dir)
    res["provenance"] = {
        **started,
        "finished": res["provenance"]["written"],
        "load_average_end": res["provenance"]["load_average"],
    }
    write_json(pd / "results.json", res)
    print(f"experiment run: all {len(rows)} stages done -> {pd / 'results.json'}", file=sys.stderr)
    return 0


def running_stage(plan: Plan, data_dir: Path) -> str | None:
    """The stage a live run of the plan is on, or None (nothing holds the plan's lock)."""
    pd = plan_dir(data_dir, plan)
    if not (pd / LOCK_FILE).exists():
        return None
    with open(pd / LOCK_FILE, "w") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            r = pd / RUNNING_FILE
            return json.loads(r.read_text())["stage"] if r.exists() else "(starting)"
        fcntl.flock(f, fcntl.LOCK_UN)
    return None


def status(plan: Plan, data_dir: Path, workers: int = 2) -> dict:
    """Done / running / left per stage kind, CPU-h spent (the ledger) and estimated left."""
    rows = estimate(plan, data_dir, workers)
    run = running_stage(plan, data_dir)
    led = cost.Ledger(plan_dir(data_dir, plan) / "ledger.jsonl")
    out = {"plan": plan.name, "scale": plan.scale, "running": run, "kinds": {}, "stages": []}
    for r in rows:
        st = "done" if r["done"] else ("running" if r["key"] == run else "left")
        out["stages"].append({**r, "state": st})
        k = out["kinds"].setdefault(r["kind"], {"done": 0, "running": 0, "left": 0, "est_left_cpu_h": 0.0})
        k[st] += 1
        k["est_left_cpu_h"] += r["cpu_s"] / 3600
    out["spent_cpu_h"] = led.cpu_hours()
    out["est_left_cpu_h"] = sum(r["cpu_s"] for r in rows) / 3600
    return out


def format_status(st: dict) -> str:
    lines = [f"plan {st['plan']} (scale {st['scale']:g})" + (f": running {st['running']}" if st["running"] else "")]
    lines.append(f"  {'stage':8s} {'done':>5s} {'running':>8s} {'left':>5s} {'spent':>12s} {'est. left':>12s}")
    for kind, k in st["kinds"].items():
        spent = st["spent_cpu_h"].get(kind, 0.0)
        lines.append(
            f"  {kind:8s} {k['done']:5d} {k['running']:8d} {k['left']:5d} {spent:8.3f} CPU-h {k['est_left_cpu_h']:8.3f} CPU-h"
        )
    lines.append(
        f"  total spent {st['spent_cpu_h'].get('total', 0.0):.3f} CPU-h, estimated left {st['est_left_cpu_h']:.3f} CPU-h"
    )
    for s in st["stages"]:
        if s["state"] != "done":
            lines.append(f"    {s['state']:7s} {s['key']}")
    return "\n".join(lines)
