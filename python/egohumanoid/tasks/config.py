"""config/tasks.yaml as frozen dataclasses: the four tasks, their scene families and the thresholds
of the stage predicates. ``get_task`` suggests the closest name on a typo."""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import yaml

from egohumanoid.config import ConfigError, load_dataclass
from egohumanoid.paths import CONFIG_DIR

Range = tuple[float, float]

TASKS = ("pillow_placement", "trash_disposal", "toy_transfer", "cart_stowing")
FAMILIES = ("lab", "generalized", "heldout")


@dataclass(frozen=True)
class CommonConfig:
    arena_radius_m: float = 3.5  # the trial ends when the pelvis leaves this disc [m]
    detector_rate_hz: float = 20.0  # predicate evaluation rate [Hz]
    start_yaw_deg: Range = (-8.0, 8.0)  # robot start heading perturbation [deg]
    start_lateral_m: Range = (-0.15, 0.15)
    camera_pos_jitter_m: float = 0.01  # head camera position jitter (uniform +-) [m]
    camera_pitch_jitter_deg: float = 2.0
    distractors: tuple[int, int] = (2, 6)  # distractor count range (generalized scenes)
    distractor_clearance_m: float = 0.35


@dataclass(frozen=True)
class Thresholds:
    closed_min: float = 0.5  # measured curl closure of a closed hand, in [0, 1]
    open_max: float = 0.3  # ... of an open hand
    palm_margin_m: float = 0.06  # palm within the object's box grown by this holds it [m]
    withdraw_m: float = 0.10  # palms this far outside the placed object's box: withdrawn [m]
    rest_speed_m_s: float = 0.03  # object at rest below this COM speed [m/s]
    rest_ang_speed_rad_s: float = 0.3
    rest_s: float = 0.5  # placed / inside must hold this long [s]
    drop_grace_s: float = 0.25  # not held this long during a carry = dropped [s]
    stop_speed_m_s: float = 0.05  # robot stopped below this pelvis speed [m/s]
    stop_yaw_rate_rad_s: float = 0.1
    carry_rel_speed_m_s: float = 0.25  # held object's speed relative to the palm below this [m/s]
    tilt_max_deg: float = 20.0  # cart upright below this tilt [deg]


@dataclass(frozen=True)
class TaskConfig:
    instruction: str = ""  # prompt given to the policy with every observation
    time_limit_s: float = 40.0  # the trial ends (failing the open stage) after this [s]
    start_distance_m: Range = (1.5, 2.5)  # start distance to the first target (task-specific meaning) [m]
    target_lateral_m: Range = (-0.2, 0.2)  # sideways jitter of the first target [m]
    reach_m: float = 0.7  # stop pose: target within this of the pelvis (xy) [m]
    stop_front_m: Range = (0.05, 0.6)  # stop pose: pelvis this far in front of the furniture's face [m]
    facing_tol_deg: float = 25.0  # stop pose: heading error to the target [deg]
    table_distance_m: Range = (1.6, 2.4)  # toy transfer: table sideways of the start [m]
    lift_m: float = 0.04  # toy transfer S2: lift above the start height [m]
    hold_s: float = 0.5  # toy transfer S2: hold duration [s]
    left_reach_m: float = 0.55  # cart stowing S1: toy within this of the left shoulder point [m]
    push_m: float = 0.5  # cart stowing S4: cart travel after stowing [m]
    handle_margin_m: float = 0.06  # cart stowing: palm on the handle bar's box grown by this [m]


@dataclass(frozen=True)
class FamilyConfig:
    lab: str = ""  # the lab style
    generalized: tuple[str, ...] = ()  # generalized styles (>= 8), including the held-out ones
    held_out: tuple[str, ...] = ()  # evaluation-only styles (a subset of generalized)

    def styles(self, family: str) -> tuple[str, ...]:
        """Styles of ``lab``, ``generalized`` (the ones demonstrations may use) or ``heldout``."""
        if family == "lab":
            return (self.lab,)
        if family == "generalized":
            return tuple(s for s in self.generalized if s not in self.held_out)
        if family == "heldout":
            return self.held_out
        raise ConfigError(f"unknown scene family '{family}' (lab, generalized, heldout)")


@dataclass(frozen=True)
class TasksConfig:
    common: CommonConfig = field(default_factory=CommonConfig)
    thresholds: Thresholds = field(default_factory=Thresholds)
    tasks: dict = field(default_factory=dict)  # task name -> TaskConfig
    families: dict = field(default_factory=dict)  # task name -> FamilyConfig

    def task(self, name: str) -> TaskConfig:
        return self.tasks[check_task(name)]

    def family(self, name: str) -> FamilyConfig:
        return self.families[check_task(name)]


def check_task(name: str) -> str:
    if name not in TASKS:
        close = difflib.get_close_matches(name, TASKS, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ConfigError(f"unknown task '{name}'{hint}; tasks: {', '.join(TASKS)}")
    return name


DEFAULT_PATH = CONFIG_DIR / "tasks.yaml"


def _check(cfg: TasksConfig, where: str) -> None:
    for name in TASKS:
        if name not in cfg.tasks or name not in cfg.families:
            raise ConfigError(f"{where}: task '{name}' needs an entry under both tasks: and families:")
        fam = cfg.families[name]
        if len(fam.generalized) < 8:
            raise ConfigError(
                f"{where}: families.{name}.generalized needs at least 8 styles, has {len(fam.generalized)}"
            )
        if len(set(fam.generalized)) != len(fam.generalized) or fam.lab in fam.generalized:
            raise ConfigError(f"{where}: families.{name}: style names must be unique (lab included)")
        bad = [s for s in fam.held_out if s not in fam.generalized]
        if bad or len(fam.held_out) < 2:
            raise ConfigError(
                f"{where}: families.{name}.held_out must name at least 2 of its generalized styles (not found: {bad})"
            )
        t = cfg.tasks[name]
        if not t.instruction:
            raise ConfigError(f"{where}: tasks.{name}.instruction is empty")
        for k in ("start_distance_m", "target_lateral_m", "stop_front_m", "table_distance_m"):
            lo, hi = getattr(t, k)
            if lo > hi:
                raise ConfigError(f"{where}: tasks.{name}.{k}: need low <= high, got [{lo}, {hi}]")


def load_tasks_config(path: str | Path | None = None) -> TasksConfig:
    """Load config/tasks.yaml (or ``path``)."""
    path = Path(path) if path is not None else DEFAULT_PATH
    if not path.exists():
        raise ConfigError(f"tasks config {path} does not exist")
    with open(path) as f:
        data = yaml.safe_load(f) or {}
    where = path.name
    tasks = data.pop("tasks", {}) or {}
    families = data.pop("families", {}) or {}
    for _label, d in (("tasks", tasks), ("families", families)):
        unknown = [k for k in d if k not in TASKS]
        if unknown:
            check_task(unknown[0])  # raises with a suggestion
    base = load_dataclass(TasksConfig, data, where=where)
    cfg = TasksConfig(
        base.common,
        base.thresholds,
        {k: load_dataclass(TaskConfig, v, f"{where}.tasks.{k}") for k, v in tasks.items()},
        {k: load_dataclass(FamilyConfig, v, f"{where}.families.{k}") for k, v in families.items()},
    )
    _check(cfg, where)
    return cfg


@lru_cache(maxsize=1)
def default_config() -> TasksConfig:
    return load_tasks_config()
