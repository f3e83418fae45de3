"""``egohumanoid bench dataset --json``: how many episodes per hour ``dataset build`` makes on this
machine, per pipeline stage, from a small build (default: 2 robot teleoperation episodes of Pillow
Placement, one per operator tier, and 2 human episodes when the human generator is installed).

Stages: ``robot_generate`` (the lock-step run: controller + sim + client), ``robot_score`` (the
referee's re-simulation and stage detectors), ``robot_align``, ``robot_video``, the human job's own
stages, and ``export_*`` (LeRobot writing, per dataset). ``episodes_per_hour`` per stage is 3600 /
(mean wall seconds per episode in that stage) with one worker, and ``episodes_per_hour_all_cores``
is 3600 x cores / (mean CPU seconds per episode: the stage's process and its children), what a
build with one worker per core reaches when nothing else runs; ``cpu_s`` is the whole build's.
Wall times on a shared machine depend on its load: the load average is reported with them.

Robot episodes are made by each of ``--paths`` (dataset/jobs.py ROBOT_PATHS) in the same run, the same
episodes (same plan, same seeds): ``lcm`` (the multi-process lock-step stack, the baseline) and ``inproc``
(deploy/inproc.py). ``paths.<path>`` holds each one's measurement (human episodes are made once, with the
baseline), ``vs_baseline.<path>`` the ratios of CPU seconds per robot episode (whole pipeline and per stage)
to the baseline's, and ``same_labels.<path>`` whether its kept episodes' aligned actions, timestamps and
frame indices equal the baseline's, episode for episode.
"""

from __future__ import annotations

import json
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

from egohumanoid.dataset.build import HUMAN_FN, BuildPlan, build, human_generator_missing


def add_arguments(p) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--task", default="pillow_placement")
    p.add_argument("--robot-episodes", type=int, default=2)
    p.add_argument("--human-episodes", type=int, default=2)
    p.add_argument("--format", dest="fmt", choices=("v2.1", "v3.0"), default="v2.1")
    p.add_argument("--out", type=Path, default=None, help="keep the build here (default: a temporary folder)")
    p.add_argument(
        "--paths",
        default="lcm,inproc",
        help="robot episode paths to measure, comma-separated; the first is the baseline (default lcm,inproc)",
    )
    p.add_argument(
        "--referee-every",
        type=int,
        default=1,
        help="the referee re-simulates every Nth robot episode, on every path (default 1: all)",
    )


def _cpu_s() -> float:
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def measure(
    task: str,
    robot_episodes: int,
    human_episodes: int,
    fmt: str,
    out: Path,
    human_fn: str | None = None,
    robot_path: str = "lcm",
    referee_every: int = 1,
) -> dict:
    human_fn = human_fn or HUMAN_FN
    ncpu = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    missing = human_generator_missing(human_fn) if human_episodes else None
    plan = BuildPlan(
        tasks=[task],
        robot_episodes=robot_episodes,
        human_episodes=0 if missing else human_episodes,
        seed=0,
        out=out,
        fmt=fmt,
        plot=False,
        human_fn=human_fn,
        robot_path=robot_path,
        referee_every=referee_every,
    )
    load0, cpu0, t0 = os.getloadavg()[0], _cpu_s(), time.monotonic()
    r = build(plan, "local", 1)[task]
    wall, cpu = time.monotonic() - t0, _cpu_s() - cpu0
    counts = {"robot": r.ok["robot"] + r.failed["robot"], "human": r.ok["human"] + r.failed["human"]}
    stages = {}
    for stage, s in sorted(r.seconds.items()):
        if stage.endswith("_cpu"):
            continue
        kind = "robot" if stage.startswith(("robot", "export_robot")) else "human"
        n = counts[kind] if not stage.startswith("export") else r.ok[kind]
        if n:
            c = r.seconds.get(f"{stage}_cpu")
            stages[stage] = {
                "wall_s_per_episode": s / n,
                "cpu_s_per_episode": None if c is None else c / n,
                "episodes_per_hour_one_worker": 3600.0 * n / s if s > 0 else None,
                "episodes_per_hour_all_cores": 3600.0 * n * ncpu / c if c else None,
            }
    per_kind = {}
    for kind in ("robot", "human"):
        mine = [v for k, v in stages.items() if k.startswith(kind) or k == f"export_{kind}"]
        w_ep = sum(v["wall_s_per_episode"] for v in mine)
        c_ep = sum(v["cpu_s_per_episode"] or 0.0 for v in mine)
        if counts[kind]:
            per_kind[kind] = {
                "episodes": counts[kind],
                "kept": r.ok[kind],
                "wall_s_per_episode": w_ep,
                "cpu_s_per_episode": c_ep,
                "episodes_per_hour_one_worker": 3600.0 / w_ep if w_ep else None,
                "episodes_per_hour_all_cores": 3600.0 * ncpu / c_ep if c_ep else None,
            }
    return {
        "task": task,
        "format": fmt,
        "robot_path": robot_path,
        "referee_every": referee_every,
        "stages": stages,
        "per_kind": per_kind,
        "wall_s": wall,
        "cpu_s": cpu,
        "cpus": os.cpu_count(),
        "load_average_start": load0,
        "load_average_end": os.getloadavg()[0],
        "human_skipped": missing,
        "errors": r.errors,
        "failures": r.failures,
    }


