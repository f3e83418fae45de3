"""A plan's work as stages, each done by the project's own command in a child process
(``egohumanoid dataset build``, ``train``, ``select``, ``eval``), each resumable and each able to
say whether it is done, what it will cost, and how to run (or continue) it.

Layout under the data folder (``--data-dir``, default ~/.cache/egohumanoid/experiments/)::

    datasets/<name>-<hash>/                 a dataset build (shared by every plan that builds the same)
    plans/<plan>[@<scale>]/runs/<run>/train/     a training run (its checkpoints, selection.json)
    plans/<plan>[@<scale>]/runs/<run>/eval/<e>/  an evaluation (trials.jsonl, results.json)
    plans/<plan>[@<scale>]/ledger.jsonl          CPU and wall seconds of every finished stage
    rates.json                              measured CPU rates (experiment/cost.py)
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

from egohumanoid.experiment import cost
from egohumanoid.experiment.plan import CellSpec, DatasetSpec, EvalSpec, Plan, run_name

PY = [sys.executable, "-m", "egohumanoid.cli"]


def plan_dir(data_dir: Path, plan: Plan) -> Path:
    return Path(data_dir) / "plans" / (plan.name if plan.scale == 1 else f"{plan.name}@{plan.scale:g}")


def dataset_dir(data_dir: Path, ds: DatasetSpec) -> Path:
    """A build's folder, named by what it builds (so every plan that builds the same shares it); the
    hash covers the fields that differ from their defaults (a field added later keeps old folders)."""
    own = {k: v for k, v in asdict(ds).items() if v != getattr(DatasetSpec, k, object())}
    h = hashlib.sha1(json.dumps(own, sort_keys=True).encode()).hexdigest()[:8]
    k = f"-k{ds.human_styles}" if ds.human_styles is not None else ""
    view = "" if ds.human_view == "aligned" else f"-{ds.human_view}"
    return Path(data_dir) / "datasets" / f"{ds.task}-r{ds.robot_episodes}-h{ds.human_episodes}{k}-s{ds.seed}{view}-{h}"


def _yaml(v) -> str:
    import yaml

    return yaml.safe_dump(v, default_flow_style=True, width=10_000).strip().removesuffix("...").strip()


def _time_limit(task: str, ev: EvalSpec) -> float:
    from egohumanoid.tasks.config import default_config

    return ev.time_limit_s or default_config().task(task).time_limit_s


def _lines(path: Path) -> int:
    return path.read_text().count("\n") if path.exists() else 0


@dataclass
class Stage:
    kind: str  # dataset | train | select | eval
    key: str  # unique in the plan (its ledger key)
    folder: Path

    def done(self) -> bool:
        raise NotImplementedError

    def command(self) -> list[str]:
        raise NotImplementedError

    def estimate_cpu_s(self, rates: cost.Rates) -> tuple[float, str]:
        raise NotImplementedError

    def before(self) -> dict:
        """What the rate measurement needs from before the run (counts of finished units)."""
        return {}

    def measure(self, rates: cost.Rates, cpu_s: float, before: dict) -> dict:
        """Add this invocation's CPU to the rates; returns the ledger's units."""
        return {}

    def after(self) -> None:
        """What the stage records once its command succeeded (before ``done`` is asked)."""


@dataclass
class DatasetStage(Stage):
    ds: DatasetSpec = None
    workers: int = 2

    def _episodes(self) -> dict[str, list[Path]]:
        root = self.folder / self.ds.task / "episodes"
        return {k: sorted((root / k).glob("*/outcome.json")) for k in ("robot", "human")}

    def done(self) -> bool:
        f = self.folder / "summary.json"
        if not f.exists():
            return False
        t = json.loads(f.read_text()).get("tasks", {}).get(self.ds.task)
        if not t:
            return False
        want = {"robot": self.ds.robot_episodes, "human": self.ds.human_episodes}
        made = {k: t["ok"][k] + t["failed"][k] for k in want}
        kinds = [k for k, n in want.items() if n]
        return made == want and not t["errors"] and not t["skipped"] and all(k in t["datasets"] for k in kinds)

    def command(self) -> list[str]:
        c = PY + ["dataset", "build", "--task", self.ds.task, "--robot-episodes", str(self.ds.robot_episodes)]
        c += ["--human-episodes", str(self.ds.human_episodes), "--seed", str(self.ds.seed)]
        if self.ds.human_styles is not None:
            c += ["--human-styles", str(self.ds.human_styles)]
        return c + ["--workers", str(self.workers), "--out", str(self.folder)]

    def estimate_cpu_s(self, rates):
        have = {k: len(v) for k, v in self._episodes().items()}
        total, srcs = 0.0, set()
        for kind, n in (("robot", self.ds.robot_episodes), ("human", self.ds.human_episodes)):
            r, src = rates.get(f"{kind}_episode", self.ds.task)
            left = max(0, n - have[kind])
            total += left * r
            srcs.add(src) if left else None
        return total, "+".join(sorted(srcs)) or "-"

    def before(self):
        return {k: {str(p) for p in v} for k, v in self._episodes().items()}

    def measure(self, rates, cpu_s, before):
        new = {k: [p for p in v if str(p) not in before.get(k, set())] for k, v in self._episodes().items()}
        own = {}
        for k, paths in new.items():
            s = 0.0
            for p in paths:
                secs = json.loads(p.read_text()).get("seconds_per_stage", {})
                s += sum(v for name, v in secs.items() if name.endswith("_cpu"))
            own[k] = s
        total_own = sum(own.values())
        for k, paths in new.items():
            if paths:  # the invocation's CPU shared by the episodes' own CPU (the export rides along)
                share = (
                    cpu_s * own[k] / total_own if total_own > 0 else cpu_s * len(paths) / sum(map(len, new.values()))
                )
                rates.add(f"{k}_episode", self.ds.task, share, len(paths))
        return {f"{k}_episodes": len(v) for k, v in new.items()}


@dataclass
class RawHumanStage(Stage):
    """The view ablation's human data: the kept human episodes of the aligned build ``source``,
    exported again with their raw head-camera frames (``egohumanoid export lerobot`` of the aligned
    episodes, tagged; stretched to 224 x 224 as the paper's frames) instead of the view-aligned ones."""

    ds: DatasetSpec = None
    source: Path = None  # the aligned build's folder

    MANIFEST = "raw_export.json"

    def _kept(self) -> list[str]:
        outs = [
            json.loads(p.read_text())
            for p in (self.source / self.ds.task / "episodes" / "human").glob("*/outcome.json")
        ]
        return [o["aligned_path"] for o in sorted((o for o in outs if o.get("ok")), key=lambda o: o["trial_seed"])]

    def done(self) -> bool:
        m = self.folder / self.MANIFEST
        return (
            m.exists()
            and json.loads(m.read_text()) == self._kept()
            and (self.folder / self.ds.task / "human" / "meta").is_dir()
        )

    def command(self) -> list[str]:
        from egohumanoid.tasks.config import default_config

        kept = self._kept()
        if not kept:
            raise RuntimeError(f"{self.key}: the aligned build {self.source} has no kept human episodes to export")
        out = self.folder / self.ds.task / "human"
        instr = default_config().task(self.ds.task).instruction
        return PY + ["export", "lerobot", *kept, "--out", str(out), "--task", instr, "--episode-tags", "--force"]

    def after(self) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        (self.folder / self.MANIFEST).write_text(json.dumps(self._kept()))

    def estimate_cpu_s(self, rates):
        r, src = rates.get("raw_export_episode", self.ds.task)
        return self.ds.human_episodes * r, src

    def before(self):
        return {}

    def measure(self, rates, cpu_s, before):
        n = len(self._kept())
        rates.add("raw_export_episode", self.ds.task, cpu_s, n)
        return {"human_episodes": n}


@dataclass
class TrainStage(Stage):
    cell: CellSpec = None
    seed: int = 0
    datasets: list[str] = None  # LeRobot folders, one per data ref
    subsets: list[dict] = None
    episodes_est: list[int] = None  # episodes each data ref reads (the estimate of an epochs-based run)

    def config(self):
        from egohumanoid.learn.train_cli import build_config

        return build_config(self.cell.config, self._sets(), [])

    def _sets(self) -> list[str]:
        s = [f"{k}={_yaml(v)}" for k, v in self.cell.set.items()]
        s += [f"seed={self.seed}", f"datasets={_yaml(self.datasets)}", f"subsets={_yaml(self.subsets)}"]
        return s

    def command(self) -> list[str]:
        from egohumanoid.learn.checkpoint import latest

        c = PY + ["train", "--config", self.cell.config] + [x for s in self._sets() for x in ("--set", s)]
        c += ["--out", str(self.folder)]
        return c + (["--resume"] if latest(self.folder) is not None else [])

    def prepare(self) -> None:
        """Pin what the folder holds; clear a cut-off first checkpoint (a temporary folder, no checkpoint)."""
        import shutil

        from egohumanoid.learn.checkpoint import latest

        ident = {"config": self.cell.config, "set": self._sets()}
        f = self.folder / "experiment.json"
        if f.exists() and json.loads(f.read_text()) != ident:
            raise RuntimeError(
                f"{self.folder} holds a training with other settings than cell {self.cell.name} now asks for; "
                "delete that folder (or name the cell anew) to train it again"
            )
        self.folder.mkdir(parents=True, exist_ok=True)
        f.write_text(json.dumps(ident, indent=1))
        ck = self.folder / "checkpoints"
        if ck.is_dir() and latest(self.folder) is None:
            for p in ck.iterdir():
                if p.name.startswith("."):
                    shutil.rmtree(p, ignore_errors=True)

    def done(self) -> bool:
        f = self.folder / "summary.json"
        cf = self.folder / "config.json"
        if not (f.exists() and cf.exists()):
            return False
        return json.loads(f.read_text())["step"] == json.loads(cf.read_text())["steps"]

    def _step(self) -> int:
        from egohumanoid.learn.checkpoint import latest

        ck = latest(self.folder)
        return 0 if ck is None else json.loads((ck / "meta.json").read_text())["step"]

    def steps(self) -> int:
        cfg = self.config()
        if cfg.epochs <= 0:
            return cfg.steps
        from egohumanoid.learn.train import resolve_steps

        pools = {"robot": 0, "human": 0}
        for ref, n in zip(self.cell.data, self.episodes_est):
            pools[ref.kind] += int(n * cost.TASK_FRAMES[self.cell.task][ref.kind == "human"] * 0.85)
        return resolve_steps(cfg, pools["robot"], pools["human"]).steps

    def estimate_cpu_s(self, rates):
        cfg = self.config()
        r, src = rates.get("train_sample", cost.train_key(self.cell.config, self.cell.set))
        left = max(0, self.steps() - self._step())
        return (left * cfg.batch_size * r + cost.TRAIN_PROCESS_CPU_S) if left else 0.0, src

    def before(self):
        return {"step": self._step()}

    def measure(self, rates, cpu_s, before):
        cfg = self.config()
        n = (self._step() - before["step"]) * cfg.batch_size
        rates.add(
            "train_sample",
            cost.train_key(self.cell.config, self.cell.set),
            max(0.0, cpu_s - cost.TRAIN_PROCESS_CPU_S),
            n,
        )
        return {"steps": self._step() - before["step"], "samples": n}


@dataclass
class SelectStage(Stage):
    train: TrainStage = None
    workers: int = 2

    def done(self) -> bool:
        f = self.train.folder / "selection.json"
        if not f.exists():
            return False
        s, sel = json.loads(f.read_text()), self.train.cell.select
        limit = _time_limit(self.train.cell.task, EvalSpec("select", "lab", sel.seed, time_limit_s=sel.time_limit_s))
        return s["seed"] == sel.seed and s["trials"] == sel.trials and s.get("time_limit_s") == limit

    def command(self) -> list[str]:
        sel = self.train.cell.select
        return PY + ["select", str(self.train.folder), "--task", self.train.cell.task, "--seed", str(sel.seed),
                     "--trials", str(sel.trials), "--workers", str(self.workers)] + (
            ["--time-limit", f"{sel.time_limit_s:g}"] if sel.time_limit_s else [])  # fmt: skip

    def _jsonl(self) -> Path:
        return self.train.folder / f"selection-eval-seed{self.train.cell.select.seed}" / "trials.jsonl"

    def _limit(self) -> float:
        sel = self.train.cell.select
        return _time_limit(self.train.cell.task, EvalSpec("select", "lab", sel.seed, time_limit_s=sel.time_limit_s))

    def _n_checkpoints(self) -> int:
        cfg = self.train.config()
        return min(cfg.keep_checkpoints, math.ceil(self.train.steps() / cfg.save_every))

    def estimate_cpu_s(self, rates):
        sel = self.train.cell.select
        n = self._n_checkpoints() * sel.trials - _lines(self._jsonl())
        limit = self._limit()
        c, src = cost.eval_cpu_s(rates, self.train.cell.task, max(0, n), limit)
        return c + cost.EVAL_PROCESS_CPU_S, src

    def before(self):
        return {"trials": _lines(self._jsonl())}

    def measure(self, rates, cpu_s, before):
        n = _lines(self._jsonl()) - before["trials"]
        _eval_rate(rates, self.train.cell.task, cpu_s, n, self._limit())
        return {"trials": n}

    def policy(self) -> str:
        """The selected checkpoint (the newest when the cell has no selection)."""
        from egohumanoid.learn.checkpoint import latest

        if self.train.cell.select is None:
            return f"vla:{latest(self.train.folder)}"
        return f"vla:{json.loads((self.train.folder / 'selection.json').read_text())['selected']['path']}"


def _eval_rate(rates, task, cpu_s, n, limit) -> None:
    if n > 0:
        own = cpu_s - cost.EVAL_PROCESS_CPU_S - n * cost.TRIAL_FIXED_CPU_S
        rates.add("eval_trial_s", task, max(0.0, own), n * limit)


@dataclass
class EvalStage(Stage):
    select: SelectStage = None
    ev: EvalSpec = None
    run: str = ""
    workers: int = 2

    @property
    def task(self) -> str:
        return self.select.train.cell.task

    def done(self) -> bool:
        f = self.folder / "results.json"
        if not f.exists():
            return False
        r = json.loads(f.read_text())
        p = [x for x in r["policies"] if x["label"] == self.run]
        return (
            bool(p)
            and p[0]["trials"] == self.ev.trials
            and p[0]["errors"] == 0
            and _lines(self._jsonl()) >= self.ev.trials
        )

    def _jsonl(self) -> Path:
        return self.folder / "trials.jsonl"

    def command(self) -> list[str]:
        c = PY + ["eval", "--task", self.task, "--scene", self.ev.scene, "--seed", str(self.ev.seed)]
        c += ["--trials", str(self.ev.trials), "--policy", f"{self.run}={self.select.policy()}"]
        c += ["--workers", str(self.workers), "--out", str(self.folder)]
        return c + (["--time-limit", f"{self.ev.time_limit_s:g}"] if self.ev.time_limit_s else [])

    def estimate_cpu_s(self, rates):
        n = max(0, self.ev.trials - _lines(self._jsonl()))
        c, src = cost.eval_cpu_s(rates, self.task, n, _time_limit(self.task, self.ev))
        return (c + cost.EVAL_PROCESS_CPU_S) if n else 0.0, src

    def before(self):
        return {"trials": _lines(self._jsonl())}

    def measure(self, rates, cpu_s, before):
        n = _lines(self._jsonl()) - before["trials"]
        _eval_rate(rates, self.task, cpu_s, n, _time_limit(self.task, self.ev))
        return {"trials": n}


def stages(plan: Plan, data_dir: Path, workers: int = 2) -> list[Stage]:
    """Every stage of the plan in the order they run (datasets first, then per run: train, select, evals)."""
    out: list[Stage] = []
    dsd = {}
    used = {ref.dataset for c in plan.cells for ref in c.data}
    aligned = {}  # folder -> its stage (a raw dataset's aligned build, shared when the plan names it too)
    for name, ds in plan.datasets.items():
        if name not in used:
            continue
        if ds.human_view == "raw":
            src = dataclasses.replace(ds, human_view="aligned")
            sd = dataset_dir(data_dir, src)
            if sd not in aligned:
                aligned[sd] = DatasetStage("dataset", f"dataset/{name}.aligned", sd, ds=src, workers=workers)
                out.append(aligned[sd])
            dsd[name] = dataset_dir(data_dir, ds)
            out.append(RawHumanStage("dataset", f"dataset/{name}", dsd[name], ds=ds, source=sd))
            continue
        dsd[name] = dataset_dir(data_dir, ds)
        if dsd[name] not in aligned:
            aligned[dsd[name]] = DatasetStage("dataset", f"dataset/{name}", dsd[name], ds=ds, workers=workers)
            out.append(aligned[dsd[name]])
    pd = plan_dir(data_dir, plan)
    for cell, seed in plan.runs():
        rn = run_name(cell, seed)
        root = pd / "runs" / rn
        paths = [str(dsd[ref.dataset] / cell.task / ref.kind) for ref in cell.data]
        subsets = [{"episodes": r.episodes, "styles": r.styles, "actions_from": r.actions_from} for r in cell.data]
        est = [
            r.episodes
            or (
                plan.datasets[r.dataset].robot_episodes
                if r.kind == "robot"
                else plan.datasets[r.dataset].human_episodes
            )
            for r in cell.data
        ]
        tr = TrainStage("train", f"train/{rn}", root / "train", cell=cell, seed=seed, datasets=paths, subsets=subsets,
                        episodes_est=est)  # fmt: skip
        out.append(tr)
        sel = SelectStage("select", f"select/{rn}", root / "train", train=tr, workers=workers)
        if cell.select is not None:
            out.append(sel)
        for ev in cell.evals:
            out.append(EvalStage("eval", f"eval/{rn}/{ev.name}", root / "eval" / ev.name, select=sel, ev=ev, run=rn,
                                 workers=workers))  # fmt: skip
    return out
