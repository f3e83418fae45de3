"""Episode subsets chosen at load time: a training run uses some episodes of a dataset, never a
re-exported copy (issue 25: 100 of 300 human episodes, K of the styles, the same dataset shared by
every cell of a study).

``EpisodeSubset`` (one per dataset, ``TrainConfig.subsets``) says which episodes: the first
``styles`` scene styles (in the order they first appear when the episodes are sorted by trial seed,
which for ``egohumanoid dataset build`` is the config's style order, since human episode j gets style
j mod K), then at most ``episodes`` of them taken round-robin over those styles, in trial-seed order
within each style. So 100 of a 300-episode build over 6 styles is the first 17 or 16 of each style
(balanced), and a 900-episode build over 3 styles yields 300 episodes from 1, 2 or 3 styles at the
same count (the scene-diversity study). ``actions_from="other"`` is the control that tells transfer
from "more images": each chosen episode keeps its frames and takes the actions of the next chosen
episode (cyclic), cut, or padded with its last action, to its own length.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class SubsetError(ValueError):
    """A subset cannot be taken from a dataset; the message says which key to change."""


@dataclass(frozen=True)
class EpisodeSubset:
    episodes: int = 0  # at most this many episodes (0: every episode of the chosen styles)
    styles: int = 0  # only the first K scene styles (first appearance by trial seed; 0: every style)
    actions_from: str = "own"  # own | other (the control: the next chosen episode's actions, cut or padded)

    def is_all(self) -> bool:
        return self.episodes == 0 and self.styles == 0 and self.actions_from == "own"

    def check(self) -> None:
        if self.episodes < 0 or self.styles < 0:
            raise SubsetError(f"subset {self}: episodes and styles must be >= 0 (0: all)")
        if self.actions_from not in ("own", "other"):
            raise SubsetError(f"subset actions_from '{self.actions_from}': own or other")


def _order(ep: dict) -> tuple:
    seed = ep.get("trial_seed")
    return (0 if seed is None else 1, -1 if seed is None else int(seed), int(ep["episode_index"]))


def choose_episodes(episodes: list[dict], subset: EpisodeSubset, where: str = "dataset") -> list[int]:
    """Positions in ``episodes`` (the dataset's episodes.jsonl rows) of the chosen episodes, in the
    chosen (round-robin) order. SubsetError when the dataset has fewer than asked."""
    subset.check()
    order = sorted(range(len(episodes)), key=lambda k: _order(episodes[k]))
    if subset.styles == 0 and subset.episodes == 0:
        return order
    if any(episodes[k].get("scene_style") is None for k in order):
        raise SubsetError(
            f"{where}: its episodes carry no scene_style tag (not an `egohumanoid dataset build` export), "
            "so no styles or episode count can be chosen; drop the subset"
        )
    styles: list[str] = []
    by_style: dict[str, list[int]] = {}
    for k in order:
        st = episodes[k]["scene_style"]
        if st not in by_style:
            styles.append(st)
            by_style[st] = []
        by_style[st].append(k)
    if subset.styles > len(styles):
        raise SubsetError(f"{where}: subset styles={subset.styles}, but the dataset has {len(styles)} ({styles})")
    chosen_styles = styles[: subset.styles] if subset.styles else styles
    avail = sum(len(by_style[s]) for s in chosen_styles)
    want = subset.episodes or avail
    if want > avail:
        raise SubsetError(
            f"{where}: subset episodes={subset.episodes}, but the dataset has {avail} episodes of the styles "
            f"{chosen_styles}; build more episodes or ask for fewer"
        )
    out: list[int] = []
    r = 0
    while len(out) < want:
        for s in chosen_styles:
            if r < len(by_style[s]) and len(out) < want:
                out.append(by_style[s][r])
        r += 1
    return out


def borrowed_actions(
    actions: np.ndarray, perturbed: np.ndarray, starts: np.ndarray, lens: np.ndarray, chosen: list[int]
) -> tuple[np.ndarray, np.ndarray]:
    """The control: (actions, perturbed) with each chosen episode's rows replaced by the next chosen
    episode's (cyclic), cut or padded with that episode's last row to the episode's own length. The
    padding repeats the last action and is not marked perturbed."""
    if len(chosen) < 2:
        raise SubsetError("actions_from=other needs at least 2 chosen episodes (an episode cannot borrow its own)")
    a, p = actions.copy(), perturbed.copy()
    for i, e in enumerate(chosen):
        d = chosen[(i + 1) % len(chosen)]
        s, n = int(starts[e]), int(lens[e])
        ds, dn = int(starts[d]), int(lens[d])
        take = min(n, dn)
        a[s : s + take] = actions[ds : ds + take]
        p[s : s + take] = perturbed[ds : ds + take]
        if take < n:
            a[s + take : s + n] = actions[ds + dn - 1]
            p[s + take : s + n] = False
    return a, p
