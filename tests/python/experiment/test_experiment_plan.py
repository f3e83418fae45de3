"""Experiment plans (experiment/plan.py, checks.py): every plan in config/experiments/ loads, --scale
shrinks what it should, and bad plans get errors naming the key to fix; the budget refusal."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from egohumanoid.config import ConfigError
from egohumanoid.experiment.plan import PLANS_DIR, load_plan

PLANS = ("smoke", "main", "scaling", "view_ablation", "scene_diversity")


@pytest.mark.parametrize("name", PLANS)
def test_every_plan_loads_at_full_and_small_scale(name):
    full = load_plan(name)
    small = load_plan(name, 0.1)
    assert full.cells and small.cells and small.scale == 0.1
    for c in small.cells:
        assert all(e.trials >= 20 for e in c.evals), "never below 20 trials"


def test_scale_shrinks_episodes_and_steps_not_trials():
    p = load_plan("smoke", 0.5)
    ds = p.datasets["trash"]
    assert (ds.robot_episodes, ds.human_episodes) == (1, 2), "human: at least one per style (2 styles)"
    c = {c.name: c for c in p.cells}["cotrain"]
    assert c.set["steps"] == 30 and c.set["save_every"] == 10 and c.data[1].episodes == 2
    assert c.evals[0].trials == 20
    m = load_plan("main", 0.1)
    assert m.datasets["pillow_robot"].robot_episodes == 10 and m.datasets["pillow_human"].human_episodes == 30


def _write(tmp_path, edit):
    d = yaml.safe_load((PLANS_DIR / "smoke.yaml").read_text())
    edit(d)
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(d))
    return f


def _cells(d):
    return d["cells"]


BAD = [
    (lambda d: _cells(d)[0].update(confg="tiny"), r"cells\[0\]: unknown key 'confg' \(did you mean 'config'\?\)"),
    (lambda d: _cells(d)[0].pop("method"), r"cells\[0\]: missing key 'method'"),
    (lambda d: _cells(d)[1]["data"][1].update(dataset="trsh"), r"cells\[1\] \(cotrain\)\.data\[1\]\.dataset: 'trsh'"),
    (lambda d: _cells(d)[1]["data"][1].update(episodes=3), r"data\[1\]\.episodes: 3, but 'trash' builds 2"),
    (lambda d: _cells(d)[1]["data"][1].update(styles=3), r"data\[1\]\.styles: 3"),
    (lambda d: d["defaults"]["evals"][0].update(trials=10), r"evals\[0\] \(lab\)\.trials: at least 20"),
    (lambda d: d["defaults"]["evals"][0].update(seed=230502), r"\.seed: 230502 is the selection seed"),
    (lambda d: d["defaults"]["evals"][0].update(scene="kitchen"), r"\.scene: one of lab, generalized, heldout"),
    (lambda d: _cells(d)[0].update(set={"ratio": [1, 1]}), r"ratio 1:1 draws human samples"),
    (lambda d: _cells(d)[0].update(set={"stpes": 3}), r"cells\[0\] \(robot_only\)\.config/set: .*'stpes'"),
    (lambda d: _cells(d)[0].update(config="tinyy"), r"did you mean 'tiny'"),
    (lambda d: _cells(d)[1].update(name="robot_only"), r"names \['robot_only'\] given twice"),
    (lambda d: d["datasets"]["trash"].update(task="trash"), r"datasets\.trash\.task: unknown task 'trash'"),
    (lambda d: d["datasets"]["trash"].update(human_styles=9), r"datasets\.trash\.human_styles"),
    (lambda d: d["datasets"]["trash"].update(human_view="raw"), r"datasets\.trash\.human_view: raw re-exports human"),
    (lambda d: d["datasets"]["trash"].update(human_view="warped"), r"datasets\.trash\.human_view: aligned or raw"),
    (
        lambda d: d["comparisons"][0].update(baseline="robot"),
        r"comparisons\[0\] .*\.baseline: 'robot' is no cell's method",
    ),
    (lambda d: d["comparisons"][0].update(eval="generalized"), r"\.eval: no robot_only cell has an evaluation"),
    (lambda d: d.update(figures=["fig9"]), r"figures: 'fig9' is not one of"),
    (lambda d: d["comparisons"][0].update(metric="stage:3"), r"\.metric: stage:K with K in 1\.\.2"),
    (lambda d: d["comparisons"][0].update(metric="rate"), r"\.metric: score, success or stage:K"),
    (lambda d: d["comparisons"][0].update(tasks=["toy_transfer"]), r"\.tasks: 'toy_transfer' has no robot_only"),
    (
        lambda d: _cells(d).append({**_cells(d)[1], "name": "cotrain2"}),
        r"\.where: method cotrain on trash_disposal matches",
    ),
    (lambda d: _cells(d)[0].update(set={"seed": 3}), r"\.set: datasets, subsets and seed come from"),
]


@pytest.mark.parametrize("edit,message", BAD)
def test_bad_plans_name_the_key_to_fix(tmp_path, edit, message):
    with pytest.raises(ConfigError, match=message):
        load_plan(_write(tmp_path, edit))


def test_an_eval_start_that_is_a_training_start_is_refused(tmp_path):
    """Seeds checked in code: find an eval seed whose first start's trial seed is a robot episode's
    trial seed of some build seed (dataset build: seed * 100000 + i), and build that dataset."""
    from egohumanoid.eval.starts import trial_starts

    for s in range(200_000):
        ts = trial_starts("trash_disposal", "lab", s, 1)[0].trial_seed
        if ts % 100_000 < 40:
            break
    else:  # pragma: no cover - the hash makes 1 in 2,500 seeds qualify
        pytest.fail("no such eval seed")

    def edit(d):
        d["datasets"]["trash"].update(seed=ts // 100_000, robot_episodes=40)
        d["defaults"]["evals"][0].update(seed=s)

    with pytest.raises(ConfigError, match=r"starts are starts the cell is trained on"):
        load_plan(_write(tmp_path, edit))
    assert np.isfinite(ts)


def test_scale_and_plan_name_errors():
    with pytest.raises(ConfigError, match=r"did you mean 'smoke'"):
        load_plan("smoek")
    with pytest.raises(ConfigError, match=r"--scale must be in \(0, 1\]"):
        load_plan("smoke", 2.0)


def test_run_refuses_a_plan_over_the_budget(tmp_path, capsys):
    from egohumanoid.experiment.run import run_plan

    rc = run_plan(load_plan("main"), tmp_path / "data", budget_h=1.0, force=False)
    err = capsys.readouterr().err
    assert rc == 3 and "over --budget 1" in err and "--force" in err
    assert "estimated cost" in err and "(default)" in err, "the estimate first, from the stated defaults"
    assert not (tmp_path / "data" / "datasets").exists(), "nothing ran"


def test_the_cli_refuses_a_data_dir_in_the_checkout(capsys):
    from egohumanoid import cli
    from egohumanoid.paths import REPO_ROOT

    assert cli.main(["experiment", "status", "smoke", "--data-dir", str(REPO_ROOT / "runs")]) == 2
    assert "inside the checkout" in capsys.readouterr().err


def test_builds_are_shared_between_plans_and_the_raw_view_reuses_its_aligned_build(tmp_path):
    from egohumanoid.experiment.stages import DatasetStage, RawHumanStage, stages

    folders = {}
    for name in ("main", "scaling", "scene_diversity"):
        for s in stages(load_plan(name), tmp_path):
            if isinstance(s, DatasetStage):
                folders.setdefault(s.folder.name, set()).add(name)
    trash = [f for f in folders if f.startswith("trash_disposal-r100-h0-")]
    assert len(trash) == 1 and folders[trash[0]] == {"main", "scene_diversity"}, "one robot build for both plans"
    st = {s.key: s for s in stages(load_plan("view_ablation"), tmp_path)}
    raw, aligned = st["dataset/toy_human_raw"], st["dataset/toy_human"]
    assert isinstance(raw, RawHumanStage) and raw.source == aligned.folder and raw.folder != aligned.folder
    assert [k for k in st if k.startswith("dataset/")].index("dataset/toy_human") < list(st).index(
        "dataset/toy_human_raw"
    )
    train = st["train/toy_cotrain_raw-seed0"]
    assert train.datasets[1] == str(raw.folder / "toy_transfer" / "human")


def test_status_says_what_a_live_run_is_on_and_what_is_left(tmp_path):
    """A run holds the plan's lock and names its stage (run.py); status reads both, and counts every
    stage of a fresh folder as left with the estimate from the stated defaults."""
    import fcntl
    import json

    from egohumanoid.experiment.run import LOCK_FILE, RUNNING_FILE, format_status, status
    from egohumanoid.experiment.stages import plan_dir

    plan = load_plan("smoke")
    st = status(plan, tmp_path)
    assert st["running"] is None and st["spent_cpu_h"] == {"total": 0.0}
    assert {k: v["left"] for k, v in st["kinds"].items()} == {"dataset": 1, "train": 2, "select": 2, "eval": 2}
    assert st["est_left_cpu_h"] > 0
    pd = plan_dir(tmp_path, plan)
    pd.mkdir(parents=True)
    with open(pd / LOCK_FILE, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        (pd / RUNNING_FILE).write_text(json.dumps({"pid": 1, "stage": "train/cotrain-seed0", "since": 0}))
        st = status(plan, tmp_path)
    assert st["running"] == "train/cotrain-seed0" and st["kinds"]["train"]["running"] == 1
    assert "running train/cotrain-seed0" in format_status(st)
    assert status(plan, tmp_path)["running"] is None, "the lock released: nothing runs (a stale running.json)"


def test_tasks_restrict_a_plan_to_part_of_its_cells(tmp_path):
    from egohumanoid.experiment.plan import restrict
    from egohumanoid.experiment.stages import DatasetStage, plan_dir, stages

    full = load_plan("main")
    part = restrict(full, ["pillow_placement", "trash_disposal"])
    assert {c.task for c in part.cells} == {"pillow_placement", "trash_disposal"} and len(part.cells) == 10
    assert plan_dir(tmp_path, part) == plan_dir(tmp_path, full), "the same folder: part of the same plan"
    built = {s.ds.task for s in stages(part, tmp_path) if isinstance(s, DatasetStage)}
    assert built == {"pillow_placement", "trash_disposal"}, "only the datasets its cells read"
    with pytest.raises(ConfigError, match="--tasks toy: the plan main has cells of"):
        restrict(full, ["toy"])


def test_cells_restrict_a_plan_to_the_named_cells(tmp_path):
    from egohumanoid.experiment.plan import restrict_cells
    from egohumanoid.experiment.stages import plan_dir, stages

    full = load_plan("smoke")
    part = restrict_cells(full, ["robot_only"])
    assert [c.name for c in part.cells] == ["robot_only"]
    assert plan_dir(tmp_path, part) == plan_dir(tmp_path, full)
    keys = [s.key for s in stages(part, tmp_path)]
    assert keys == ["dataset/trash", "train/robot_only-seed0", "select/robot_only-seed0", "eval/robot_only-seed0/lab"]
    with pytest.raises(ConfigError, match=r"--cells robot_onyl \(did you mean 'robot_only'\?\): the plan smoke"):
        restrict_cells(full, ["robot_onyl"])
