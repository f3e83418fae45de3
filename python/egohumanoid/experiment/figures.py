"""The report's figures (matplotlib), each drawn only when the plan names it and its cells allow it:

- ``fig4``: Average Score per task and method, one panel per evaluation (the paper's Fig. 4:
  in-domain vs generalization), bars with their trial-bootstrap 95 % intervals;
- ``table1``: stage-wise consecutive success per task and method (the paper's Table I), a table;
- ``fig5``: Average Score vs human demonstrations, one line per robot:human ratio, a panel per task
  (cells tagged ``group: {human_episodes, ratio}``);
- ``view_bars``: view-aligned vs raw human frames per task (cells tagged ``group: {view}``);
- ``scene_table``: stage rates and Average Score vs the number of human scenes (``group: {human_scenes}``).
"""

from __future__ import annotations

from pathlib import Path

from egohumanoid.experiment.plan import METHODS_ORDER, Plan


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _order(methods) -> list[str]:
    return sorted(methods, key=lambda m: (METHODS_ORDER.index(m) if m in METHODS_ORDER else 99, m))


def fig4(table: dict, path: Path) -> Path | None:
    evals = sorted({k[0] for k in table})
    if not evals:
        return None
    plt = _plt()
    fig, axes = plt.subplots(1, len(evals), figsize=(5.5 * len(evals), 4), squeeze=False)
    for ax, ev in zip(axes[0], evals):
        rows = {(k[1], k[2]): v for k, v in table.items() if k[0] == ev}
        tasks = sorted({t for t, _ in rows})
        methods = _order({m for _, m in rows})
        w = 0.8 / max(1, len(methods))
        for j, m in enumerate(methods):
            xs, ys, lo, hi = [], [], [], []
            for i, t in enumerate(tasks):
                if (t, m) in rows:
                    p = rows[(t, m)]
                    xs.append(i + (j - (len(methods) - 1) / 2) * w)
                    ys.append(p["score"])
                    lo.append(p["score"] - p["score_ci95"][0])
                    hi.append(p["score_ci95"][1] - p["score"])
            ax.bar(xs, ys, w * 0.9, yerr=[lo, hi], capsize=3, label=m)
        ax.set_xticks(range(len(tasks)), [t.replace("_", "\n") for t in tasks])
        ax.set_ylim(0, 1.05)
        ax.set_title(f"{ev}: Average Score (trial bootstrap 95 % CI)")
        ax.legend(fontsize=8)
        ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def table1(table: dict, path: Path, paper: dict | None = None) -> Path | None:
    """A markdown table file: stage-wise consecutive success per evaluation, task and method, ours
    (percent) with the paper's in brackets where the plan gives them (``paper.table1.<eval>``)."""
    if not table:
        return None
    paper = paper or {}
    lines = ["# Stage-wise consecutive success (the paper's Table I; [the paper's])", ""]
    for ev in sorted({k[0] for k in table}):
        lines += [f"## `{ev}`", "", "| task | method | stages | Average Score | trials |", "|---|---|---|---|---|"]
        for (e, task, method, _cell), p in sorted(table.items()):
            if e == ev:
                theirs = (paper.get(ev) or {}).get(task, {}).get(method)
                st = ", ".join(
                    f"s{i + 1} {s['name']} {100 * s['rate']:.0f}" + (f" [{theirs[i]:g}]" if theirs else "")
                    for i, s in enumerate(p["stages"])
                )
                lines.append(f"| {task} | {method} | {st} | {100 * p['score']:.1f} | {p['trials']} |")
        lines.append("")
    path.write_text("\n".join(lines))
    return path


