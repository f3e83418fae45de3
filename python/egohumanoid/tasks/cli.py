"""``egohumanoid tasks``: write task scene files and render pictures of the task scenes.

egohumanoid tasks scene --task pillow_placement --family lab --trial-seed 3 --out /tmp/scenes
egohumanoid run --scene file:/tmp/scenes/pillow_placement-camp_bed_lab-3.xml --policy ...
egohumanoid tasks render --out docs/img     # each task's lab and one generalized scene
egohumanoid tasks referee RUN_DIR           # score a recorded lock-step run (re-simulation)
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from egohumanoid.config import ConfigError
from egohumanoid.tasks.config import FAMILIES, TASKS


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    s = sub.add_parser("scene", help="write one trial's scene file (load it with --scene file:PATH)")
    s.add_argument("--task", required=True, help=f"one of {', '.join(TASKS)}")
    s.add_argument("--family", default="lab", choices=FAMILIES)
    s.add_argument("--style", default=None, help="a style of the family (default: by trial seed)")
    s.add_argument("--trial-seed", type=int, default=0, help="seeds the start, layout and camera jitter")
    s.add_argument("--out", type=Path, required=True, help="directory for the MJCF file")
    r = sub.add_parser("render", help="render each task's lab and one generalized scene to PNG")
    r.add_argument("--out", type=Path, required=True, help="directory for the PNGs")
    r.add_argument("--tasks", nargs="*", default=list(TASKS), help="tasks to render (default: all)")
    r.add_argument("--trial-seed", type=int, default=0)
    r.add_argument("--size", type=int, default=256, help="height of each view [px]")
    f = sub.add_parser("referee", help="score a recorded lock-step task run by re-simulating it")
    f.add_argument("run_dir", type=Path, help="an `egohumanoid run --lockstep --record DIR` directory")


def main(args: argparse.Namespace) -> int:
    try:
        if args.action == "scene":
            from egohumanoid.tasks.scene import write_task_scene

            path = write_task_scene(args.out, args.task, args.family, args.trial_seed, args.style)
            print(path)
            return 0
        if args.action == "referee":
            from egohumanoid.tasks.referee import referee

            result, check = referee(args.run_dir)
            print(json.dumps({**result.as_dict(), "check": check, "run_dir": str(args.run_dir)}))
            return 0
        from egohumanoid.tasks.render import render_pictures

        for path in render_pictures(args.out, args.tasks, args.trial_seed, args.size):
            print(path)
        return 0
    except (ConfigError, ValueError, FileNotFoundError) as e:
        print(f"egohumanoid tasks {args.action}: {e}", file=sys.stderr)
        return 2
