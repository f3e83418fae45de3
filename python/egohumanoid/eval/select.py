"""``egohumanoid select RUN --task T --seed S``: pick a training run's checkpoint by closed-loop score.

One rule for every model (issue 23): each checkpoint of the run (``RUN/checkpoints/step_*``, EMA
weights) is evaluated by ``egohumanoid eval`` on the same ``--trials`` lab validation starts of
``--seed`` (at most 10: selection must stay cheaper than the evaluation it precedes), and the one with
the highest Average Score is chosen; ties go to the higher success rate, then to the later step
(more training). The validation starts must be disjoint from the training starts (eval/seeds.py
checks it) and are written to ``RUN/selection.json``, so a later evaluation on them is refused: the
eval seed must be another one. ``--export DIR`` copies the chosen checkpoint's inference files
(EMA weights, config, norm stats, meta) and the selection record to DIR, a few MB, e.g.
``models/checkpoints/pillow_placement_robot_only/``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from egohumanoid.eval.seeds import SELECTION_FILE

MAX_TRIALS = 10
#: The files of a checkpoint that inference needs (not train_state.safetensors: raw weights + AdamW).
INFERENCE_FILES = ("model.safetensors", "config.json", "norm_stats.json", "meta.json")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run", type=Path, help="an `egohumanoid train` run folder (its checkpoints/step_*)")
    p.add_argument("--task", required=True, help="the task the candidates are scored on")
    p.add_argument("--seed", type=int, required=True, help="seed of the lab validation starts (not the eval seed)")
    p.add_argument("--trials", type=int, default=MAX_TRIALS, help=f"validation trials per checkpoint (<= {MAX_TRIALS})")
    p.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1), help="trials run in parallel")
    p.add_argument("--steps", default=None, help="only these checkpoint steps (comma-separated; default: all)")
    p.add_argument("--time-limit", type=float, default=None,
                   help="simulated seconds per validation trial (default: the task's; a smoke run's short one)")  # fmt: skip
    p.add_argument("--export", type=Path, default=None, help="copy the chosen checkpoint's inference files here")
    p.add_argument(
        "--chunk-every",
        type=int,
        default=None,
        metavar="N",
        help="the candidates infer on every Nth camera frame, as `eval --chunk-every` (default: config/policy.yaml's)",
    )


def choose(candidates: list[dict]) -> dict:
    """The rule: highest Average Score, then success rate, then the later step."""
    if not candidates:
        raise ValueError("no candidates to choose from")
    return max(candidates, key=lambda c: (c["average_score"], c["success_rate"], c["step"]))


def export(checkpoint: Path, selection: dict, out: Path) -> Path:
    """The chosen checkpoint's inference files and the selection record, written to ``out`` atomically."""
    out = Path(out)
    tmp = out.with_name(f".{out.name}.tmp{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for f in INFERENCE_FILES:
        shutil.copy2(Path(checkpoint) / f, tmp / f)
    (tmp / SELECTION_FILE).write_text(json.dumps(selection, indent=1))
    if out.exists():
        shutil.rmtree(out)
    tmp.rename(out)
    return out


def main(args: argparse.Namespace) -> int:
    run = args.run.expanduser().resolve()
    cks = sorted((run / "checkpoints").glob("step_*"))
    if args.steps:
        want = {int(s) for s in args.steps.split(",")}
        cks = [c for c in cks if int(c.name.split("_")[1]) in want]
    if not cks:
        print(f"egohumanoid select: {run} has no checkpoints{' of those steps' if args.steps else ''}", file=sys.stderr)
        return 2
    if not 1 <= args.trials <= MAX_TRIALS:
        print(f"egohumanoid select: --trials must be 1..{MAX_TRIALS}, got {args.trials}", file=sys.stderr)
        return 2
    if args.time_limit is not None and not args.time_limit > 0:
        print(f"egohumanoid select: --time-limit must be > 0 s, got {args.time_limit}", file=sys.stderr)
        return 2
    (run / SELECTION_FILE).unlink(missing_ok=True)  # a stale record would make its own starts refused
    ev = run / (f"selection-eval-seed{args.seed}" + (f"-every{args.chunk_every}" if args.chunk_every else ""))
    cmd = [sys.executable, "-m", "egohumanoid.cli", "eval", "--task", args.task, "--scene", "lab"]
    cmd += ["--seed", str(args.seed), "--trials", str(args.trials), "--workers", str(args.workers), "--out", str(ev)]
    if args.chunk_every is not None:
        cmd += ["--chunk-every", str(args.chunk_every)]
    if args.time_limit is not None:
        cmd += ["--time-limit", f"{args.time_limit:g}"]
    for c in cks:
        cmd += ["--policy", f"{c.name}=vla:{c}"]
    r = subprocess.run(cmd)
    if r.returncode != 0:
        print(f"egohumanoid select: the validation eval failed (status {r.returncode})", file=sys.stderr)
        return r.returncode
    res = json.loads((ev / "results.json").read_text())
    cands = [
        {
            "step": int(p["label"].split("_")[1]),
            "path": str(run / "checkpoints" / p["label"]),
            "average_score": float(p["average_score"]["value"]),
            "success_rate": float(p["success"]["rate"]),
            "trials": int(p["trials"]),
        }
        for p in res["policies"]
    ]
    best = choose(cands)
    every = json.loads((ev / "eval.json").read_text()).get("chunk_every", 1)
    if isinstance(every, dict) and len(set(every.values())) == 1:
        every = next(iter(every.values()))  # one N for every candidate (the usual case)
    selection = {
        "rule": "highest Average Score on the lab validation starts, then success rate, then the later step",
        "task": args.task,
        "scene": "lab",
        "seed": args.seed,
        "trials": args.trials,
        "chunk_every": every,
        "time_limit_s": res["time_limit_s"],
        "starts": res["starts"],
        "candidates": cands,
        "selected": best,
        "eval": str(ev / "results.json"),
    }
    (run / SELECTION_FILE).write_text(json.dumps(selection, indent=1))
    for c in cands:
        mark = "  <- selected" if c is best else ""
        print(
            f"step {c['step']:7d}: Average Score {c['average_score']:.2f}, success {c['success_rate']:.2f} "
            f"({c['trials']} trials){mark}"
        )
    if args.export:
        out = export(Path(best["path"]), selection, args.export)
        print(f"exported {best['path']} -> {out}")
    return 0
