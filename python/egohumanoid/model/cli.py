"""``egohumanoid model generate [--out DIR] [--cpp-dir DIR] [--check] [--spec FILE]``: write or verify
the G1 model files, the C++ joint tables and the C++ action-space constants."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from egohumanoid.model.generate import DEFAULT_CPP_DIR, DEFAULT_OUT_DIR, check, write
from egohumanoid.model.parse import DEFAULT_SPEC_PATH, load_robot_spec


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT_DIR, help=f"output folder (default {DEFAULT_OUT_DIR})")
    parser.add_argument(
        "--cpp-dir",
        type=Path,
        default=None,
        help=f"folder of the generated C++ headers g1_tables.hpp and action_spec.hpp "
        f"(default {DEFAULT_CPP_DIR}; with --cpp-header only: that file's folder)",
    )
    parser.add_argument(
        "--cpp-header", type=Path, default=None, help="another path for the generated C++ joint tables (g1_tables.hpp)"
    )
    parser.add_argument(
        "--spec", type=Path, default=DEFAULT_SPEC_PATH, help=f"model spec (default {DEFAULT_SPEC_PATH})"
    )
    parser.add_argument(
        "--check",
        action="store_true",
        help="write nothing; exit 1 if the files in --out and --cpp-dir are not the specs' output",
    )


def main(args: argparse.Namespace) -> int:
    spec = load_robot_spec(args.spec)
    # A --cpp-header elsewhere takes the other headers with it: no call that moves the tables writes
    # into the repository's headers.
    cpp_dir = args.cpp_dir or (args.cpp_header.parent if args.cpp_header else DEFAULT_CPP_DIR)
    if args.check:
        problems = check(args.out, spec, cpp_dir, args.cpp_header)
        for p in problems:
            print(p, file=sys.stderr)
        if problems:
            print("run `egohumanoid model generate` and commit the result", file=sys.stderr)
            return 1
        print(f"{args.out} and {cpp_dir}: up to date with {args.spec} and config/action_space.yaml")
        return 0
    for p in write(args.out, spec, cpp_dir, args.cpp_header):
        print(p)
    print(f"standing pelvis height {spec.standing_pelvis_height():.4f} m, total mass {spec.total_mass:.3f} kg")
    return 0
