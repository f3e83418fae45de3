"""The fixed list of initial states of an evaluation: trial i of (task, family, seed) gets a trial
seed and a style that depend only on (seed, i) (not on the trial count, so a longer eval extends a
shorter one), and every policy runs on the same list."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from egohumanoid.tasks.config import TasksConfig, default_config

#: Salt of the style order, so it is not correlated with the trial seeds.
_STYLE_SALT = 0x5EED


@dataclass(frozen=True)
class TrialStart:
    index: int  # trial number in the eval, from 0
    trial_seed: int  # seeds the scene's start, layout, camera and distractors (tasks/scene.py)
    style: str  # the scene style (lab: the lab style; generalized / heldout: one of the family's)


def trial_starts(task: str, family: str, seed: int, n: int, cfg: TasksConfig | None = None) -> list[TrialStart]:
    """Trials 0..n-1. Styles cycle through the family (generalized: the non-held-out styles; heldout:
    the held-out ones) in an order shuffled by ``seed``, so n >= the style count covers each style."""
    cfg = cfg or default_config()
    styles = cfg.family(task).styles(family)
    order = np.random.default_rng([_STYLE_SALT, int(seed)]).permutation(len(styles))
    out = []
    for i in range(int(n)):
        ts = int(np.random.SeedSequence([int(seed), i]).generate_state(1)[0] % (2**31 - 1))
        out.append(TrialStart(i, ts, styles[int(order[i % len(styles)])]))
    return out


def explicit_starts(task: str, family: str, items: list[str], cfg: TasksConfig | None = None) -> list[TrialStart]:
    """Trials on given starts: ``SEED`` (lab: the lab style; other families: the family's styles in
    turn) or ``STYLE:SEED``, e.g. the trial seeds of recorded demonstrations (dataset/build.py)."""
    cfg = cfg or default_config()
    styles = cfg.family(task).styles(family)
    out = []
    for i, it in enumerate(items):
        style, sep, seed = str(it).strip().rpartition(":")
        try:
            ts = int(seed)
        except ValueError:
            raise ValueError(f"trial seed '{it}': expected SEED or STYLE:SEED with an integer SEED") from None
        if ts < 0:
            raise ValueError(f"trial seed '{it}': must be >= 0")
        if not sep:
            style = styles[i % len(styles)]
        elif style not in styles:
            raise ValueError(
                f"trial seed '{it}': style '{style}' is not a {family} style of {task} ({', '.join(styles)})"
            )
        out.append(TrialStart(i, ts, style))
    if not out:
        raise ValueError("--trial-seeds needs at least one seed")
    return out
