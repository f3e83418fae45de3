#!/usr/bin/env python3
"""The VLA overfit check (issue 11): build a few demonstration episodes, train the local VLA on them,
evaluate it with ``egohumanoid eval`` on those episodes' own starts in the lab scene, and print the
stage-1 rate.

    scripts/netns.sh .venv/bin/python scripts/overfit_check.py --task pillow_placement --episodes 3 --out /tmp/of

Steps (each an ordinary command, printed before it runs; every step reuses what an earlier run of the
same command left in OUT, so a second run only redoes what is missing):

1. ``egohumanoid dataset build --task T --robot-episodes N --human-episodes 0 --seed S`` -> OUT/ds
   (lab scenes; episodes that fail a stage are left out, so fewer than N may be kept);
2. ``egohumanoid train --config overfit --dataset OUT/ds/T/robot`` -> OUT/run-NAME (skipped when that
   folder holds a finished run; ``--set KEY=VALUE`` is passed on, ``--name`` names the run);
3. ``python -m egohumanoid.learn.openloop`` (does the model reproduce its training actions on their
   own frames?) -> OUT/run-NAME/openloop.json;
4. ``egohumanoid eval --task T --scene lab --policy vla:OUT/run-NAME --trial-seeds <the kept
   episodes' trial seeds>`` -> OUT/eval-NAME.

Writes OUT/overfit_check-NAME.json (the dataset, training, open-loop and eval figures) and prints
one line per step and the stage rates. Exit status 0 when every start completed stage 1.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "egohumanoid.cli"]
NETNS = [str(ROOT / "scripts" / "netns.sh")]


def _run(cmd: list[str], capture: bool = False) -> subprocess.CompletedProcess:
    print("+ " + " ".join(cmd), file=sys.stderr, flush=True)
    r = subprocess.run(["nice", "-n", "10"] + cmd, text=True, stdout=subprocess.PIPE if capture else None)
    if r.returncode != 0:
        raise SystemExit(f"overfit_check: step failed (exit {r.returncode}): {' '.join(cmd)}")
    return r


def _cpu_children_s() -> float:
    import resource

    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="pillow_placement")
    p.add_argument("--episodes", type=int, default=3, help="robot episodes to build (kept ones are trained on)")
    p.add_argument("--seed", type=int, default=0, help="dataset build seed (trial seeds S*100000 + i)")
    p.add_argument("--config", default="overfit", help="training config (learn/configs.py)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="training config override")
    p.add_argument("--name", default=None, help="names the run and eval folders (default: the config)")
    p.add_argument("--workers", type=int, default=1, help="dataset build and eval workers")
    p.add_argument("--video", type=int, default=0, metavar="K", help="eval videos of the first K trials")
    p.add_argument("--out", type=Path, required=True)
    a = p.parse_args(argv)
    out = a.out.resolve()
    name = a.name or a.config
    report: dict = {
        "task": a.task,
        "config": a.config,
        "overrides": a.set,
        "name": name,
        "load_average_start": list(os.getloadavg()),
    }
    t0, c0 = time.monotonic(), _cpu_children_s()

    ds = out / "ds"
    _run(
        NETNS
        + CLI
        + [
            "dataset",
            "build",
            "--task",
            a.task,
            "--robot-episodes",
            str(a.episodes),
            "--human-episodes",
            "0",
            "--seed",
            str(a.seed),
            "--workers",
            str(a.workers),
            "--no-plot",
            "--out",
            str(ds),
        ]
    )
    robot = ds / a.task / "robot"
    episodes = [json.loads(line) for line in (robot / "meta" / "episodes.jsonl").read_text().splitlines() if line]
    seeds = [int(e["trial_seed"]) for e in episodes]
    report["dataset"] = {
        "path": str(robot),
        "episodes": len(episodes),
        "trial_seeds": seeds,
        "frames": sum(int(e["length"]) for e in episodes),
        "tiers": [e.get("operator_tier") for e in episodes],
        "wall_s": time.monotonic() - t0,
        "cpu_s": _cpu_children_s() - c0,
    }
    print(f"overfit_check: {len(episodes)} episodes kept of {a.episodes}, trial seeds {seeds}", file=sys.stderr)

    run = out / f"run-{name}"
    _t1, c1 = time.monotonic(), _cpu_children_s()
    if (run / "summary.json").exists():
        print(f"overfit_check: {run} holds a finished run: reusing it", file=sys.stderr)
    else:
        sets = [x for s in a.set for x in ("--set", s)]
        _run(CLI + ["train", "--config", a.config, "--dataset", str(robot), *sets, "--out", str(run)])
    train = json.loads((run / "summary.json").read_text())
    report["train"] = {
        **{
            k: train.get(k)
            for k in (
                "step",
                "loss",
                "flow",
                "bins",
                "gripper",
                "precision",
                "robot_frames",
                "idle_frames_dropped",
                "wall_s",
                "checkpoint",
            )
        },
        "cpu_s": _cpu_children_s() - c1,
        "load_average": list(os.getloadavg()),
    }

    ol = run / "openloop.json"
    if not ol.exists():
        r = _run(CLI[:2] + ["egohumanoid.learn.openloop", str(run), str(robot), "--steps", "1", "--json"], capture=True)
        ol.write_text(r.stdout)
    openloop = json.loads(ol.read_text())
    report["openloop"] = {
        "bins_exact_kept": openloop["bins_exact_kept"],
        "gripper_exact_kept": openloop["gripper_exact_kept"],
        "episodes": [
            {
                k: e[k]
                for k in ("trial_seed", "bins_exact", "path_end_demo_xy_yaw", "path_end_pred_xy_yaw", "path_max_gap_m")
            }
            for e in openloop["episodes"]
        ],
    }

    ev = out / f"eval-{name}"
    t2, c2 = time.monotonic(), _cpu_children_s()
    _run(
        NETNS
        + CLI
        + [
            "eval",
            "--task",
            a.task,
            "--scene",
            "lab",
            "--policy",
            f"vla:{run}",
            "--trial-seeds",
            ",".join(map(str, seeds)),
            "--allow-training-starts",  # an overfit check evaluates on its own training starts
            "--workers",
            str(a.workers),
            "--video",
            str(a.video),
            "--out",
            str(ev),
        ]
    )
    res = json.loads((ev / "results.json").read_text())
    trials = [json.loads(line) for line in (ev / "trials.jsonl").read_text().splitlines() if line.strip()]
    report["eval"] = {
        "path": str(ev),
        "wall_s": time.monotonic() - t2,
        "cpu_s": _cpu_children_s() - c2,
        "results": _stage_summary(res["policies"][0], trials),
        "load_average_end": list(os.getloadavg()),
    }
    report["wall_s"] = time.monotonic() - t0
    (out / f"overfit_check-{name}.json").write_text(json.dumps(report, indent=1))
    s = report["eval"]["results"]
    print(json.dumps(report["eval"]["results"]))
    print(
        f"overfit_check: stage 1 ({s['stage_names'][0]}) {s['stage1']} on the {len(seeds)} training starts; "
        f"success {s['success']}; trained {train['step']} steps to loss {train['loss']:.4f} in "
        f"{train['wall_s']:.0f} s; open-loop bins exact {openloop['bins_exact_kept']:.3f}",
        file=sys.stderr,
    )
    return 0 if s["stage1_k"] == len(seeds) else 1


def _stage_summary(pol: dict, records: list[dict]) -> dict:
    """k/n per stage (consecutive: the tracker scores S_k only after S_1..S_(k-1)) and success, from one
    policy's results.json entry; the final pelvis position from its trials.jsonl records."""
    trials = pol["per_trial"]
    names = [s["name"] for s in pol["stages"]]
    n = len(trials)
    k = [sum(1 for t in trials if all(t["stages"][s] for s in names[: i + 1])) for i in range(len(names))]
    base = {r["trial_seed"]: r.get("final_base") for r in records}
    return {
        "stage_names": names,
        "n": n,
        "stage1_k": k[0] if k else 0,
        "stage1": f"{k[0] if k else 0}/{n}",
        "stages": {s: f"{k[i]}/{n}" for i, s in enumerate(names)},
        "success": f"{sum(1 for t in trials if t['success'])}/{n}",
        "per_trial": [
            {
                "trial_seed": t["trial_seed"],
                "stages": t["stages"],
                "ended": t.get("ended"),
                "failure": t.get("failure"),
                "t_end_s": t.get("t_end_s"),
                "final_base": base.get(t["trial_seed"]),
            }
            for t in trials
        ],
    }


if __name__ == "__main__":
    sys.exit(main())
