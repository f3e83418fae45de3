"""The ``egohumanoid`` command line.

Each leaf command lives in its own module, which defines ``add_arguments(parser)`` and
``main(args) -> int``. Only the module of the command in argv is imported (to add its arguments and
run it); the others appear in ``--help`` with their line from ``COMMANDS`` alone. So a missing
optional dependency of one command never breaks another, and no command pays for another's imports.
To add a command, add a line to ``COMMANDS``.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

#: (group, name) -> (module, one-line help). A group of None is a top-level command.
COMMANDS: dict[tuple[str | None, str], tuple[str, str]] = {
    (None, "demo"): (
        "egohumanoid.eval.demo",
        "the main job: a task done in its scene by the oracle, scored and filmed (see README)",
    ),
    (None, "run"): ("egohumanoid.deploy.run_cli", "run controller + MuJoCo fake G1 + policy client over LCM"),
    (None, "train"): ("egohumanoid.learn.train_cli", "train the local VLA on robot + human LeRobot datasets"),
    (None, "select"): ("egohumanoid.eval.select", "pick a training run's checkpoint by closed-loop validation score"),
    (None, "serve"): ("egohumanoid.serve.cli", "serve a policy over openpi's websocket protocol"),
    ("bench", "controller"): ("egohumanoid.bench.controller", "IK, control-cycle, ruckig and LCM latency benchmark"),
    ("bench", "loop"): ("egohumanoid.bench.loop", "closed-loop sim real-time factor and latencies"),
    ("bench", "align"): ("egohumanoid.bench.align", "action-alignment throughput"),
    ("bench", "view"): ("egohumanoid.bench.view", "view-alignment quality and speed against ground truth"),
    ("bench", "policy"): ("egohumanoid.bench.policy", "local VLA inference time per chunk, per part"),
    ("bench", "train"): (
        "egohumanoid.bench.train",
        "local VLA training step: CPU-s per part, fast vs reference, roofline",
    ),
    ("bench", "serve"): ("egohumanoid.bench.serve", "openpi-protocol round trip against a local policy call"),
    ("bench", "dataset"): ("egohumanoid.bench.dataset", "dataset build throughput: episodes per hour per stage"),
    ("bench", "human"): (
        "egohumanoid.bench.human",
        "human episode CPU seconds per way of recording its head camera, and view quality",
    ),
    ("bench", "bridge"): ("egohumanoid.bench.bridge", "DDS bridge: LCM joint command -> LowCmd_ latency and rate"),
    ("align", "actions"): ("egohumanoid.align.actions_cli", "align human/robot episodes to the 18-D action space"),
    ("align", "plot"): ("egohumanoid.align.plot_cli", "plot an aligned episode to a PNG"),
    ("align", "view"): ("egohumanoid.align.view.cli", "reproject + inpaint human frames to the robot viewpoint"),
    ("export", "lerobot"): ("egohumanoid.dataset.export_cli", "write a LeRobot v2.1 dataset"),
    ("dataset", "build"): ("egohumanoid.dataset.build_cli", "robot + human episodes for the tasks -> LeRobot datasets"),
    ("dataset", "ingest"): (
        "egohumanoid.dataset.ingest_cli",
        "recorded takes and teleop sessions -> the task's robot + human LeRobot datasets",
    ),
    ("dataset", "status"): ("egohumanoid.dataset.status_cli", "where a dataset build stands: kept, left, hours left"),
    ("model", "generate"): ("egohumanoid.model.cli", "generate the G1 MJCF, URDF and C++ tables from the spec"),
    (None, "tasks"): ("egohumanoid.tasks.cli", "the four evaluation tasks: write scene files, render pictures"),
    (None, "eval"): (
        "egohumanoid.eval.cli",
        "evaluate policies on a task: stage-wise scores, Wilson CIs, plots, videos",
    ),
    ("record", "human"): (
        "egohumanoid.capture.record_cli",
        "record human takes from a PICO headset (or a simulated one)",
    ),
    (None, "teleop"): (
        "egohumanoid.capture.teleop_cli",
        "teleoperate the robot (sim) from PICO controllers, recorded as robot episodes",
    ),
    ("bench", "eval"): ("egohumanoid.bench.eval", "evaluation rollouts per hour with a CPU breakdown, oracle per task"),
    ("experiment", "run"): (
        "egohumanoid.experiment.cli",
        "run a study plan (config/experiments/): cost first, resumable",
    ),
    ("experiment", "status"): ("egohumanoid.experiment.cli", "where a study plan stands: done, running, left, CPU-h"),
    ("experiment", "report"): ("egohumanoid.experiment.cli", "write docs/results/<plan>/ from a plan's results"),
}

GROUP_HELP = {
    "bench": "benchmarks (JSON with --json)",
    "align": "human-to-humanoid alignment",
    "export": "dataset export",
    "dataset": "demonstration datasets (robot teleoperation + human egocentric)",
    "model": "the project's G1 model",
    "record": "capture demonstrations (PICO headset, head camera)",
    "experiment": "the paper's study: plans of datasets, trainings and evaluations",
}


def _load(module: str):
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as e:
        if e.name and module.startswith(e.name):
            return None
        raise


def selected_command(argv: list[str]) -> tuple[str | None, str] | None:
    """The (group, name) of COMMANDS that ``argv`` (without the program name) runs, or None (no
    command yet, ``--help``, or a name that is not one: argparse then says so). The options before
    the command are the top parser's (-v, -h), which take no value, so the command is the first word
    that is not an option, and a group's subcommand the next one."""
    words = [w for w in argv if not w.startswith("-")]
    if not words:
        return None
    if (None, words[0]) in COMMANDS:
        return None, words[0]
    if len(words) > 1 and (words[0], words[1]) in COMMANDS:
        return words[0], words[1]
    return None


def build_parser(selected: tuple[str | None, str] | None = None) -> argparse.ArgumentParser:
    """Every command and group with its help line; only the ``selected`` command's module is
    imported and adds its arguments (see ``selected_command``)."""
    parser = argparse.ArgumentParser(prog="egohumanoid", description=__doc__.splitlines()[0])
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more logging (-vv for debug)")
    top = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    groups: dict[str, argparse._SubParsersAction] = {}
    for (group, name), (module, help_) in COMMANDS.items():
        if group is None:
            sub = top.add_parser(name, help=help_, description=help_)
        else:
            if group not in groups:
                gp = top.add_parser(group, help=GROUP_HELP.get(group, group))
                groups[group] = gp.add_subparsers(dest="subcommand", metavar="SUBCOMMAND", required=True)
            sub = groups[group].add_parser(name, help=help_, description=help_)
        sub.set_defaults(_module=module)
        if (group, name) != selected:
            continue
        mod = _load(module)
        if mod is not None:
            mod.add_arguments(sub)
        else:  # take any arguments, so that main() can say what is missing instead of argparse's usage error
            sub.set_defaults(_missing=True)
            sub.add_argument("_rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(selected_command(argv))
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    if getattr(args, "_missing", False):
        print(f"egohumanoid: command not available in this build ({args._module} is missing)", file=sys.stderr)
        return 2
    mod = importlib.import_module(args._module)
    try:
        return int(mod.main(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
