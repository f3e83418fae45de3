"""An evaluation refuses to run a learned policy on its own training or selection starts (eval/seeds.py)."""

from __future__ import annotations

import json

import pytest

from egohumanoid.eval.seeds import SELECTION_FILE, SeedOverlap, check_disjoint
from egohumanoid.eval.starts import explicit_starts, trial_starts


def _checkpoint(root, starts, selection=None):
    ck = root / "checkpoints" / "step_000100"
    ck.mkdir(parents=True)
    (ck / "model.safetensors").write_bytes(b"")  # check_disjoint reads meta.json only
    from egohumanoid.learn.checkpoint import FORMAT
    from egohumanoid.learn.configs import get_config, to_dict

    (ck / "config.json").write_text(json.dumps(to_dict(get_config("tiny"))))

    (ck / "meta.json").write_text(json.dumps({"format": FORMAT, "training_starts": starts}))
    if selection is not None:
        (root / SELECTION_FILE).write_text(json.dumps({"starts": selection}))
    return root


def test_training_and_selection_starts_are_refused(tmp_path):
    run = _checkpoint(
        tmp_path / "run",
        [["pillow_placement", "camp_bed_lab", s] for s in range(10)],
        selection=[{"style": "camp_bed_lab", "trial_seed": 4242}],
    )
    pol = [("vla", f"vla:{run}")]
    with pytest.raises(SeedOverlap, match="trained on 2 of these starts"):
        check_disjoint(pol, explicit_starts("pillow_placement", "lab", ["3", "7", "99"]), False)
    with pytest.raises(SeedOverlap, match="selected on 1"):
        check_disjoint(pol, explicit_starts("pillow_placement", "lab", ["4242"]), False)
    check_disjoint(pol, explicit_starts("pillow_placement", "lab", ["3"]), True)  # the overfit check's way
    check_disjoint(pol, trial_starts("pillow_placement", "lab", 5555, 20), False)  # disjoint: fine
    # another style with the same seed is another start
    check_disjoint(pol, explicit_starts("pillow_placement", "generalized", ["bedroom_oak:3"]), False)
    check_disjoint(
        [("oracle", "python:egohumanoid.tasks.oracle:from_env")],
        explicit_starts("pillow_placement", "lab", ["3"]),
        False,
    )


def test_a_checkpoint_that_does_not_say_what_it_learned_from_is_refused(tmp_path):
    run = _checkpoint(tmp_path / "old", None)
    with pytest.raises(SeedOverlap, match="does not record its training starts"):
        check_disjoint([("vla", f"vla:{run}")], trial_starts("pillow_placement", "lab", 1, 2), False)


def test_the_cli_refuses_with_a_clear_message(tmp_path, capsys):
    from egohumanoid.bench.policy import untrained_checkpoint
    from egohumanoid.cli import main

    ck = untrained_checkpoint(tmp_path / "run")
    meta = json.loads((ck / "meta.json").read_text())
    assert meta["training_starts"] == []  # trained on nothing: any start is fine
    meta["training_starts"] = [["pillow_placement", "camp_bed_lab", 3]]
    (ck / "meta.json").write_text(json.dumps(meta))
    args = ["eval", "--task", "pillow_placement", "--policy", f"vla:{tmp_path / 'run'}", "--trial-seeds", "3"]
    rc = main([*args, "--out", str(tmp_path / "e")])
    err = capsys.readouterr().err
    assert rc == 2 and "trained on 1 of these starts (camp_bed_lab:3)" in err, err
    assert not (tmp_path / "e" / "results.json").exists()
