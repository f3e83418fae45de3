#!/usr/bin/env python3
"""Run a task's oracle through the real stack for a list of trial seeds and score each run with the
referee (the evidence behind the README's oracle table, until `egohumanoid eval` exists).

Each trial: `egohumanoid tasks scene` (the style is chosen by the trial seed, as that command does),
`egohumanoid run --scene file:P --lockstep --policy python:egohumanoid.tasks.oracle:from_env
--record DIR` (its own network namespace, so parallel trials do not share LCM traffic), then
`egohumanoid tasks referee DIR`. Results are appended to OUT/results.jsonl (a re-run skips the
seeds already there); the summary (success and per-stage consecutive rates per family, failure
reasons) is printed as JSON.

    .venv/bin/python scripts/oracle_trials.py --task toy_transfer --family lab --seeds 0-19 --out /tmp/toy
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from egohumanoid.tasks.config import default_config
from egohumanoid.tasks.scene import write_task_scene

CLI = [sys.executable, "-m", "egohumanoid.cli"]


def seeds(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b) + 1)) if b else [int(a)]
    return out


def trial(task: str, family: str, seed: int, out: Path, duration: float) -> dict:
    scene = write_task_scene(out / "scenes", task, family, seed)
    run_dir = out / "runs" / f"{family}-{seed}"
    env = dict(os.environ, EGOHUMANOID_TASK_SCENE=str(scene), MUJOCO_GL="egl")
    nice = ["nice", "-n", "10"]
    r = subprocess.run(
        nice
        + CLI
        + [
            "run",
            "--scene",
            f"file:{scene}",
            "--lockstep",
            "--duration",
            str(duration),
            "--policy",
            "python:egohumanoid.tasks.oracle:from_env",
            "--record",
            str(run_dir),
            "--no-plot",
        ],
        capture_output=True,
        text=True,
        env=env,
    )
    if r.returncode != 0:
        return {"family": family, "seed": seed, "error": f"run failed ({r.returncode}): {r.stderr[-500:]}"}
    f = subprocess.run(nice + CLI + ["tasks", "referee", str(run_dir)], capture_output=True, text=True, env=env)
    if f.returncode != 0:
        return {"family": family, "seed": seed, "error": f"referee failed ({f.returncode}): {f.stderr[-500:]}"}
    res = json.loads(f.stdout)
    return {"family": family, "seed": seed, "scene": scene.name, "duration_s": duration, **res}


def summary(rows: list[dict]) -> dict:
    out = {}
    for fam in sorted({r["family"] for r in rows}):
        rs = [r for r in rows if r["family"] == fam]
        ok = [r for r in rs if "error" not in r]
        stages = list(ok[0]["stages"]) if ok else []
        out[fam] = {
            "trials": len(rs),
            "success": sum(bool(r.get("success")) for r in rs),
            "average_score": round(sum(r.get("score", 0.0) for r in rs) / max(len(rs), 1), 3),
            "stage_rates": {s: round(sum(bool(r["stages"][s]) for r in ok) / max(len(rs), 1), 3) for s in stages},
            "failures": [
                {
                    "seed": r["seed"],
                    "scene": r.get("scene"),
                    **({"error": r["error"]} if "error" in r else r["failure"] or {}),
                }
                for r in rs
                if not r.get("success")
            ],
            "end_s": sorted(round(r["t_end_s"], 1) for r in ok if r.get("success")),
        }
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--task", required=True)
    p.add_argument("--family", action="append", required=True, help="lab | generalized | heldout (repeatable)")
    p.add_argument("--seeds", default="0-19", help="e.g. 0-19 or 0,3,5-7")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--jobs", type=int, default=2, help="trials in parallel (2 cores: at most 2)")
    p.add_argument("--duration", type=float, default=None, help="seconds per trial (default: the task's time limit)")
    a = p.parse_args(argv)
    duration = a.duration or default_config().task(a.task).time_limit_s
    a.out.mkdir(parents=True, exist_ok=True)
    log = a.out / "results.jsonl"
    done = [json.loads(x) for x in log.read_text().splitlines()] if log.exists() else []
    have = {(r["family"], r["seed"]) for r in done}
    todo = [(f, s) for f in a.family for s in seeds(a.seeds) if (f, s) not in have]
    with ThreadPoolExecutor(max_workers=a.jobs) as ex:
        for res in ex.map(lambda fs: trial(a.task, fs[0], fs[1], a.out, duration), todo):
            with log.open("a") as fh:
                fh.write(json.dumps(res) + "\n")
            print(
                f"{res['family']} {res['seed']}: {'ok' if res.get('success') else res.get('failure') or res.get('error')}",
                file=sys.stderr,
                flush=True,
            )
            done.append(res)
    want = {(f, s) for f in a.family for s in seeds(a.seeds)}
    print(json.dumps(summary([r for r in done if (r["family"], r["seed"]) in want]), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