def _kept_labels(out: Path, task: str) -> dict:
    """Kept robot episodes of a build: name -> (actions, timestamps, frame indices) of its aligned.npz."""
    import numpy as np

    found = {}
    for p in sorted((out / task / "episodes" / "robot").glob("*/aligned.npz")):
        with np.load(p, allow_pickle=True) as z:
            found[p.parent.name] = tuple(np.array(z[k]) for k in ("actions", "timestamps_s", "frame_index"))
    return found


def same_labels(a: Path, b: Path, task: str) -> bool | None:
    """Whether two builds kept the same robot episodes with equal aligned labels (None: none kept)."""
    import numpy as np

    la, lb = _kept_labels(a, task), _kept_labels(b, task)
    if not la and not lb:
        return None
    return sorted(la) == sorted(lb) and all(all(np.array_equal(x, y) for x, y in zip(la[n], lb[n])) for n in la)


def compare(
    task: str, robot_episodes: int, human_episodes: int, fmt: str, out: Path, paths: list[str], referee_every: int = 1
) -> dict:
    """Each path's measurement (the first is the baseline, and the only one that makes human episodes)."""
    res = {}
    for i, path in enumerate(paths):
        res[path] = measure(
            task,
            robot_episodes,
            human_episodes if i == 0 else 0,
            fmt,
            out / path,
            robot_path=path,
            referee_every=referee_every,
        )
    base = paths[0]

    def cpu(m: dict, stage: str | None = None):
        if stage is None:
            return (m["per_kind"].get("robot") or {}).get("cpu_s_per_episode")
        return (m["stages"].get(stage) or {}).get("cpu_s_per_episode")

    ratios, labels = {}, {}
    for path in paths[1:]:
        b, m = res[base], res[path]
        r = {"robot_cpu_s_per_episode": (cpu(m) / cpu(b)) if cpu(m) and cpu(b) else None}
        for stage in sorted(set(b["stages"]) | set(m["stages"])):
            if stage.startswith(("robot", "export_robot")) and cpu(m, stage) is not None and cpu(b, stage):
                r[stage] = cpu(m, stage) / cpu(b, stage)
        ratios[path] = r
        labels[path] = same_labels(out / base, out / path, task)
    return {
        "task": task,
        "baseline": base,
        "paths": res,
        "vs_baseline": ratios,
        "same_labels": labels,
        "errors": [e for m in res.values() for e in m["errors"]],
    }


def main(args) -> int:
    from egohumanoid.dataset.jobs import ROBOT_PATHS

    paths = [p.strip() for p in args.paths.split(",") if p.strip()]
    bad = [p for p in paths if p not in ROBOT_PATHS]
    if not paths or bad or len(set(paths)) != len(paths):
        print(
            f"bench dataset: --paths wants distinct names of {', '.join(ROBOT_PATHS)}, got {args.paths!r}",
            file=sys.stderr,
        )
        return 2
    run = (args.task, args.robot_episodes, args.human_episodes, args.fmt)
    if args.out is not None:
        res = compare(*run, args.out.resolve(), paths, args.referee_every)
    else:
        with tempfile.TemporaryDirectory(prefix="bench-dataset-") as d:
            res = compare(*run, Path(d), paths, args.referee_every)
    if args.json:
        print(json.dumps(res))
        return 0 if not res["errors"] else 1
    for path, m in res["paths"].items():
        print(f"== robot episodes by the {path} path{' (baseline)' if path == res['baseline'] else ''}")
        _print(m)
    for path, r in res["vs_baseline"].items():
        x = r.get("robot_cpu_s_per_episode")
        print(
            f"{path}: CPU per robot episode {x:.2f}x the {res['baseline']} path's; same labels: "
            f"{res['same_labels'][path]}"
            if x
            else f"{path}: no robot episode measured"
        )
    return 0 if not res["errors"] else 1


def _print(res: dict) -> None:
    """One measurement, as text."""
    for k, v in res["stages"].items():
        print(
            f"{k:14s} wall {v['wall_s_per_episode']:6.1f} s/episode, CPU {v['cpu_s_per_episode'] or 0:6.1f} s/episode: "
            f"{v['episodes_per_hour_all_cores'] or 0:6.0f} episodes/h on all cores"
        )
    for k, v in res["per_kind"].items():
        print(
            f"{k}: {v['episodes']} episodes ({v['kept']} kept), wall {v['wall_s_per_episode']:.1f} s, CPU "
            f"{v['cpu_s_per_episode']:.1f} s each: {v['episodes_per_hour_all_cores'] or 0:.0f} episodes/h on all cores"
        )
    print(
        f"wall {res['wall_s']:.0f} s, CPU {res['cpu_s']:.0f} s on {res['cpus']} cores, load average "
        f"{res['load_average_start']:.1f} -> {res['load_average_end']:.1f}"
    )
    if res["human_skipped"]:
        print(f"human: {res['human_skipped']}", file=sys.stderr)
