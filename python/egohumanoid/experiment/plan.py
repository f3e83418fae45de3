"""Experiment plans: YAML under ``config/experiments/<name>.yaml`` parsed into frozen dataclasses that
reject unknown keys (with a suggestion) and checked before any work, each error naming the key to fix.

A plan has ``datasets`` (``egohumanoid dataset build`` arguments, built once and shared by every cell
that names them, and by other plans that build the same), ``defaults`` (merged into every cell:
``set`` overrides merge key by key, the rest is replaced), ``cells`` (one training recipe each: the
data it reads, chosen by episode at load time, a training config with ``--set`` overrides, its
training seeds, the checkpoint selection and the evaluations) and ``comparisons`` (the claims the
report tests, docs/results/ANALYSIS.md). A cell with S seeds is S runs (``<cell>-seed<s>``).

``--scale S`` (0 < S <= 1) shrinks every episode count and the training steps (``steps`` and
``save_every`` overrides) by S, never an evaluation below 20 trials.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from egohumanoid.config import ConfigError, load_dataclass
from egohumanoid.paths import CONFIG_DIR

PLANS_DIR = CONFIG_DIR / "experiments"
#: The fewest trials an evaluation may have (issue 25), whatever the scale.
MIN_EVAL_TRIALS = 20
METHODS_ORDER = ("robot_only", "robot_only_long", "human_only", "cotrain", "cotrain_borrowed", "cotrain_raw_view")
FIGURES = ("fig4", "table1", "fig5", "view_bars", "scene_table")


@dataclass(frozen=True)
class DatasetSpec:
    task: str  # one of tasks.config TASKS
    robot_episodes: int = 0  # lab robot teleoperation episodes (dataset build --robot-episodes)
    human_episodes: int = 0  # human episodes in the non-held-out generalized styles (--human-episodes)
    human_styles: int | None = None  # the first K of those styles (--human-styles; None: all)
    seed: int = 0  # dataset build --seed (robot trial seeds seed*100000+i, human seed*100000+50000+j)
    human_view: str = "aligned"  # aligned (view-aligned human frames, the build's) | raw (the view ablation)


@dataclass(frozen=True)
class DataRef:
    dataset: str  # a key of the plan's datasets
    kind: str  # robot | human: which of the build's two LeRobot datasets
    episodes: int = 0  # learn/subset.py: at most this many episodes (0: all)
    styles: int = 0  # the first K styles (0: all)
    actions_from: str = "own"  # own | other (the borrowed-actions control)


@dataclass(frozen=True)
class SelectSpec:
    seed: int  # seed of the lab validation starts (egohumanoid select --seed); not an eval seed
    trials: int = 10  # validation trials per checkpoint (<= 10)
    time_limit_s: float | None = None  # simulated seconds per validation trial (None: the task's)


@dataclass(frozen=True)
class EvalSpec:
    name: str  # the report's name of this evaluation (e.g. lab, generalized, heldout)
    scene: str  # lab | generalized | heldout (egohumanoid eval --scene)
    seed: int  # eval seed: every method of a comparison is evaluated on the same starts
    trials: int = MIN_EVAL_TRIALS  # trials per run (>= 20)
    time_limit_s: float | None = None  # simulated seconds per trial (None: the task's)


@dataclass(frozen=True)
class CellSpec:
    name: str  # unique in the plan; runs are <name>-seed<s>
    method: str  # the report's row (robot_only, cotrain, human_only, ...)
    task: str  # the task it is trained and evaluated on
    data: tuple[DataRef, ...]  # what it trains on
    config: str  # a registered training config (learn/configs.py)
    set: dict[str, Any] = field(default_factory=dict)  # egohumanoid train --set KEY=VALUE overrides
    seeds: tuple[int, ...] = (0,)  # training seeds (one run each)
    select: SelectSpec | None = None  # checkpoint selection (egohumanoid select); None: the last checkpoint
    evals: tuple[EvalSpec, ...] = ()
    group: dict[str, Any] = field(default_factory=dict)  # tags the figures group by (human_episodes, ratio, ...)


@dataclass(frozen=True)
class Comparison:
    name: str  # unique in the plan
    claim: str  # the paper's claim in words
    baseline: str  # method A
    treatment: str  # method B; the claim is B > A (or B < A where the paper's numbers say so)
    eval: str  # the evaluation both are compared on
    metric: str = "score"  # score (paired permutation test) | success | stage:K (the K-th stage passed; McNemar)
    tasks: tuple[str, ...] = ()  # only these tasks (default: every task both methods have cells of)
    where: dict[str, Any] = field(default_factory=dict)  # group tags the treatment's cell must have (e.g.
    # human_episodes: 300 of the scaling grid); each method must leave one cell per task
    paper: dict[str, tuple[float, float]] = field(default_factory=dict)  # task -> (A, B) as the paper reports
    expect: str = ""  # greater | less: B's expected direction where the paper gives no numbers (the controls)


@dataclass(frozen=True)
class Plan:
    name: str
    description: str
    datasets: dict[str, DatasetSpec]
    cells: tuple[CellSpec, ...]
    comparisons: tuple[Comparison, ...] = ()
    figures: tuple[str, ...] = ()  # which of FIGURES the report draws
    paper: dict[str, Any] = field(default_factory=dict)  # the paper's numbers for the report's tables
    notes: str = ""  # where the simulation idealises the paper, deviations (the report prints it)
    scale: float = 1.0  # set by load_plan(scale=...)
    source: str = ""  # the YAML file (set by load_plan)

    def runs(self) -> list[tuple[CellSpec, int]]:
        return [(c, s) for c in self.cells for s in c.seeds]


def restrict(plan: Plan, tasks: list[str]) -> Plan:
    """The plan's cells of ``tasks`` only (its datasets, comparisons and folder stay: a restricted run
    does part of the plan, and a later run or report of the whole plan finds it done)."""
    have = sorted({c.task for c in plan.cells})
    bad = [t for t in tasks if t not in have]
    if bad:
        raise ConfigError(f"--tasks {','.join(bad)}: the plan {plan.name} has cells of {', '.join(have)} only")
    return dataclasses.replace(plan, cells=tuple(c for c in plan.cells if c.task in tasks))


def restrict_cells(plan: Plan, names: list[str]) -> Plan:
    """The plan's cells named ``names`` only (as :func:`restrict`: the plan's folder stays, so a later
    run of the whole plan reuses what these did)."""
    have = [c.name for c in plan.cells]
    bad = [n for n in names if n not in have]
    if bad:
        hints = []
        for n in bad:
            close = difflib.get_close_matches(n, have, n=1)
            hints.append(f"{n} (did you mean '{close[0]}'?)" if close else n)
        raise ConfigError(f"--cells {', '.join(hints)}: the plan {plan.name} has cells {', '.join(have)}")
    return dataclasses.replace(plan, cells=tuple(c for c in plan.cells if c.name in names))


def run_name(cell: CellSpec, seed: int) -> str:
    return f"{cell.name}-seed{seed}"


def plan_path(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return p
    f = PLANS_DIR / f"{name_or_path}.yaml"
    if not f.exists():
        known = sorted(x.stem for x in PLANS_DIR.glob("*.yaml"))
        close = difflib.get_close_matches(str(name_or_path), known, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ConfigError(f"no plan '{name_or_path}'{hint}; plans in {PLANS_DIR}: {', '.join(known)}")
    return f


def _scaled(n: int, s: float, floor: int = 1) -> int:
    """n scaled by s, rounded up, at least ``floor`` (but never above n); 0 stays 0."""
    return 0 if n == 0 else max(min(n, floor), math.ceil(n * s - 1e-9))


def _scale_dict(d: dict, s: float) -> dict:
    """The plan's raw mapping with --scale applied (before it is checked)."""
    d = copy.deepcopy(d)
    for ds in (d.get("datasets") or {}).values():
        if isinstance(ds, dict):
            k = ds.get("human_styles") or 1
            for key, floor in (("robot_episodes", 1), ("human_episodes", k)):
                if isinstance(ds.get(key), int):
                    ds[key] = _scaled(ds[key], s, floor)
    for c in [d.get("defaults") or {}, *(d.get("cells") or [])]:
        if not isinstance(c, dict):
            continue
        for ref in c.get("data") or []:
            if isinstance(ref, dict) and isinstance(ref.get("episodes"), int):
                ref["episodes"] = _scaled(ref["episodes"], s, max(1, ref.get("styles") or 1))
        st = c.get("set")
        if isinstance(st, dict):
            for key in ("steps", "save_every"):
                if isinstance(st.get(key), int):
                    st[key] = _scaled(st[key], s)
        for ev in c.get("evals") or []:
            if isinstance(ev, dict) and isinstance(ev.get("trials"), int) and ev["trials"] >= MIN_EVAL_TRIALS:
                ev["trials"] = max(MIN_EVAL_TRIALS, _scaled(ev["trials"], s))
    return d


