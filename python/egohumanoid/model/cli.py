"""``egohumanoid model generate [--out DIR] [--check] [--spec FILE]``: write or verify the G1 model files."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from egohumanoid.model.generate import DEFAULT_OUT_DIR, check, write
from egohumanoid.model.spec import DEFAULT_SPEC_PATH, load_robot_spec


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT_DIR, help=f"output folder (default {DEFAULT_OUT_DIR})")
    parser.add_argument("--spec", type=Path, default=DEFAULT_SPEC_PATH, help=f"model spec (default {DEFAULT_SPEC_PATH})")
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 if the files in --out differ from what the spec generates")


def main(args: argparse.Namespace) -> int:
    spec = load_robot_spec(args.spec)
    if args.check:
        problems = check(args.out, spec)
        for p in problems:
            print(p, file=sys.stderr)
        if problems:
            print("run `egohumanoid model generate` and commit the result", file=sys.stderr)
            return 1
        print(f"{args.out}: model files are up to date with {args.spec}")
        return 0
    for p in write(args.out, spec):
        print(p)
    print(f"standing pelvis height {spec.standing_pelvis_height():.4f} m, total mass {spec.total_mass:.3f} kg")
    return 0
