"""``experiment report PLAN``: docs/results/<plan>/ from the plan's working state: README.md (the
comparisons with their verdicts, tables as the paper's with the paper's number beside ours,
intervals, trial counts, commit, commands, machine, compute), results.json and the figures the
plan names and its cells allow (experiment/figures.py). A partly run plan gets a report of what is
done, marked as such.
"""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import numpy as np

from egohumanoid.eval.stats import bootstrap_mean, rate
from egohumanoid.experiment import cost
from egohumanoid.experiment.plan import Plan, load_plan
from egohumanoid.experiment.results import collect, write_json
from egohumanoid.experiment.stages import plan_dir
from egohumanoid.paths import REPO_ROOT


def pooled(runs: list[dict], ev: str) -> dict | None:
    """One cell's eval pooled over its training seeds (the trials of every seed, same starts each)."""
    got = [r["evals"].get(ev) for r in runs]
    if not got or any(g is None for g in got):
        return None
    trials = [t for g in got for t in g["per_trial"]]
    scores = [float(t["score"]) for t in trials]
    names = [s["name"] for s in got[0]["stages"]]
    return {
        "trials": len(trials),
        "seeds": len(got),
        "score": float(np.mean(scores)),
        "score_ci95": list(bootstrap_mean(scores)),
        "success": rate(sum(bool(t["success"]) for t in trials), len(trials)),
        "stages": [{"name": n, **rate(sum(bool(t["stages"].get(n)) for t in trials), len(trials))} for n in names],
        "per_seed_score": [g["average_score"]["value"] for g in got],
    }


def cells_table(res: dict) -> dict:
    """(eval, task, method, cell) -> pooled result; only finished ones."""
    out = {}
    for r in res["runs"]:
        for ev in r["evals"]:
            key = (ev, r["task"], r["method"], r["cell"])
            if key in out:
                continue
            same = [x for x in res["runs"] if x["cell"] == r["cell"]]
            p = pooled(same, ev)
            if p is not None:
                out[key] = {**p, "group": r["group"]}
    return out


def _ci(lo_hi) -> str:
    return f"[{lo_hi[0]:.2f}, {lo_hi[1]:.2f}]"


def _paper(plan: Plan, ev: str, task: str, method: str) -> str:
    v = (plan.paper.get(ev) or {}).get(task, {}).get(method) if isinstance(plan.paper.get(ev), dict) else None
    return "-" if v is None else f"{v:.2f}"


