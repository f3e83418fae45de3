"""The report's figures from pooled cells (experiment/figures.py, report.pooled): each drawn from the
cells that allow it, none from cells that do not; Table I with the paper's numbers beside ours."""

from __future__ import annotations

from egohumanoid.experiment.figures import fig4, fig5, scene_table, table1, view_bars
from egohumanoid.experiment.report import pooled


def _run(cell, scores, group=None, stages=("approach", "insert")):
    per = [{"index": i, "score": s, "success": s == 1.0, "stages": {"approach": s >= 0.5, "insert": s == 1.0}}
           for i, s in enumerate(scores)]  # fmt: skip
    ev = {
        "per_trial": per,
        "stages": [{"name": n} for n in stages],
        "average_score": {"value": sum(scores) / len(scores)},
    }
    return {"cell": cell, "group": group or {}, "evals": {"generalized": ev}}


def test_pooling_over_seeds_keeps_every_trial():
    p = pooled([_run("c", [1.0, 0.5]), _run("c", [0.0, 0.5])], "generalized")
    assert p["trials"] == 4 and p["seeds"] == 2 and p["score"] == 0.5 and p["per_seed_score"] == [0.75, 0.25]
    assert [s["k"] for s in p["stages"]] == [3, 1] and p["success"]["k"] == 1
    assert pooled([_run("c", [1.0]), {"evals": {"generalized": None}}], "generalized") is None, "a seed not done"


def _table(groups):
    out = {}
    for i, (method, g) in enumerate(groups):
        p = pooled([_run(f"c{i}", [0.5, 1.0, 0.0, 0.5])], "generalized")
        out[("generalized", "trash_disposal", method, f"c{i}")] = {**p, "group": g}
    return out


def test_each_figure_from_the_cells_that_allow_it(tmp_path):
    plain = _table([("robot_only", {}), ("cotrain", {})])
    assert fig4(plain, tmp_path / "f4.png").stat().st_size > 5000
    assert fig5(plain, tmp_path / "f5.png") is None and view_bars(plain, tmp_path / "v.png") is None
    assert scene_table(plain, tmp_path / "s.md") is None
    scal = _table([("robot_only", {"human_episodes": 0})] + [
        (f"cotrain_{r}", {"human_episodes": h, "ratio": r}) for r in ("1:1", "2:1") for h in (100, 300)
    ])  # fmt: skip
    assert fig5(scal, tmp_path / "f5.png").stat().st_size > 5000
    views = _table([("cotrain", {"view": "aligned"}), ("cotrain_raw_view", {"view": "raw"})])
    assert view_bars(views, tmp_path / "v.png").stat().st_size > 5000
    scenes = _table([("robot_only", {"human_scenes": 0}), ("cotrain_s3", {"human_scenes": 3})])
    md = scene_table(scenes, tmp_path / "s.md").read_text()
    assert "| generalized | trash_disposal | cotrain_s3 | 3 | approach 75, insert 25 | 50.0 [" in md
    paper = {"generalized": {"trash_disposal": {"robot_only": [65, 45]}}}
    md = table1(plain, tmp_path / "t1.md", paper).read_text()
    assert "| trash_disposal | robot_only | s1 approach 75 [65], s2 insert 25 [45] | 50.0 | 4 |" in md
    assert "| trash_disposal | cotrain | s1 approach 75, s2 insert 25 | 50.0 | 4 |" in md
