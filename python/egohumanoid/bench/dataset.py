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

Disk (issue 24): the robot episodes are built first as ``dataset build --keep-raw-logs`` keeps them (the
older form: the run's raw LCM log and a step video ``ego.mp4``), then stored compact by a second build
that reuses them, as every build does with episodes of the older form (dataset/robot.py
``compact_episode``: the log xz-compressed, its camera frames in a lossless video). ``disk`` holds the
bytes per kept (and failed) episode folder before and after, in the same run, the compaction's CPU
seconds per episode against the step video's it replaces, and whether every kept episode re-aligned
from its compact log gives its labels bit for bit. The stages hold both ``robot_video`` (the older
form's) and ``robot_compact``; ``per_kind.robot`` counts a default build's (``robot_compact``, not
``robot_video``).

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
from dataclasses import replace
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
    first = build(replace(plan, compact=False), "local", 1)[task]  # the older form: raw logs, ego.mp4
    before = episode_bytes(out, task)
    r = build(plan, "local", 1)[task]  # reuses them all and stores the robot episodes compact
    wall, cpu = time.monotonic() - t0, _cpu_s() - cpu0
    after = episode_bytes(out, task)
    # the stages recorded in the outcomes (both builds' robot stages), the first build's exports
    r.seconds.update({k: v for k, v in first.seconds.items() if k.startswith("export")})
    r.errors = first.errors + r.errors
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
        mine = [v for k, v in stages.items() if (k.startswith(kind) or k == f"export_{kind}") and k != "robot_video"]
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

    def cpu_of(stage: str):
        return (stages.get(stage) or {}).get("cpu_s_per_episode")

    disk = {
        "bytes_per_kept_episode_raw": before["kept_mean"],
        "bytes_per_kept_episode": after["kept_mean"],
        "ratio": before["kept_mean"] / after["kept_mean"] if after["kept_mean"] else None,
        "largest_kept_episode_bytes_raw": before["kept_max"],
        "largest_kept_episode_bytes": after["kept_max"],
        "bytes_per_failed_episode_raw": before["failed_mean"],
        "bytes_per_failed_episode": after["failed_mean"],
        "per_episode": {n: [before["each"].get(n), b] for n, b in after["each"].items()},
        "compact_cpu_s_per_episode": cpu_of("robot_compact"),
        "step_video_cpu_s_per_episode": cpu_of("robot_video"),
        "labels_identical": realigned_labels_identical(out, task),
    }
    if "robot" in per_kind:
        c = per_kind["robot"]["cpu_s_per_episode"]
        per_kind["robot"]["cpu_s_per_episode_keep_raw_logs"] = (
            c - (cpu_of("robot_compact") or 0.0) + (cpu_of("robot_video") or 0.0)
        )
    return {
        "task": task,
        "format": fmt,
        "robot_path": robot_path,
        "referee_every": referee_every,
        "stages": stages,
        "per_kind": per_kind,
        "disk": disk,
        "wall_s": wall,
        "cpu_s": cpu,
        "cpus": os.cpu_count(),
        "load_average_start": load0,
        "load_average_end": os.getloadavg()[0],
        "human_skipped": missing,
        "errors": r.errors,
        "failures": r.failures,
    }


def episode_bytes(out: Path, task: str) -> dict:
    """Bytes of the robot episode folders of a build (everything in each: run, aligned file, videos,
    replay): ``each`` by name, the mean and largest of the kept ones, the mean of the failed ones."""
    from egohumanoid.dataset.jobs import load_outcome

    each, kept, failed = {}, [], []
    for d in sorted((out / task / "episodes" / "robot").glob("*/")):
        o = load_outcome(d)
        if o is None:
            continue
        each[d.name] = sum(f.stat().st_size for f in d.rglob("*") if f.is_file())
        (kept if o.ok else failed).append(each[d.name])
    return {
        "each": each,
        "kept_mean": sum(kept) / len(kept) if kept else None,
        "kept_max": max(kept) if kept else None,
        "failed_mean": sum(failed) / len(failed) if failed else None,
    }


def realigned_labels_identical(out: Path, task: str) -> bool | None:
    """Whether every kept robot episode of a build, re-aligned from its run's (compact) log, gives its
    aligned actions, timestamps and frame indices bit for bit (None: none kept)."""
    import numpy as np

    from egohumanoid.align.actions import align_robot_episode

    kept = _kept_labels(out, task)
    if not kept:
        return None
    for name, labels in kept.items():
        again = align_robot_episode(out / task / "episodes" / "robot" / name / "run")
        n = len(labels[0])
        got = (again.actions[:n], again.timestamps_s[:n], again.frame_index[:n])
        if not all(np.array_equal(a, b) for a, b in zip(got, labels)):
            return False
    return True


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
    d = res.get("disk") or {}
    if d.get("bytes_per_kept_episode"):
        print(
            f"disk per kept robot episode: {d['bytes_per_kept_episode_raw'] / 1e6:.1f} MB raw -> "
            f"{d['bytes_per_kept_episode'] / 1e6:.1f} MB compact ({d['ratio']:.1f}x; largest "
            f"{d['largest_kept_episode_bytes'] / 1e6:.1f} MB), compaction {d['compact_cpu_s_per_episode'] or 0:.1f} "
            f"CPU-s per episode (the step video it replaces: {d['step_video_cpu_s_per_episode'] or 0:.1f}); "
            f"labels re-aligned from the compact logs identical: {d['labels_identical']}"
        )
    print(
        f"wall {res['wall_s']:.0f} s, CPU {res['cpu_s']:.0f} s on {res['cpus']} cores, load average "
        f"{res['load_average_start']:.1f} -> {res['load_average_end']:.1f}"
    )
    if res["human_skipped"]:
        print(f"human: {res['human_skipped']}", file=sys.stderr)