def summary_lines(res: dict) -> list[str]:
    lines = ["| claim | task | paper A -> B | ours A -> B | B - A [95 % CI] | pairs | p (Holm) | verdict |",
             "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for c in res["comparisons"]:
        for t in c["tasks"]:
            paper = f"{t['paper'][0]:.2f} -> {t['paper'][1]:.2f}" if t.get("paper") else "-"
            if "p" not in t:
                lines.append(f"| {c['claim']} | {t['task']} | {paper} | {t['state']} | | | | |")
                continue
            metric = c["metric"] + (f" {t['stage']}" if t.get("stage") else "")
            lines.append(
                f"| {c['claim']} ({c['baseline']} vs {c['treatment']}, {c['eval']}, {metric}) | {t['task']} | "
                f"{paper} | {t['a']:.2f} -> {t['b']:.2f} | {t['diff']:+.2f} {_ci(t['diff_ci95'])} | {t['pairs']} x "
                f"{min(t['seeds'])} seed(s) | {t['p']:.3g} ({t['p_holm']:.3g}) | **{t['verdict']}** |"
            )
    return lines


def eval_lines(plan: Plan, table: dict) -> list[str]:
    lines = []
    for ev in sorted({k[0] for k in table}):
        lines += [f"\n### Evaluation `{ev}`\n", "| task | method | cell | Average Score [95 % CI] | paper | success [Wilson 95 %] | "
                  "stages (consecutive) | trials x seeds |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for (e, task, method, cell), p in sorted(table.items()):
            if e != ev:
                continue
            st = ", ".join(f"{s['name']} {s['rate']:.2f}" for s in p["stages"])
            s = p["success"]
            lines.append(
                f"| {task} | {method} | {cell} | {p['score']:.2f} {_ci(p['score_ci95'])} | {_paper(plan, ev, task, method)} "
                f"| {s['k']}/{s['n']} {_ci(s['ci95'])} | {st} | {p['trials'] // p['seeds']} x {p['seeds']} |"
            )
    return lines


def write_report(plan: Plan, data_dir: Path, out: Path | None, argv: list[str]) -> Path:
    from egohumanoid.experiment.figures import draw
    from egohumanoid.experiment.run import estimate

    out = Path(
        out or REPO_ROOT / "docs" / "results" / (plan.name if plan.scale == 1 else f"{plan.name}@{plan.scale:g}")
    )
    out.mkdir(parents=True, exist_ok=True)
    res = collect(plan, data_dir)
    ran = plan_dir(data_dir, plan) / "results.json"  # written by the run that finished the plan: its provenance
    if ran.exists():
        res["provenance"] = {**json.loads(ran.read_text())["provenance"], "report": res["provenance"]}
    table = cells_table(res)
    figs = draw(plan, res, table, out)
    rows = estimate(plan, data_dir)
    left = sum(r["cpu_s"] for r in rows) / 3600
    rates = cost.Rates(data_dir)  # the full plan from nothing, at the rates measured here
    full = sum(r["cpu_s"] for r in estimate(load_plan(plan.source, 1.0), data_dir / ".nothing", rates=rates)) / 3600
    res["compute"]["estimated_left_cpu_h"] = round(left, 4)
    res["compute"]["full_plan_estimate_cpu_h"] = round(full, 2)
    write_json(out / "results.json", res)
    done = sum(all(v is not None for v in r["evals"].values()) for r in res["runs"])
    pv = res["provenance"]
    led = res["compute"]["cpu_hours"]
    md = [
        f"# Experiment `{plan.name}`" + (f" at scale {plan.scale:g}" if plan.scale != 1 else ""),
        "",
        plan.description.strip(),
        "",
    ]
    if done < len(res["runs"]):
        md += [f"**Partly run**: {done} of {len(res['runs'])} runs finished; the tables hold what is done.", ""]
    md += ["Analysis fixed before the runs: [ANALYSIS.md](../ANALYSIS.md).", "", "## Claims", ""]
    md += summary_lines(res) if res["comparisons"] else ["(this plan tests no claim)"]
    md += ["", "## Results"] + eval_lines(plan, table)
    if figs:
        md += ["", "## Figures", ""] + [f"- [{name}]({f.name})" for name, f in figs.items()]
        md += [f"\n![{name}]({f.name})" for name, f in figs.items() if f.suffix == ".png"]
    md += ["", "## How it was run", "", "| | |", "|---|---|"]
    run_cmd = f"egohumanoid experiment run {shlex.quote(plan.name)} --scale {plan.scale:g}"
    report_cmd = " ".join(shlex.quote(a) for a in ["egohumanoid", *argv[1:]])
    md += [f"| commit (of the run that finished the plan, at its start) | `{pv['commit']}`{' (with uncommitted changes)' if pv['dirty'] else ''} |",
           f"| machine | {pv['machine']}, load average {', '.join(f'{x:.1f}' for x in pv['load_average'])} "
           f"at the start ({pv['written']}) |",
           f"| commands | `{run_cmd}`, then `{report_cmd}` |",
           "| compute spent | " + ", ".join(f"{k} {v:.3f} CPU-h" for k, v in led.items()) + " |",
           f"| estimated left | {left:.3f} CPU-h |",
           f"| the full plan (scale 1) by the estimator | {cost.fmt_hours(full * 3600)} (~{full / 2:.2f} h on 2 idle cores) |"]  # fmt: skip
    md += [
        "",
        "Each stage's command and log: `<data-dir>/plans/<plan>/logs/`; every trial: `results.json` `runs[].evals`.",
    ]
    if plan.notes.strip():
        md += ["", "## Notes", "", plan.notes.strip()]
    (out / "README.md").write_text("\n".join(md) + "\n")
    return out
