"""An evaluation never runs a learned policy on a start it was trained or selected on (a check in
code, not a convention).

A ``vla:`` checkpoint records the (task, style, trial seed) of every training episode in its
meta.json (``training_starts``, learn/checkpoint.py) and, once a checkpoint was selected by
closed-loop validation (eval/select.py), the validation starts in ``selection.json`` beside it.
``check_disjoint`` refuses an evaluation whose starts meet either set; the overfit check, which
evaluates on its own training starts on purpose, says so with ``allow_training_starts``.
"""

from __future__ import annotations

import json
from pathlib import Path

from egohumanoid.eval.starts import TrialStart

SELECTION_FILE = "selection.json"


class SeedOverlap(ValueError):
    """An evaluation's starts include a learned policy's training or selection starts."""


def _vla_path(spec: str) -> Path | None:
    return Path(spec[len("vla:") :]).expanduser() if spec.startswith("vla:") else None


def policy_starts(spec: str) -> tuple[set | None, set]:
    """(training starts or None when the checkpoint does not record them, selection starts) of a policy
    spec, as {(style, trial seed)} of its task; (set(), set()) for policies that learned nothing."""
    path = _vla_path(spec)
    if path is None:
        return set(), set()
    from egohumanoid.learn.checkpoint import latest

    ck = latest(path)
    if ck is None:
        return None, set()
    meta = json.loads((ck / "meta.json").read_text())
    rows = meta.get("training_starts")
    train = None if rows is None else {(r[1], r[2]) for r in rows if r[2] is not None}
    sel = set()
    for f in (ck / SELECTION_FILE, ck.parent / SELECTION_FILE, ck.parent.parent / SELECTION_FILE):
        if f.exists():
            sel |= {(s["style"], int(s["trial_seed"])) for s in json.loads(f.read_text())["starts"]}
            break
    return train, sel


def check_disjoint(policies: list[tuple[str, str]], starts: list[TrialStart], allow_training_starts: bool) -> None:
    """Raise SeedOverlap when a learned policy would be evaluated on a start it was trained or selected
    on, or when its checkpoint does not say what it was trained on (unless ``allow_training_starts``)."""
    if allow_training_starts:
        return
    mine = {(s.style, int(s.trial_seed)) for s in starts}
    for label, spec in policies:
        train, sel = policy_starts(spec)
        if train is None:
            raise SeedOverlap(
                f"policy '{label}' ({spec}): its checkpoint does not record its training starts (trained before "
                "they were kept), so this evaluation cannot check that it is disjoint from them; retrain, or pass "
                "--allow-training-starts to evaluate anyway"
            )
        for what, seen in (("trained", train), ("selected", sel)):
            both = sorted(mine & seen)
            if both:
                shown = ", ".join(f"{st}:{ts}" for st, ts in both[:5])
                raise SeedOverlap(
                    f"policy '{label}' was {what} on {len(both)} of these starts ({shown}{', ...' if len(both) > 5 else ''}): "
                    "evaluate on another --seed (an evaluation must be disjoint from training and selection), or pass "
                    "--allow-training-starts for an overfit check"
                )
