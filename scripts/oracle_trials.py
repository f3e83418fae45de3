#!/usr/bin/env python3
"""Run a task's oracle through the real stack on trial seeds and score each run with the referee
(the stop-gap until ``egohumanoid eval`` exists): per seed ``egohumanoid tasks scene``, a lock-step
``egohumanoid run`` (its own network namespace, so parallel runs do not share LCM traffic) and
``egohumanoid tasks referee``; one JSON line per trial appended to OUT/results.jsonl (seeds
already there are skipped: an interrupted batch resumes), then a summary on stdout.

    .venv/bin/python scripts/oracle_trials.py --task cart_stowing --family lab --seeds 0-19 --out /tmp/cart-lab
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

EGO = [sys.executable, "-m", "egohumanoid.cli"]


def _seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


def trial(task: str, family: str, seed: int, duration: float, out: Path) -> dict:
    scene = subprocess.run([*EGO, "tasks", "scene", "--task", task, "--family", family, "--trial-seed", str(seed),
                            "--out", str(out / "scenes")], capture_output=True, text=True, check=True).stdout.strip()
    run_dir = out / "runs" / f"{family}-{seed}"
    env = dict(os.environ, EGOHUMANOID_TASK_SCENE=scene)
    r = subprocess.run(["nice", *EGO, "run", "--scene", f"file:{scene}", "--lockstep", "--duration", str(duration),
                        "--policy", "python:egohumanoid.tasks.oracle:from_env", "--record", str(run_dir), "--no-plot"],
                       capture_output=True, text=True, env=env)
    if r.returncode != 0:
        return {"seed": seed, "family": family, "success": False, "error": r.stderr[-2000:]}
    f = subprocess.run(["nice", *EGO, "tasks", "referee", str(run_dir)], capture_output=True, text=True, env=env)
    if f.returncode != 0:
        return {"seed": seed, "family": family, "success": False, "error": f.stderr[-2000:]}
    return {"seed": seed, "family": family, **json.loads(f.stdout)}


def summary(rows: list[dict]) -> dict:
    ok = sum(bool(r.get("success")) for r in rows)
    stages = collections.Counter()
    reasons = collections.Counter()
    for r in rows:
        for k, v in (r.get("stages") or {}).items():
            stages[k] += bool(v)
        if not r.get("success"):
            why = r.get("error") or (r.get("failure") or {}).get("reason") or "time limit / did not finish"
            first_undone = next((k for k, v in (r.get("stages") or {}).items() if not v), None)
            reasons[f"{first_undone}: {why}" if first_undone else why] += 1
    return {"trials": len(rows), "success": ok, "rate": ok / max(len(rows), 1),
            "stage_rates": {k: v / len(rows) for k, v in stages.items()}, "failures": dict(reasons),
            "seeds_failed": sorted(r["seed"] for r in rows if not r.get("success"))}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--task", required=True)
    p.add_argument("--family", default="lab", choices=("lab", "generalized", "heldout"))
    p.add_argument("--seeds", default="0-19", help="e.g. 0-19 or 0,3,5-7")
    p.add_argument("--duration", type=float, default=60.0, help="simulated seconds per trial (the task's time limit)")
    p.add_argument("--parallel", type=int, default=2, help="trials at once (2 cores: at most 2)")
    p.add_argument("--out", type=Path, required=True)
    a = p.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    res = a.out / "results.jsonl"
    done = {json.loads(x)["seed"] for x in res.read_text().splitlines()} if res.exists() else set()
    todo = [s for s in _seeds(a.seeds) if s not in done]
    with ThreadPoolExecutor(max_workers=max(1, a.parallel)) as pool:
        for row in pool.map(lambda s: trial(a.task, a.family, s, a.duration, a.out), todo):
            with res.open("a") as f:
                f.write(json.dumps(row) + "\n")
            print(f"seed {row['seed']}: {'success' if row.get('success') else 'FAIL'}", file=sys.stderr, flush=True)
    wanted = set(_seeds(a.seeds))
    rows = [r for r in map(json.loads, res.read_text().splitlines()) if r["seed"] in wanted]
    print(json.dumps({"task": a.task, "family": a.family, **summary(rows)}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
