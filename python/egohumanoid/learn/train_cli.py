"""``egohumanoid train``: train the local VLA on robot + human LeRobot datasets.

    egohumanoid train --config cotrain --set datasets=[data/robot,data/human] --out runs/train/a
    egohumanoid train --config cotrain --out runs/train/a --resume          # continue exactly
    torchrun --standalone --nproc_per_node 2 -m egohumanoid.cli train --config cotrain ...  # DDP

Writes OUT/config.json, OUT/train_log.csv, OUT/loss.png, OUT/summary.json and
OUT/checkpoints/step_*/ (safetensors + config + norm stats); ``--policy vla:OUT`` runs it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from datetime import datetime, timezone
from pathlib import Path

from egohumanoid.config import ConfigError, override
from egohumanoid.learn.data import DatasetError
from egohumanoid.paths import REPO_ROOT


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--config",
        required=True,
        help="a registered training config (e.g. cotrain, robot_only, human_only, cotrain_2to1, smoke, overfit)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        dest="overrides",
        help="override a config field (YAML value; dotted for the model, e.g. model.image_size=64); "
        "datasets=[DIR,DIR] and ratio=[2,1] take lists",
    )
    p.add_argument(
        "--dataset",
        action="append",
        default=[],
        metavar="DIR",
        help="a LeRobot v2.1 dataset (repeatable; replaces the config's datasets)",
    )
    p.add_argument("--out", type=Path, default=None, help="run folder (default runs/train/<config>-<UTC time>)")
    p.add_argument("--resume", action="store_true", help="continue from the newest checkpoint in --out")
    p.add_argument("--until", type=int, default=None, help="stop at this step (with a checkpoint); resume later")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object on stdout")


def build_config(name: str, overrides: list[str], datasets: list[str]):
    from egohumanoid.learn.configs import get_config

    cfg = get_config(name)
    keys = {o.split("=", 1)[0].strip() for o in overrides}
    if "steps" in keys and "epochs" not in keys and cfg.epochs > 0:
        cfg = dataclasses.replace(cfg, epochs=0.0)  # --set steps=N means N steps, not the config's epochs
    for o in overrides:
        cfg = override(cfg, o)
    if datasets:
        cfg = dataclasses.replace(cfg, datasets=tuple(str(Path(d).expanduser().resolve()) for d in datasets))
    return cfg


def main(args: argparse.Namespace) -> int:
    from egohumanoid.learn.train import train

    try:
        cfg = build_config(args.config, args.overrides, args.dataset)
        if not cfg.datasets:
            raise ValueError(
                "no datasets: pass --dataset DIR (repeatable) or --set datasets=[DIR,...]; "
                "`python -m egohumanoid.learn.toy OUT` writes small ones"
            )
        out = args.out or REPO_ROOT / "runs" / "train" / f"{cfg.name}-{datetime.now(timezone.utc):%Y%m%d-%H%M%S}"
        if not args.resume and (Path(out) / "checkpoints").is_dir() and any((Path(out) / "checkpoints").iterdir()):
            raise ValueError(f"{out} already holds a training run; pass --resume to continue it or another --out")
        summary = train(cfg, out, resume=args.resume, until=args.until)
    except (ConfigError, DatasetError, ValueError, FileNotFoundError) as e:
        print(f"egohumanoid train: {e}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(summary))
    elif summary["processes"] == 1 or int(__import__("os").environ.get("RANK", "0")) == 0:
        print(
            f"train: {summary['config']} step {summary['step']} loss {summary['loss']:.4f} "
            f"({summary['precision']}, {summary['processes']} process(es), {summary['wall_s']:.0f} s) -> "
            f"{summary['checkpoint']}"
        )
    return 0
