"""``results.json`` and ``results.png`` of an evaluation, from its trial records.

results.json: per policy (side by side, same starts) the trial count, trial seeds and styles,
the success rate, the Average Score and the per-stage consecutive success rates, each with a Wilson
95 % interval (eval/stats.py), how the trials ended, and every failure (stage, predicate reason,
time). results.png: a table in the style of the paper's Table I (stage rates, Average Score,
success per policy) above bar charts of the stage rates with their intervals, bars coloured by
stage kind (locomotion / manipulation).
"""

from __future__ import annotations

import json
from pathlib import Path

from egohumanoid.eval.stats import aggregate
from egohumanoid.tasks.scene import STAGES

KIND_COLOUR = {"L": "#4C72B0", "M": "#DD8452"}
KIND_NAME = {"L": "locomotion", "M": "manipulation"}


def _every(ident: dict, label: str) -> int:
    """The policy's camera frames per inference (eval.json: one N for all before per-policy settings)."""
    every = ident.get("chunk_every", 1)
    return int(every.get(label, 1) if isinstance(every, dict) else every)


def build_results(ident: dict, policies: list[tuple[str, str]], records: list[dict], starts) -> dict:
    stages = list(STAGES[ident["task"]])
    out = {
        **{k: ident[k] for k in ("task", "scene", "seed", "prompt", "time_limit_s")},
        "stages": [{"name": n, "kind": k, "kind_name": KIND_NAME[k]} for n, k in stages],
        "trials_requested": len(starts),
        "starts": [{"index": s.index, "trial_seed": s.trial_seed, "style": s.style} for s in starts],
        "policies": [],
    }
    wanted = {(s.index, s.trial_seed) for s in starts}
    for label, spec in policies:
        recs = sorted(
            (r for r in records if r["policy_label"] == label and (r["index"], r["trial_seed"]) in wanted),
            key=lambda r: r["index"],
        )
        agg = aggregate([r for r in recs], stages) if recs else aggregate([], stages)
        out["policies"].append(
            {
                "label": label,
                "spec": spec,
                "chunk_every": _every(ident, label),
                **agg,
                "trial_seeds": [r["trial_seed"] for r in recs],
                "styles": [r["style"] for r in recs],
                "failures": [
                    {
                        "index": r["index"],
                        "trial_seed": r["trial_seed"],
                        "style": r["style"],
                        "ended": r["ended"],
                        **(r.get("failure") or {}),
                        **({"error": r["error"][-300:]} if r.get("error") else {}),
                    }
                    for r in recs
                    if not r["success"]
                ],
                "videos": [r["video"] for r in recs if r.get("video")],
                "per_trial": [
                    {
                        k: r.get(k)
                        for k in (
                            "index",
                            "trial_seed",
                            "style",
                            "stages",
                            "score",
                            "success",
                            "ended",
                            "failure",
                            "stage_times_s",
                            "t_end_s",
                            "wall_s",
                            "video",
                            "error",
                        )
                    }
                    for r in recs
                ],
            }
        )
    return out


def _pct(x: float) -> str:
    return f"{100 * x:.0f}%"


def plot_results(res: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    pols, stages = res["policies"], res["stages"]
    fig = plt.figure(figsize=(max(8.0, 1.6 * (len(stages) + 3)), 3.0 + 0.35 * len(pols) + 3.6), dpi=100)
    gs = fig.add_gridspec(2, 1, height_ratios=[0.6 + 0.3 * len(pols), 3.2])
    ax = fig.add_subplot(gs[0])
    ax.axis("off")
    cols = (
        ["Method"]
        + [f"S{i + 1} {s['name']} ({s['kind']})" for i, s in enumerate(stages)]
        + ["Avg. Score", "Success", "n"]
    )
    rows = [
        [p["label"]]
        + [_pct(s["rate"]) for s in p["stages"]]
        + [f"{p['average_score']['value']:.2f}", _pct(p["success"]["rate"]), str(p["trials"])]
        for p in pols
    ]
    tab = ax.table(cellText=rows, colLabels=cols, loc="center", cellLoc="center")
    tab.auto_set_font_size(False)
    tab.set_fontsize(9)
    tab.scale(1.0, 1.4)
    for j, s in enumerate(stages):
        tab[0, j + 1].set_facecolor(KIND_COLOUR[s["kind"]] + "55")
    ax.set_title(
        f"{res['task']} ({res['scene']} scenes, seed {res['seed']}): stage-wise consecutive success", fontsize=11
    )
    ax = fig.add_subplot(gs[1])
    width = 0.8 / max(1, len(pols))
    labels = [f"S{i + 1} {s['name']}" for i, s in enumerate(stages)] + ["Avg. Score", "Success"]
    for pi, p in enumerate(pols):
        vals = [s["rate"] for s in p["stages"]] + [p["average_score"]["value"], p["success"]["rate"]]
        cis = [s["ci95"] for s in p["stages"]] + [p["average_score"]["ci95"], p["success"]["ci95"]]
        colours = [KIND_COLOUR[s["kind"]] for s in stages] + ["#55A868", "#8172B3"]
        xs = [i + (pi - (len(pols) - 1) / 2) * width for i in range(len(vals))]
        err = [[max(0.0, v - c[0]) for v, c in zip(vals, cis)], [max(0.0, c[1] - v) for v, c in zip(vals, cis)]]
        ax.bar(
            xs,
            vals,
            width * 0.92,
            color=colours,
            edgecolor="black",
            alpha=1.0 - 0.45 * pi / max(1, len(pols)),
            hatch=["", "//", "..", "xx", "\\\\"][pi % 5],
            yerr=err,
            capsize=3,
            ecolor="0.35",
        )
        for x, v in zip(xs, vals):  # the value inside a tall bar, above a short one (clear of the CI bars)
            ax.text(
                x,
                v / 2 if v > 0.2 else v + 0.02,
                f"{v:.2f}",
                ha="center",
                fontsize=7,
                color="white" if v > 0.2 else "black",
                rotation=90 if len(pols) > 2 else 0,
            )
    ax.set_xticks(range(len(labels)), labels)
    ax.set_ylim(0, 1.12)
    ax.set_ylabel("rate (Wilson 95 % CI)")
    handles = [Patch(color=KIND_COLOUR[k], label=KIND_NAME[k]) for k in ("L", "M")]
    handles += [
        Patch(
            facecolor="white",
            edgecolor="black",
            hatch=["", "//", "..", "xx", "\\\\"][i % 5],
            label=f"{p['label']} (n={p['trials']})",
        )
        for i, p in enumerate(pols)
    ]
    ax.legend(handles=handles, loc="upper right", fontsize=8, ncol=2)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def write_outputs(out: Path, ident: dict, policies, records, starts) -> dict:
    res = build_results(ident, policies, records, starts)
    (out / "results.json").write_text(json.dumps(res, indent=2))
    plot_results(res, out / "results.png")
    return res
