"""``egohumanoid experiment run|status|report PLAN``: the paper's study as plans of datasets, trainings
and evaluations (config/experiments/<PLAN>.yaml; docs/results/ANALYSIS.md for the analysis).

    egohumanoid experiment run smoke --budget 0.5          # the estimate first, then every stage left
    egohumanoid experiment run main --scale 0.1 --budget 20
    egohumanoid experiment status main --scale 0.1         # done / running / left, CPU-h spent and left
    egohumanoid experiment report smoke                    # docs/results/smoke/ (README.md, results.json, figures)

Working state lives under ``--data-dir`` (default ~/.cache/egohumanoid/experiments/), never in the
checkout. Exit status: 0 done, 1 a stage failed (the message names its log), 2 a bad plan or
arguments, 3 refused: the estimate is over ``--budget`` (``--force`` runs it anyway).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from egohumanoid.config import ConfigError

DEFAULT_DATA_DIR = Path("~/.cache/egohumanoid/experiments")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("plan", help="a plan name in config/experiments/ (main, scaling, view_ablation, "
                   "scene_diversity, smoke) or a YAML file")  # fmt: skip
    p.add_argument("--data-dir", type=Path, default=None,
                   help=f"working state: datasets, runs, ledger, rates (default {DEFAULT_DATA_DIR}; "
                   "EGOHUMANOID_EXPERIMENTS_DIR overrides the default)")  # fmt: skip
    p.add_argument("--scale", type=float, default=1.0,
                   help="shrink episode counts and training steps by this factor (0 < S <= 1; eval trials "
                   "never below 20)")  # fmt: skip
    p.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                   help="parallel episodes / trials inside each stage")  # fmt: skip
    p.add_argument("--budget", type=float, default=None, metavar="HOURS",
                   help="run: refuse when the estimated CPU-hours left exceed this")  # fmt: skip
    p.add_argument("--force", action="store_true", help="run: go on even over --budget")
    p.add_argument("--tasks", default=None, metavar="T,T",
                   help="only the cells of these tasks (comma-separated): part of the plan, in the plan's folder")  # fmt: skip
    p.add_argument("--cells", default=None, metavar="C,C",
                   help="only these cells (comma-separated names): part of the plan, in the plan's folder")  # fmt: skip
    p.add_argument("--out", type=Path, default=None, help="report: the folder (default docs/results/<plan>/)")
    p.add_argument("--json", action="store_true", help="status: one JSON object on stdout")


def data_dir(args) -> Path:
    d = args.data_dir or Path(os.environ.get("EGOHUMANOID_EXPERIMENTS_DIR", DEFAULT_DATA_DIR))
    d = Path(d).expanduser().resolve()
    from egohumanoid.paths import REPO_ROOT

    if d == REPO_ROOT or REPO_ROOT in d.parents:
        raise ValueError(f"--data-dir {d} is inside the checkout {REPO_ROOT}; working state goes elsewhere")
    return d


def main(args: argparse.Namespace) -> int:
    from egohumanoid.experiment.plan import load_plan, restrict, restrict_cells

    try:
        plan = load_plan(args.plan, args.scale)
        if args.tasks:
            plan = restrict(plan, [t.strip() for t in args.tasks.split(",") if t.strip()])
        if args.cells:
            plan = restrict_cells(plan, [c.strip() for c in args.cells.split(",") if c.strip()])
        dd = data_dir(args)
        if args.workers < 1:
            raise ValueError(f"--workers must be >= 1, got {args.workers}")
        if args.budget is not None and args.budget < 0:
            raise ValueError(f"--budget must be >= 0 CPU-hours, got {args.budget}")
    except (ConfigError, ValueError) as e:
        print(f"egohumanoid experiment: {e}", file=sys.stderr)
        return 2
    what = args.subcommand
    if what == "run":
        from egohumanoid.experiment.run import run_plan

        try:
            return run_plan(plan, dd, args.budget, args.force, args.workers)
        except RuntimeError as e:
            print(f"egohumanoid experiment run: {e}", file=sys.stderr)
            return 1
    if what == "status":
        from egohumanoid.experiment.run import format_status, status

        st = status(plan, dd, args.workers)
        print(json.dumps(st) if args.json else format_status(st))
        return 0
    from egohumanoid.experiment.report import write_report

    try:
        out = write_report(plan, dd, args.out, sys.argv)
    except ValueError as e:
        print(f"egohumanoid experiment report: {e}", file=sys.stderr)
        return 2
    print(f"experiment report: {out}")
    return 0
