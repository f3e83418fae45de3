"""``egohumanoid align actions INPUT... --out DIR``: align many episodes in parallel.

Inputs: human episodes (``*.hdf5`` / ``*.h5``; an ego video ``<stem>.mp4`` or image folder
``<stem>/`` next to it is picked up), robot episodes (LCM logs, or run directories holding one),
or folders of those. Each episode is written to ``DIR/<name>.npz`` (AlignedEpisode.save); bad
files are reported by name with the reason and the rest go on. A summary table goes to stdout
and ``DIR/summary.json``.
"""

from __future__ import annotations

import json
import logging
import os
import sys
from pathlib import Path

import numpy as np

from egohumanoid.executors import make_executor
from egohumanoid.formats.video import find_video
from egohumanoid.transport.log import COMPRESSED_SUFFIX, is_lcm_log

log = logging.getLogger(__name__)
HUMAN_EXTS = (".hdf5", ".h5")


def add_arguments(p) -> None:
    p.add_argument("inputs", nargs="+", help="episode files or folders (HDF5 human, LCM log / run dir robot)")
    p.add_argument("--out", required=True, help="output folder for <episode>.npz and summary.json")
    p.add_argument("--config", default=None, help="alignment YAML (default config/align.yaml)")
    p.add_argument(
        "--jobs", type=int, default=min(4, os.cpu_count() or 1), help="worker processes (local) or CPUs (ray)"
    )
    p.add_argument(
        "--executor",
        default="local",
        help="local (a process pool), ray (a local Ray instance) or ray:ADDRESS (a running Ray cluster)",
    )
    p.add_argument("--heading", choices=("facing", "path_tangent"), default=None, help="override locomotion.heading")
    p.add_argument("--no-video", action="store_true", help="do not look for ego videos next to HDF5 files")
    p.add_argument("--timestamp-unit", default="ns", help="unit of local_timestamps_ns (ns, us, ms, s)")


def _hdf5_kind(p: Path) -> str:
    """'robot_hdf5' for the official release's robot layout (formats/robot_hdf5.py), else 'human'."""
    from egohumanoid.formats.robot_hdf5 import is_official_robot_hdf5

    return "robot_hdf5" if is_official_robot_hdf5(p) else "human"


def discover(inputs: list[str]) -> list[tuple[str, Path]]:
    """-> [(kind, path)] with kind 'human', 'robot' (LCM log), 'robot_hdf5' (the official robot layout) or 'unknown'."""
    out: list[tuple[str, Path]] = []
    for s in inputs:
        p = Path(s)
        if p.is_file():
            out.append(
                (_hdf5_kind(p) if p.suffix.lower() in HUMAN_EXTS else "robot" if is_lcm_log(p) else "unknown", p)
            )
        elif p.is_dir():
            humans = sorted(x for x in p.rglob("*") if x.suffix.lower() in HUMAN_EXTS)
            logs = sorted(x for x in p.rglob("*") if x.is_file() and is_lcm_log(x))
            # a run holding its raw log and its compact form (a compaction not finished): one episode, the raw log
            logs = [
                x
                for x in logs
                if not (x.name.endswith(COMPRESSED_SUFFIX) and x.with_name(x.name[: -len(COMPRESSED_SUFFIX)]) in logs)
            ]
            if not humans and not logs:
                out.append(("unknown", p))
            out += [(_hdf5_kind(x), x) for x in humans] + [("robot", x) for x in logs]
        else:
            out.append(("missing", p))
    return out


def _episode_name(kind: str, p: Path, taken: set[str]) -> str:
    if kind == "robot" and p.name.endswith(COMPRESSED_SUFFIX):  # a compact run's lcm.log.xz: named as its lcm.log
        p = p.with_name(p.name[: -len(COMPRESSED_SUFFIX)])
    generic = p.stem.lower() in ("lcm", "log", "lcmlog", "lcm_log", "recording", "episode")
    base = f"{p.parent.name}_{p.stem}" if kind.startswith("robot") and generic and p.parent.name else p.stem
    name, i = base, 1
    while name in taken:
        i += 1
        name = f"{base}_{i}"
    taken.add(name)
    return name