def _merge(defaults: dict, cell: dict) -> dict:
    out = {**defaults, **cell}
    if isinstance(defaults.get("set"), dict) and isinstance(cell.get("set"), dict):
        out["set"] = {**defaults["set"], **cell["set"]}
    return out


def _required(raw: dict, where: str) -> None:
    """Missing keys named before the dataclasses are built (their error would not say where)."""
    from egohumanoid.experiment.checks import required_keys

    for name, ds in (raw.get("datasets") or {}).items():
        required_keys(DatasetSpec, ds, f"{where}:datasets.{name}")
    for i, c in enumerate(raw["cells"]):
        w = f"{where}:cells[{i}]"
        if not isinstance(c, dict):
            raise ConfigError(f"{w}: expected a mapping of cell keys, got {c!r}")
        required_keys(CellSpec, c, w)
        for j, ref in enumerate(c.get("data") or []):
            required_keys(DataRef, ref, f"{w}.data[{j}]")
        for j, ev in enumerate(c.get("evals") or []):
            required_keys(EvalSpec, ev, f"{w}.evals[{j}]")
        if isinstance(c.get("select"), dict):
            required_keys(SelectSpec, c["select"], f"{w}.select")
    for i, cmp in enumerate(raw.get("comparisons") or []):
        required_keys(Comparison, cmp, f"{where}:comparisons[{i}]")


