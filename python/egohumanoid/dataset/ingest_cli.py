"""``egohumanoid dataset ingest --task T --robot DIR --human DIR --out DS``: recorded episodes -> the
task's robot and human LeRobot datasets, in the layout ``dataset build`` writes and ``egohumanoid train
--dataset DS/<task>/robot --dataset DS/<task>/human`` reads.

``--robot``: ``egohumanoid teleop`` sessions (their saved episodes, with the frames of the session's
log) or folders of official-layout robot HDF5 files; ``--human``: ``egohumanoid record human`` folders.
Both repeatable. Every episode is kept or reported with its reason; a rerun reuses what was ingested.
Layout and reuse: dataset/ingest.py; per episode: dataset/ingest_episode.py. Exit status: 0 when every
episode was kept or kept out with a reason and the datasets were written, 1 when something could not
be ingested (the summary says what), 2 for bad arguments or folders.
"""

from __future__ import annotations

import importlib.util
import os
import sys
import time
from pathlib import Path

from egohumanoid.config import ConfigError
from egohumanoid.dataset.ingest_episode import DEPTHS, REJECT_QA, VIEWS


def add_arguments(p) -> None:
    p.add_argument(
        "--task",
        required=True,
        help="the task the recordings show (pillow_placement, trash_disposal, "
        "toy_transfer, cart_stowing): its instruction is every frame's task",
    )
    p.add_argument(
        "--robot",
        action="append",
        default=[],
        type=Path,
        metavar="DIR",
        help="a teleop session (`egohumanoid teleop --out DIR`), a folder of them, or a folder of robot "
        "episodes in the official HDF5 layout (repeatable)",
    )
    p.add_argument(
        "--human",
        action="append",
        default=[],
        type=Path,
        metavar="DIR",
        help="a `record human` folder of takes (repeatable)",
    )
    p.add_argument("--out", type=Path, required=True, help="dataset folder (reused: ingested episodes are skipped)")
    p.add_argument(
        "--view",
        choices=VIEWS,
        default="aligned",
        help="human frames: aligned (reprojected to the robot's camera: needs depth) or raw (resized "
        "only, no reprojection; the episodes say view=raw)",
    )
    p.add_argument(
        "--depth",
        choices=DEPTHS,
        default="moge",
        help="depth for --view aligned: moge (the MoGe estimator, optional) or file (take_NNNN.depth/ "
        "beside each take: <video frame:06d>.npy [m] or 16-bit .png [mm])",
    )
    p.add_argument("--min-s", type=float, default=2.0, help="keep out episodes shorter than this [s] (default 2)")
    p.add_argument(
        "--allow-qa",
        default="",
        metavar="P,P",
        help=f"take QA problems to accept (by default a take with any of {', '.join(REJECT_QA)} is kept out)",
    )
    p.add_argument(
        "--format",
        dest="fmt",
        choices=("v2.1", "v3.0"),
        default="v2.1",
        help="LeRobot format: v2.1 (what train and openpi read) or v3.0",
    )
    p.add_argument("--workers", type=int, default=1, help="parallel episodes (default 1)")
    p.add_argument("--executor", default="local", help="local (a process pool) or ray / ray:ADDRESS")


def moge_missing() -> str | None:
    """Why ``--depth moge`` cannot run here, or None."""
    how = (
        "install it (pip install git+https://github.com/microsoft/MoGe.git) with its weights in "
        "EGOHUMANOID_MOGE_WEIGHTS, or pass --view raw (frames resized, not reprojected) or --depth file"
    )
    if importlib.util.find_spec("moge") is None:
        return f"--view aligned --depth moge needs MoGe, which is not installed: {how}"
    from egohumanoid.align.view import load_view_config

    w = load_view_config().depth.moge_weights or os.environ.get("EGOHUMANOID_MOGE_WEIGHTS")
    if not w or not Path(w).exists():
        return (
            f"--depth moge: no MoGe weights (depth.moge_weights in config/view.yaml or EGOHUMANOID_MOGE_WEIGHTS): {how}"
        )
    return None


def _check(args) -> tuple[str, ...]:
    from egohumanoid.tasks.config import check_task

    check_task(args.task)
    if not args.robot and not args.human:
        raise ValueError("nothing to ingest: give --robot DIR and/or --human DIR")
    allow = tuple(a.strip() for a in args.allow_qa.split(",") if a.strip())
    unknown = [a for a in allow if a not in REJECT_QA]
    if unknown:
        raise ValueError(
            f"--allow-qa: unknown {', '.join(unknown)} (the problems that keep a take out: {', '.join(REJECT_QA)})"
        )
    if args.min_s < 0 or args.workers < 1:
        raise ValueError("--min-s must be >= 0 and --workers >= 1")
    if args.out.exists() and not args.out.is_dir():
        raise ValueError(f"--out {args.out} is a file, not a folder")
    if args.human and args.view == "aligned" and args.depth == "moge" and (why := moge_missing()):
        raise ValueError(why)
    return allow


def main(args) -> int:
    from egohumanoid.dataset.build_cli import format_summary, write_summary
    from egohumanoid.dataset.ingest import IngestPlan, ingest
    from egohumanoid.dataset.ingest_sources import IngestInputError

    try:
        allow = _check(args)
        plan = IngestPlan(
            task=args.task,
            out=args.out.resolve(),
            robot=list(args.robot),
            human=list(args.human),
            view=args.view,
            depth=args.depth,
            min_s=args.min_s,
            allow_qa=allow,
            fmt=args.fmt,
        )
        t0 = time.monotonic()
        report = ingest(plan, args.executor, args.workers)
    except (ValueError, ConfigError, IngestInputError) as e:
        print(f"dataset ingest: {e}", file=sys.stderr)
        return 2
    wall = time.monotonic() - t0
    run = {
        "plan": {
            "ingest": True,
            "tasks": [plan.task],
            "robot": [str(p.resolve()) for p in plan.robot],
            "human": [str(p.resolve()) for p in plan.human],
            "view": plan.view,
            "depth": plan.depth if plan.view == "aligned" else None,
            "min_s": plan.min_s,
            "allow_qa": list(allow),
            "format": plan.fmt,
        },
        "wall_time_s": wall,
        "finished": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    write_summary(plan.out / "summary.json", run, {plan.task: report})
    print(format_summary({plan.task: report}, wall))
    return 1 if report.errors else 0