def _work(kind: str, path: str, out: str, config: str | None, overrides: dict, use_video: bool, unit: str) -> dict:
    from egohumanoid.align.actions import align_human_episode, align_robot_episode
    from egohumanoid.align.config import load_align_config

    cfg = load_align_config(config, overrides=overrides)
    if kind == "human":
        video = find_video(Path(path)) if use_video else None
        ep = align_human_episode(path, video=video, config=cfg, timestamp_unit=unit)
    elif kind == "robot":
        ep = align_robot_episode(path, config=cfg)
    elif kind == "robot_hdf5":
        from egohumanoid.align.actions import align_robot_hdf5_episode

        ep = align_robot_hdf5_episode(path, video=find_video(Path(path)) if use_video else None, config=cfg)
    elif kind == "missing":
        raise FileNotFoundError("no such file or folder")
    elif Path(path).is_dir():
        raise ValueError("folder holds no human episode (*.hdf5, *.h5) and no LCM log")
    else:
        raise ValueError(
            "neither a human episode (*.hdf5, *.h5) nor an LCM log (the file does not start "
            "with the LCM log magic 0xEDA1DA01)"
        )
    ep.save(out)
    loco = ep.actions[:, 12:15]
    return {
        "path": path,
        "out": out,
        "kind": kind,
        "steps": len(ep),
        "flagged_share": ep.flagged_share,
        "bins": {
            d: {str(v): int(np.sum(loco[:, j] == v)) for v in (-1, 0, 1)} for j, d in enumerate(("vx", "vy", "yaw"))
        },
        "gripper_closed_share": [float(x) for x in ep.actions[:, 15:17].mean(axis=0)],
        "video": ep.meta.get("video"),
    }


def _reason(e: Exception, path: str) -> str:
    """'<Type>: <message>' without the path the message may start with (the table names it)."""
    msg = str(e)
    if msg.startswith(f"{path}: "):
        msg = msg[len(path) + 2 :]
    return f"{type(e).__name__}: {msg}"


def summary_table(results: list[dict], failures: list[dict]) -> str:
    lines = [
        f"{'episode':40s} {'kind':6s} {'frames':>7s} {'flagged':>8s} {'vx -/0/+':>16s} {'vy -/0/+':>16s} {'yaw -/0/+':>16s} {'grip L/R':>11s} video"
    ]
    for r in results:
        b = r["bins"]
        h = lambda d, b=b: "/".join(str(b[d][k]) for k in ("-1", "0", "1"))  # noqa: E731
        lines.append(
            f"{Path(r['path']).name[:40]:40s} {r['kind']:6s} {r['steps']:7d} {100 * r['flagged_share']:7.1f}% "
            f"{h('vx'):>16s} {h('vy'):>16s} {h('yaw'):>16s} {r['gripper_closed_share'][0]:5.2f}/{r['gripper_closed_share'][1]:.2f} "
            f"{Path(r['video']).name if r.get('video') else '-'}"
        )
    steps = sum(r["steps"] for r in results)
    flagged = sum(r["steps"] * r["flagged_share"] for r in results) / max(steps, 1)
    lines.append(
        f"total: {len(results)} episodes aligned, {len(failures)} failed, {steps} frames at 20 Hz "
        f"({steps / 20.0 / 60.0:.1f} min), flagged {100 * flagged:.1f}%"
    )
    for d in ("vx", "vy", "yaw"):
        tot = {k: sum(r["bins"][d][k] for r in results) for k in ("-1", "0", "1")}
        lines.append(f"  {d:4s} bins -1: {tot['-1']:7d}  0: {tot['0']:7d}  +1: {tot['1']:7d}")
    for f in failures:
        lines.append(f"FAILED {f['path']}: {f['error']}")
    return "\n".join(lines)


def main(args) -> int:
    from tqdm import tqdm

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    overrides = {"locomotion": {"heading": args.heading}} if args.heading else {}
    items = discover(args.inputs)
    taken: set[str] = set()
    jobs = [(kind, p, out / f"{_episode_name(kind, p, taken)}.npz") for kind, p in items]
    results, failures = [], []
    todo = [(k, str(p), str(o), args.config, overrides, not args.no_video, args.timestamp_unit) for k, p, o in jobs]
    bar = tqdm(total=len(todo), desc="align actions", unit="episode", file=sys.stderr)
    with make_executor(args.executor, args.jobs) as ex:
        for t, res, err in ex.map_unordered(_work, todo):
            if err is None:
                results.append(res)
            else:  # a bad file must not stop the others; reported by name below
                failures.append({"path": t[1], "error": _reason(err, t[1])})
            bar.update()
    bar.close()
    results.sort(key=lambda r: r["path"])
    failures.sort(key=lambda f: f["path"])
    print(summary_table(results, failures))
    with open(out / "summary.json", "w") as f:
        json.dump({"episodes": results, "failures": failures}, f, indent=1)
    return 0 if not failures else (1 if results else 2)