def load_plan(name_or_path: str | Path, scale: float = 1.0) -> Plan:
    """The plan, scaled and checked (ConfigError naming the file and key on anything wrong)."""
    path = plan_path(name_or_path)
    if not 0 < scale <= 1:
        raise ConfigError(f"--scale must be in (0, 1], got {scale}")
    try:
        raw = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as e:
        raise ConfigError(f"{path}: cannot read the plan ({e})") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: expected a mapping with datasets, cells, ...")
    where = path.name
    raw = _scale_dict(raw, scale)
    defaults = raw.pop("defaults", None) or {}
    if not isinstance(defaults, dict):
        raise ConfigError(f"{where}:defaults: expected a mapping of cell keys")
    cells = raw.get("cells")
    if not isinstance(cells, list) or not cells:
        raise ConfigError(f"{where}:cells: expected a list of cells (at least one)")
    raw["cells"] = [_merge(defaults, c) if isinstance(c, dict) else c for c in cells]
    raw.setdefault("name", path.stem)
    raw.setdefault("description", "")
    _required(raw, where)
    plan = load_dataclass(Plan, raw, where)
    plan = dataclasses.replace(plan, scale=scale, source=str(path))
    from egohumanoid.experiment.checks import check_plan

    check_plan(plan, where)
    return plan
