"""``egohumanoid dataset status DIR``: where a (long, resumable) ``dataset build`` stands.

Reads every episode's ``outcome.json`` under ``DIR/<task>/episodes/{robot,human}/`` (the build's
markers of finished episodes; nothing is run) and prints per task and kind: finished, kept, kept out
(with the reasons), unfinished folders (running, or killed before they finished: a resumed build
redoes them), frames, CPU seconds per finished episode, and against the build's default sizes (or
``--robot-episodes`` / ``--human-episodes``) how many are left and what they will take on this
machine's cores at that pace. ``--json`` prints one JSON object instead.
"""

from __future__ import annotations

import json
import os
import sys
from collections import Counter
from pathlib import Path

from egohumanoid.dataset.jobs import load_outcome
from egohumanoid.tasks.config import TASKS


def add_arguments(p) -> None:
    p.add_argument("out", type=Path, help="the build's --out folder")
    p.add_argument("--robot-episodes", type=int, default=50, help="robot episodes asked per task (default 50)")
    p.add_argument("--human-episodes", type=int, default=150, help="human episodes asked per task (default 150)")
    p.add_argument(
        "--cores", type=int, default=os.cpu_count() or 1, help="cores for the estimate (default: this machine's)"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _cpu_s(o) -> float:
    """CPU seconds the episode took (its stages' ``*_cpu``; wall seconds where a stage has none)."""
    s = o.seconds_per_stage
    stages = {k for k in s if not k.endswith("_cpu")}
    return float(sum(s.get(f"{k}_cpu", s[k]) for k in stages))


def status(out: Path, asked: dict[str, int], cores: int) -> dict:
    out = Path(out)
    if not out.is_dir():
        raise FileNotFoundError(f"{out} is not a folder (give the --out of a dataset build)")
    tasks = {}
    for task in TASKS:
        for kind in ("robot", "human"):
            root = out / task / "episodes" / kind
            dirs = sorted(d for d in root.glob("*") if d.is_dir()) if root.is_dir() else []
            outs = [o for o in (load_outcome(d) for d in dirs) if o is not None]
            if not dirs:
                continue
            kept = [o for o in outs if o.ok]
            cpu = [_cpu_s(o) for o in outs]
            mean_cpu = sum(cpu) / len(cpu) if cpu else None
            left = max(0, asked[kind] - len(outs))
            tasks.setdefault(task, {})[kind] = {
                "finished": len(outs),
                "kept": len(kept),
                "kept_out": len(outs) - len(kept),
                "yield": len(kept) / len(outs) if outs else None,
                "unfinished": len(dirs) - len(outs),
                "frames": int(sum(o.frames for o in kept)),
                "cpu_s_per_episode": mean_cpu,
                "asked": asked[kind],
                "left": left,
                "hours_left_on_cores": None if mean_cpu is None else left * mean_cpu / cores / 3600.0,
                "reasons": dict(Counter((o.reason or "")[:120] for o in outs if not o.ok).most_common(5)),
            }
    total = sum(k["hours_left_on_cores"] or 0.0 for t in tasks.values() for k in t.values())
    return {
        "out": str(out),
        "cores": cores,
        "tasks": tasks,
        "hours_left_on_cores": total,
        "note": "hours left: left episodes x CPU s per finished episode / cores (tasks and kinds not started "
        "yet are not counted)",
    }


def main(args) -> int:
    try:
        res = status(args.out, {"robot": args.robot_episodes, "human": args.human_episodes}, max(1, args.cores))
    except FileNotFoundError as e:
        print(f"dataset status: {e}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(res, indent=1))
        return 0
    print(
        f"{'task':18s} {'kind':6s} {'done':>5s} {'kept':>5s} {'out':>4s} {'yield':>6s} {'open':>5s} {'frames':>7s} "
        f"{'CPU s/ep':>8s} {'left':>5s} {'h left':>6s}"
    )
    for task, kinds in res["tasks"].items():
        for kind, k in kinds.items():
            y = "-" if k["yield"] is None else f"{100 * k['yield']:.0f}%"
            c = "-" if k["cpu_s_per_episode"] is None else f"{k['cpu_s_per_episode']:.1f}"
            h = "-" if k["hours_left_on_cores"] is None else f"{k['hours_left_on_cores']:.2f}"
            print(
                f"{task:18s} {kind:6s} {k['finished']:5d} {k['kept']:5d} {k['kept_out']:4d} {y:>6s} {k['unfinished']:5d} "
                f"{k['frames']:7d} {c:>8s} {k['left']:5d} {h:>6s}"
            )
            for reason, n in k["reasons"].items():
                print(f"    kept out x{n}: {reason}")
    print(
        f"about {res['hours_left_on_cores']:.1f} h left on {res['cores']} cores for the started tasks and kinds "
        f"(asked: {args.robot_episodes} robot + {args.human_episodes} human per task)"
    )
    return 0
