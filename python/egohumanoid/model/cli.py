"""``egohumanoid model generate [--out DIR] [--cpp-header FILE] [--check] [--spec FILE]``: write or verify
the G1 model files and the C++ joint tables."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from egohumanoid.model.generate import DEFAULT_CPP_HEADER, DEFAULT_OUT_DIR, check, write
from egohumanoid.model.parse import DEFAULT_SPEC_PATH, load_robot_spec


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT_DIR, help=f"output folder (default {DEFAULT_OUT_DIR})")
    parser.add_argument("--cpp-header", type=Path, default=DEFAULT_CPP_HEADER,
                        help=f"generated C++ joint tables (default {DEFAULT_CPP_HEADER})")
    parser.add_argument("--spec", type=Path, default=DEFAULT_SPEC_PATH, help=f"model spec (default {DEFAULT_SPEC_PATH})")
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 if the files in --out or --cpp-header are not the spec's output")


def main(args: argparse.Namespace) -> int:
    spec = load_robot_spec(args.spec)
    if args.check:
        problems = check(args.out, spec, args.cpp_header)
        for p in problems:
            print(p, file=sys.stderr)
        if problems:
            print("run `egohumanoid model generate` and commit the result", file=sys.stderr)
            return 1
        print(f"{args.out} and {args.cpp_header}: up to date with {args.spec}")
        return 0
    for p in write(args.out, spec, args.cpp_header):
        print(p)
    print(f"standing pelvis height {spec.standing_pelvis_height():.4f} m, total mass {spec.total_mass:.3f} kg")
    return 0
