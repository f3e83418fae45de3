"""The comparisons of results.json (experiment/results.py): which cells a comparison pairs (``where``
picks the treatment's cell of a grid), Holm across tasks, the verdict against the paper's direction."""

from __future__ import annotations

import pytest

from egohumanoid.experiment.plan import load_plan
from egohumanoid.experiment.results import compare, outcome_part


def _run(cell, method, task, group, scores, seed=0):
    per = [{"index": i, "score": s, "success": s == 1.0} for i, s in enumerate(scores)]
    return {"run": f"{cell}-seed{seed}", "cell": cell, "method": method, "task": task, "seed": seed, "group": group,
            "evals": {"generalized": {"per_trial": per}}}  # fmt: skip


def test_where_picks_the_treatment_cell_of_the_grid_and_holm_runs_across_tasks():
    plan = load_plan("scaling")
    runs = []
    for task in ("pillow_placement", "toy_transfer"):
        s = task.split("_")[0]
        runs.append(_run(f"{s}_h0", "robot_only", task, {"human_episodes": 0}, [0.0] * 10))
        for h in (100, 200):
            runs.append(_run(f"{s}_h{h}_1to1", "cotrain_1to1", task, {"human_episodes": h, "ratio": "1:1"}, [0.0] * 10))
        better = [1.0] * 10 if task == "pillow_placement" else [0.0] * 9 + [0.5]
        runs.append(_run(f"{s}_h300_1to1", "cotrain_1to1", task, {"human_episodes": 300, "ratio": "1:1"}, better))
    c = next(x for x in compare(plan, runs) if x["name"] == "h300_vs_h0_cotrain_1to1")
    rows = {r["task"]: r for r in c["tasks"]}
    assert rows["pillow_placement"]["diff"] == 1.0 and rows["toy_transfer"]["diff"] == pytest.approx(0.05)
    assert rows["pillow_placement"]["p"] == pytest.approx(2 / 1024)  # 10 pairs all +1, exact
    assert rows["pillow_placement"]["p_holm"] == pytest.approx(2 * 2 / 1024)  # the smaller of 2 p-values, x2
    assert rows["pillow_placement"]["verdict"] == "reproduced"  # expect: greater
    assert rows["toy_transfer"]["verdict"] == "inconclusive" and rows["toy_transfer"]["p_holm"] == 1.0
    other = next(x for x in compare(plan, runs) if x["name"] == "h300_vs_h0_cotrain_2to1")
    assert all(r["state"] == "no such cells" for r in other["tasks"])


def test_outcome_part_leaves_out_how_it_was_run():
    res = {"plan": "p", "runs": [], "compute": {"cpu_hours": {"total": 1.0}}, "provenance": {"commit": "x"}}
    assert outcome_part(res) == {"plan": "p", "runs": []}


def test_a_table_i_claim_tests_the_task_s_own_stage():
    plan = load_plan("main")
    runs = []
    for seed in (0, 1):  # robot-only has two seeds, human-only one: seeds pair by order
        per = [
            {"index": i, "score": 0.0, "success": False, "stages": {"carry": False, "place": False}} for i in range(10)
        ]
        runs.append({**_run("pillow_robot_only", "robot_only", "pillow_placement", {}, [0.0] * 10, seed),
                     "evals": {"generalized": {"per_trial": per}}})  # fmt: skip
    per = [{"index": i, "score": 0.5, "success": False, "stages": {"carry": True, "place": False}} for i in range(10)]
    runs.append({**_run("pillow_human_only", "human_only", "pillow_placement", {}, [0.5] * 10),
                 "evals": {"generalized": {"per_trial": per}}})  # fmt: skip
    c = next(x for x in compare(plan, runs) if x["name"] == "navigation_transfers_s1")
    row = {r["task"]: r for r in c["tasks"]}
    assert set(row) == {"pillow_placement"}, "the comparison's own tasks (trash has no cells here)"
    r = row["pillow_placement"]
    assert r["stage"] == "carry" and r["paper"] == [0.0, 1.0] and (r["only_b"], r["only_a"]) == (10, 0)
    assert r["seeds"] == [2, 1] and r["verdict"] == "reproduced"