def fig5(table: dict, path: Path) -> Path | None:
    pts = [(k, v) for k, v in table.items() if "human_episodes" in v["group"] and "ratio" in v["group"]]
    if not pts:
        return None
    plt = _plt()
    tasks = sorted({k[1] for k, _ in pts})
    fig, axes = plt.subplots(1, len(tasks), figsize=(5 * len(tasks), 3.8), squeeze=False)
    for ax, task in zip(axes[0], tasks):
        mine = [(k, v) for k, v in pts if k[1] == task]
        base = [v for _, v in mine if v["group"]["human_episodes"] == 0]
        for ratio in sorted({v["group"]["ratio"] for _, v in mine if v["group"]["human_episodes"] > 0}):
            line = sorted(
                ((v["group"]["human_episodes"], v) for _, v in mine if v["group"]["ratio"] == ratio), key=lambda x: x[0]
            )
            line = [(0, base[0])] + line if base and line[0][0] != 0 else line
            xs = [x for x, _ in line]
            ax.errorbar(xs, [v["score"] for _, v in line], capsize=3, marker="o", label=f"robot:human {ratio}",
                        yerr=[[v["score"] - v["score_ci95"][0] for _, v in line],
                              [v["score_ci95"][1] - v["score"] for _, v in line]])  # fmt: skip
        ax.set_xlabel("human demonstrations")
        ax.set_ylabel("Average Score")
        ax.set_ylim(0, 1.05)
        ax.set_title(task)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def view_bars(table: dict, path: Path) -> Path | None:
    pts = {(k[1], v["group"]["view"]): v for k, v in table.items() if "view" in v["group"]}
    if not pts:
        return None
    plt = _plt()
    tasks, views = sorted({t for t, _ in pts}), sorted({v for _, v in pts})
    fig, ax = plt.subplots(figsize=(2 + 2 * len(tasks), 3.8))
    w = 0.8 / len(views)
    for j, view in enumerate(views):
        got = [(i, pts[(t, view)]) for i, t in enumerate(tasks) if (t, view) in pts]
        ax.bar([i + (j - (len(views) - 1) / 2) * w for i, _ in got], [p["score"] for _, p in got], w * 0.9,
               yerr=[[p["score"] - p["score_ci95"][0] for _, p in got], [p["score_ci95"][1] - p["score"] for _, p in got]],
               capsize=3, label=f"human frames {view}")  # fmt: skip
    ax.set_xticks(range(len(tasks)), tasks)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("Average Score")
    ax.set_title("View alignment ablation (co-training)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def scene_table(table: dict, path: Path) -> Path | None:
    pts = sorted(((v["group"]["human_scenes"], k, v) for k, v in table.items() if "human_scenes" in v["group"]),
                 key=lambda x: (x[1][0], x[1][1], x[0]))  # fmt: skip
    if not pts:
        return None
    lines = ["# Scene diversity of the human data (the paper's Table II)", "",
             "| eval | task | method | # human scenes | stages | Average Score [95 % CI] | trials |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for n, (ev, task, method, _c), p in pts:
        st = ", ".join(f"{s['name']} {100 * s['rate']:.0f}" for s in p["stages"])
        lo, hi = p["score_ci95"]
        lines.append(
            f"| {ev} | {task} | {method} | {n} | {st} | {100 * p['score']:.1f} [{100 * lo:.1f}, {100 * hi:.1f}] | {p['trials']} |"
        )
    path.write_text("\n".join(lines) + "\n")
    return path


DRAW = {"fig4": (fig4, "fig4.png"), "table1": (table1, "table1.md"), "fig5": (fig5, "fig5.png"),
        "view_bars": (view_bars, "view_bars.png"), "scene_table": (scene_table, "scene_table.md")}  # fmt: skip


def draw(plan: Plan, res: dict, table: dict, out: Path) -> dict[str, Path]:
    """The plan's figures that its finished cells allow -> {name: file}."""
    made = {}
    for name in plan.figures:
        fn, fname = DRAW[name]
        f = fn(table, out / fname, plan.paper.get("table1")) if name == "table1" else fn(table, out / fname)
        if f is not None:
            made[name] = f
    return made
