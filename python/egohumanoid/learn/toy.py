"""Small LeRobot v2.1 datasets with a learnable image/instruction -> action relation, for tests and
the smoke run until the task suite's demonstrations exist.

``python -m egohumanoid.learn.toy OUT [--episodes N] [--steps T]`` writes ``OUT/robot`` and
``OUT/human`` through the project's exporter (``formats.lerobot.write_lerobot``). Each episode is one
of the behaviours below; its frames show a coloured marker whose colour names the behaviour and
whose size grows with the episode's progress (so both the instruction and the image carry the
behaviour), on a background that differs between robot and human episodes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from egohumanoid import spec
from egohumanoid.formats.lerobot import ExportItem, write_lerobot
from egohumanoid.policy_input import IMAGE_SIZE_PX

#: task -> (action builder over T steps, marker colour)
BEHAVIOURS = {
    "walk forward": (lambda a: a.__setitem__((slice(None), spec.LOCOMOTION.start), 1.0), (220, 40, 40)),
    "turn left": (lambda a: a.__setitem__((slice(None), spec.LOCOMOTION.start + 2), 1.0), (40, 200, 40)),
    "reach and grasp with the left hand": (None, (40, 60, 220)),
}


def toy_actions(task: str, steps: int) -> np.ndarray:
    a = spec.empty_actions(steps)
    build, _ = BEHAVIOURS[task]
    if build is not None:
        build(a)
    else:  # reach 5 cm along the wrist's x, then close the hand
        half = steps // 2
        a[:half, spec.LEFT_WRIST.start] = 0.05 / half
        a[half:, spec.GRIPPER.start] = 1.0
    return a


def toy_frames(task: str, steps: int, source: str, size: int = IMAGE_SIZE_PX, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    bg = np.array((90, 90, 110) if source == "robot" else (130, 110, 80), dtype=np.float64)
    col = np.array(BEHAVIOURS[task][1], dtype=np.float64)
    yy, xx = np.mgrid[0:size, 0:size]
    out = np.empty((steps, size, size, 3), dtype=np.uint8)
    cx, cy = size / 2 + rng.uniform(-20, 20), size / 2 + rng.uniform(-20, 20)
    for k in range(steps):
        r = 15 + 40 * k / max(1, steps - 1)
        inside = (np.abs(xx - cx) < r) & (np.abs(yy - cy) < r)
        img = np.broadcast_to(bg + 20 * (yy / size)[..., None], (size, size, 3)).copy()
        img[inside] = col
        out[k] = np.clip(img + rng.normal(0, 3, img.shape), 0, 255).astype(np.uint8)
    return out


def write_toy_dataset(
    out: str | Path,
    source: str,
    tasks: list[str],
    episodes_per_task: int = 1,
    steps: int = 60,
    seed: int = 0,
    force: bool = True,
) -> Path:
    items = []
    for ti, task in enumerate(tasks):
        if task not in BEHAVIOURS:
            raise ValueError(f"toy task '{task}': one of {sorted(BEHAVIOURS)}")
        for e in range(episodes_per_task):
            frames = toy_frames(task, steps, source, seed=seed * 1000 + ti * 100 + e)
            items.append(
                ExportItem(
                    actions=toy_actions(task, steps),
                    task=task,
                    source=source,
                    frames=lambda f=frames: iter(f),
                    name=f"{source}-{ti}-{e}",
                )
            )
    return write_lerobot(items, out, force=force)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m egohumanoid.learn.toy", description=__doc__.splitlines()[0])
    p.add_argument("out", type=Path)
    p.add_argument("--episodes", type=int, default=2, help="episodes per task and source")
    p.add_argument("--steps", type=int, default=100, help="steps per episode (20 Hz)")
    a = p.parse_args(argv)
    for src in ("robot", "human"):
        d = write_toy_dataset(a.out / src, src, list(BEHAVIOURS), a.episodes, a.steps, seed=0 if src == "robot" else 1)
        print(d)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
