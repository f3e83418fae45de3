"""A plan's ``results.json``: what every run trained on and scored (per trial), the comparisons the
plan asks for (experiment/analysis.py), the compute ledger and the provenance.

Everything under ``runs`` and ``comparisons`` is a function of the plan and the seeds: a rerun,
interrupted or not, gives the same (lock-step simulation, fp32 training resumed exactly). Paths are
relative to the data folder. ``compute`` (CPU and wall seconds) and ``provenance`` (commit,
machine, when) describe how it was run and differ between runs.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import time
from pathlib import Path

from egohumanoid.experiment import analysis, cost
from egohumanoid.experiment.plan import Plan, run_name
from egohumanoid.experiment.stages import EvalStage, SelectStage, TrainStage, plan_dir, stages
from egohumanoid.paths import REPO_ROOT

TRIAL_KEYS = ("index", "trial_seed", "style", "stages", "score", "success", "ended")
#: The keys of results.json that say how it was run, not what came out (they differ between runs).
RUN_DEPENDENT = ("compute", "provenance")


def _rel(p: str | Path, root: Path) -> str:
    try:
        return str(Path(p).resolve().relative_to(Path(root).resolve()))
    except ValueError:
        return str(p)


def _train_result(st: TrainStage, root: Path) -> dict | None:
    f = st.folder / "summary.json"
    if not st.done():
        return None
    s = json.loads(f.read_text())
    return {
        "steps": s["step"],
        "final_loss": s["loss"],
        "robot_frames": s["robot_frames"],
        "human_frames": s["human_frames"],
        "batch_robot_human": s["batch_robot_human"],
        "episodes_chosen": [{**e, "dataset": _rel(e["dataset"], root)} for e in s.get("episodes_chosen", [])],
    }


def _selection(st: SelectStage, root: Path) -> dict | None:
    if st.train.cell.select is None:
        return {"rule": "none: the last checkpoint"} if st.train.done() else None
    if not st.done():
        return None
    s = json.loads((st.train.folder / "selection.json").read_text())
    return {
        "rule": s["rule"],
        "seed": s["seed"],
        "trials": s["trials"],
        "selected_step": s["selected"]["step"],
        "candidates": [{k: c[k] for k in ("step", "average_score", "success_rate", "trials")} for c in s["candidates"]],
    }


def _eval_result(st: EvalStage) -> dict | None:
    if not st.done():
        return None
    r = json.loads((st.folder / "results.json").read_text())
    p = next(x for x in r["policies"] if x["label"] == st.run)
    return {
        "scene": r["scene"],
        "seed": r["seed"],
        "time_limit_s": r["time_limit_s"],
        "trials": p["trials"],
        "success": p["success"],
        "average_score": {k: p["average_score"][k] for k in ("value", "ci95", "stage_passes", "stage_trials")},
        "stages": p["stages"],
        "ended": p["ended"],
        "per_trial": [{k: t.get(k) for k in TRIAL_KEYS} for t in p["per_trial"]],
    }


def collect_runs(plan: Plan, data_dir: Path) -> list[dict]:
    by_key = {s.key: s for s in stages(plan, data_dir)}
    out = []
    for cell, seed in plan.runs():
        rn = run_name(cell, seed)
        tr = by_key[f"train/{rn}"]
        sel = by_key.get(f"select/{rn}") or SelectStage("select", "", tr.folder, train=tr)
        out.append(
            {
                "run": rn,
                "cell": cell.name,
                "method": cell.method,
                "task": cell.task,
                "seed": seed,
                "group": cell.group,
                "config": cell.config,
                "set": cell.set,
                "data": [
                    {
                        "dataset": r.dataset,
                        "kind": r.kind,
                        "episodes": r.episodes,
                        "styles": r.styles,
                        "actions_from": r.actions_from,
                    }
                    for r in cell.data
                ],  # fmt: skip
                "train": _train_result(tr, data_dir),
                "selection": _selection(sel, data_dir),
                "evals": {ev.name: _eval_result(by_key[f"eval/{rn}/{ev.name}"]) for ev in cell.evals},
            }
        )
    return out


def _matches(run: dict, where: dict) -> bool:
    """The cell's group tags agree with ``where`` (a tag the cell lacks does not exclude it: robot-only
    has no human_episodes)."""
    return all(run["group"].get(k, v) == v for k, v in where.items())


def compare(plan: Plan, runs: list[dict]) -> list[dict]:
    """Each comparison per task, Holm-corrected across its tasks, with the verdict."""
    out = []
    for cmp in plan.comparisons:
        tasks = sorted({r["task"] for r in runs if r["method"] in (cmp.baseline, cmp.treatment)})
        tasks = [t for t in tasks if not cmp.tasks or t in cmp.tasks]
        rows = []
        for task in tasks:
            sides = {}
            for m in (cmp.baseline, cmp.treatment):
                where = cmp.where if m == cmp.treatment else {}
                rs = [r for r in runs if r["method"] == m and r["task"] == task and _matches(r, where)]
                cells = sorted({r["cell"] for r in rs})
                if len(cells) > 1:
                    raise ValueError(
                        f"comparison {cmp.name}: method {m} on {task} matches cells {cells}; narrow its 'where'"
                    )
                sides[m] = [r["evals"].get(cmp.eval) for r in sorted(rs, key=lambda r: r["seed"])]
            a, b = sides[cmp.baseline], sides[cmp.treatment]
            paper = cmp.paper.get(task)
            row = {"task": task, "paper": list(paper) if paper else None}
            if not a or not b or any(x is None for x in a + b):
                row["state"] = "not run yet" if a and b else "no such cells"
                rows.append(row)
                continue
            stage = None
            if cmp.metric.startswith("stage:"):
                from egohumanoid.tasks.scene import STAGES

                stage = STAGES[task][int(cmp.metric.split(":")[1]) - 1][0]
                row["stage"] = stage
            pa, pb = [x["per_trial"] for x in a], [x["per_trial"] for x in b]
            row.update(analysis.compare_task(pa, pb, cmp.metric, stage))
            rows.append(row)
        tested = [r for r in rows if "p" in r]
        for r, padj in zip(tested, analysis.holm([r["p"] for r in tested])):
            r["p_holm"] = padj
            pd = (r["paper"][1] - r["paper"][0]) if r["paper"] else {"greater": 1.0, "less": -1.0}.get(cmp.expect)
            r["verdict"] = analysis.verdict(r["diff"], pd, padj)
        out.append({"name": cmp.name, "claim": cmp.claim, "baseline": cmp.baseline, "treatment": cmp.treatment,
                    "eval": cmp.eval, "metric": cmp.metric, "where": cmp.where, "expect": cmp.expect, "tasks": rows})  # fmt: skip
    return out


def provenance() -> dict:
    def git(*a):
        try:
            return subprocess.run(["git", "-C", str(REPO_ROOT), *a], capture_output=True, text=True).stdout.strip()
        except OSError:
            return ""

    model = ""
    try:
        with open("/proc/cpuinfo") as f:
            model = next((x.split(":", 1)[1].strip() for x in f if x.startswith("model name")), "")
    except OSError:
        pass
    return {
        "commit": git("rev-parse", "HEAD"),
        "dirty": bool(git("status", "--porcelain", "--untracked-files=no")),
        "machine": f"{platform.node()}: {os.cpu_count()} CPUs, {model or platform.processor()}, {platform.platform()}",
        "load_average": list(os.getloadavg()),
        "written": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def collect(plan: Plan, data_dir: Path) -> dict:
    runs = collect_runs(plan, data_dir)
    led = cost.Ledger(plan_dir(data_dir, plan) / "ledger.jsonl")
    return {
        "plan": plan.name,
        "scale": plan.scale,
        "description": plan.description,
        "runs": runs,
        "comparisons": compare(plan, runs),
        "compute": {"cpu_hours": led.cpu_hours(), "stages": led.records()},
        "provenance": provenance(),
    }


def write_json(path: Path, res: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(res, indent=1))
    tmp.replace(path)


def outcome_part(res: dict) -> dict:
    """results.json without what depends on how it was run (the kill-and-rerun test compares this)."""
    return {k: v for k, v in res.items() if k not in RUN_DEPENDENT}
