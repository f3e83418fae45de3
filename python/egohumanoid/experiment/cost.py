"""What a plan costs: CPU-seconds per unit of work, measured here and stored, with stated defaults
before any measurement; the estimate ``experiment run`` prints (and checks against ``--budget``)
and the compute ledger (CPU-hours per stage) that ``results.json`` keeps.

Units and their defaults (each from a run on the 2-vCPU development VM, loaded, as cited):

- a dataset episode, per task and kind (robot teleoperation / human): docs/datasets.md's tables
  (run + referee + align + video; generate + align + view alignment), plus the export's share;
- a training sample (one batch element of one step), per training config: the robot-only Pillow
  model (docs/results/robot_only/README.md: 5,293 steps x 32 in 2,869 s on 2 processes, so
  0.034 CPU-s per sample, before the fast step); the tiny test model: the smoke plan's run
  (docs/results/smoke/: 0.0068);
- an evaluation trial-second (one simulated second of a trial's time limit, an upper bound on its
  length), per task: the robot-only Pillow eval (31.4 CPU-s per trial at a 40 s limit: 0.8; the smoke
  run's 1 s Trash trials measured 0.68), plus a fixed cost per trial and per eval process.

``<data-dir>/rates.json`` keeps the sums (CPU-s, units) of every stage run under that folder;
the estimate uses a measured rate where one exists, else the default, and says which.
"""

from __future__ import annotations

import fcntl
import json
import time
from pathlib import Path

TASK_FRAMES = {  # mean 20 Hz frames per episode (robot, human), docs/datasets.md's builds
    "pillow_placement": (520, 425),
    "trash_disposal": (512, 482),
    "toy_transfer": (1198, 798),
    "cart_stowing": (1164, 819),
}
DEFAULT_RATES: dict[str, dict[str, float]] = {
    # CPU-s per robot / human episode (docs/datasets.md: per-episode CPU + export CPU / episodes)
    "robot_episode": {
        "pillow_placement": 24.4 + 1.5,
        "trash_disposal": 23.8 + 1.4,
        "toy_transfer": 49.8 + 2.3,
        "cart_stowing": 49.7 + 2.3,
    },
    "human_episode": {
        "pillow_placement": 30.9 + 1.7,
        "trash_disposal": 29.3 + 1.7,
        "toy_transfer": 50.8 + 2.6,
        "cart_stowing": 50.0 + 2.4,
    },
    # CPU-s per training sample, by training config (model); "*": any other config (the default model)
    "train_sample": {"*": 0.034, "tiny": 0.0068},
    # CPU-s per simulated second of an eval trial's time limit, by task
    "eval_trial_s": {"*": 0.8},
    # CPU-s per human episode re-exported with raw frames (the view ablation): about the build's export share
    "raw_export_episode": {"*": 2.5},
}
#: CPU-s per trial beyond its simulated seconds (scene, reset), and per eval process (imports, worker start)
TRIAL_FIXED_CPU_S = 0.5
EVAL_PROCESS_CPU_S = 6.0
TRAIN_PROCESS_CPU_S = 5.0
RATES_FILE = "rates.json"


class Rates:
    """Measured rates under a data folder, falling back to DEFAULT_RATES."""

    def __init__(self, data_dir: Path):
        self.path = Path(data_dir) / RATES_FILE
        self.measured: dict = json.loads(self.path.read_text()) if self.path.exists() else {}

    def get(self, unit: str, key: str) -> tuple[float, str]:
        """(CPU-s per unit, 'measured' | 'default')."""
        m = self.measured.get(unit, {}).get(key)
        if m and m[1] > 0:
            return m[0] / m[1], "measured"
        d = DEFAULT_RATES[unit]
        return d.get(key, d.get("*", 0.0)), "default"

    def add(self, unit: str, key: str, cpu_s: float, units: float) -> None:
        """Add a measurement (locked read-modify-write: several runs may share the folder)."""
        if units <= 0:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path.with_suffix(".lock"), "w") as lk:
            fcntl.flock(lk, fcntl.LOCK_EX)
            cur = json.loads(self.path.read_text()) if self.path.exists() else {}
            c, u = cur.setdefault(unit, {}).get(key, [0.0, 0.0])
            cur[unit][key] = [c + float(cpu_s), u + float(units)]
            tmp = self.path.with_suffix(".tmp")
            tmp.write_text(json.dumps(cur, indent=1))
            tmp.replace(self.path)
            self.measured = cur


class Ledger:
    """One JSON line per finished stage (``<plan dir>/ledger.jsonl``): stage, key, CPU-s, wall-s.
    CPU of a stage cut off by a kill is not in it (only what a finished invocation measured)."""

    def __init__(self, path: Path):
        self.path = Path(path)

    def add(self, stage: str, key: str, cpu_s: float, wall_s: float, **extra) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        rec = {"stage": stage, "key": key, "cpu_s": round(cpu_s, 3), "wall_s": round(wall_s, 3), **extra}
        rec["finished"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        with open(self.path, "a") as f:
            f.write(json.dumps(rec) + "\n")

    def records(self) -> list[dict]:
        if not self.path.exists():
            return []
        out = []
        for line in self.path.read_text().splitlines():
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                continue  # a torn last line of a killed run
        return out

    def cpu_hours(self) -> dict[str, float]:
        """CPU-hours per stage (dataset, train, select, eval) and in all."""
        by: dict[str, float] = {}
        for r in self.records():
            by[r["stage"]] = by.get(r["stage"], 0.0) + r["cpu_s"] / 3600
        by["total"] = sum(by.values())
        return {k: round(v, 4) for k, v in by.items()}


def train_key(config: str, sets: dict) -> str:
    """The rate key of a training: the config name, with its model overrides (another model, another rate)."""
    model = sorted(f"{k}={v}" for k, v in sets.items() if k.startswith("model."))
    return config + (f"[{','.join(model)}]" if model else "")


def eval_cpu_s(rates: Rates, task: str, trials: int, time_limit_s: float) -> tuple[float, str]:
    r, src = rates.get("eval_trial_s", task)
    return trials * (TRIAL_FIXED_CPU_S + r * time_limit_s), src


def fmt_hours(cpu_s: float) -> str:
    h = cpu_s / 3600
    return f"{h:.3f} CPU-h" if h < 10 else f"{h:.0f} CPU-h"
