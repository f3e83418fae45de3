"""Episode subsets chosen at load time (learn/subset.py): round-robin over the first K styles, the
norm statistics and training starts of the chosen episodes only, and the borrowed-actions control."""

from __future__ import annotations

import numpy as np
import pytest

from egohumanoid import spec
from egohumanoid.config import override
from egohumanoid.learn.configs import get_config
from egohumanoid.learn.data import DatasetError, TrainingData
from egohumanoid.learn.subset import EpisodeSubset, choose_episodes
from egohumanoid.learn.toy import toy_frames

STYLES = ("oak", "linen", "navy")


def _eps(n_per_style: int) -> list[dict]:
    """Rows as a build writes them: human episode j has style j mod 3 and trial seed 50000 + j."""
    rows = [
        {"episode_index": j, "scene_style": STYLES[j % 3], "trial_seed": 50_000 + j} for j in range(3 * n_per_style)
    ]
    return rows[::-1]  # the file order must not matter: trial-seed order does


def test_round_robin_over_the_first_styles_in_trial_seed_order():
    eps = _eps(4)  # 12 episodes, 4 per style
    pos = {e["episode_index"]: k for k, e in enumerate(eps)}
    idx = lambda sub: [eps[k]["episode_index"] for k in choose_episodes(eps, sub)]  # noqa: E731
    assert idx(EpisodeSubset()) == list(range(12))
    assert idx(EpisodeSubset(episodes=5)) == [0, 1, 2, 3, 4]  # balanced: oak, linen, navy, oak, linen
    assert idx(EpisodeSubset(styles=1)) == [0, 3, 6, 9]
    assert idx(EpisodeSubset(styles=2, episodes=6)) == [0, 1, 3, 4, 6, 7]
    assert idx(EpisodeSubset(styles=2, episodes=3)) == [0, 1, 3]
    assert choose_episodes(eps, EpisodeSubset(styles=1))[0] == pos[0]  # positions in the given list
    with pytest.raises(ValueError, match="episodes=13"):
        choose_episodes(eps, EpisodeSubset(episodes=13))
    with pytest.raises(ValueError, match="styles=4"):
        choose_episodes(eps, EpisodeSubset(styles=4))
    with pytest.raises(ValueError, match="scene_style"):
        choose_episodes([{"episode_index": 0}], EpisodeSubset(episodes=1))
    with pytest.raises(ValueError, match="actions_from"):
        choose_episodes(eps, EpisodeSubset(actions_from="shuffled"))


def _dataset(root, lengths):
    """A human dataset of len(lengths) episodes (style j mod 3, trial seed 50000 + j); episode j's
    actions are all j / 100 in the left wrist's x (so whose actions a frame has is readable)."""
    from egohumanoid.formats.lerobot import ExportItem, write_lerobot

    items = []
    for j, n in enumerate(lengths):
        a = spec.empty_actions(n)
        a[:, spec.LEFT_WRIST.start] = j / 100
        fr = toy_frames("walk forward", n, "human", size=32, seed=j)
        tags = {"task_name": "pillow_placement", "scene_style": STYLES[j % 3], "trial_seed": 50_000 + j}
        items.append(
            ExportItem(actions=a, task="t", source="human", frames=lambda f=fr: iter(f), name=f"h{j}", tags=tags)
        )
    return write_lerobot(items, root)


def test_training_data_uses_only_the_chosen_episodes(tmp_path):
    root = _dataset(tmp_path / "h", [10, 12, 14, 16, 18, 20])
    kw = dict(image_size=32, chunk_length=8, text_buckets=64, text_max_tokens=4, cache_dir=tmp_path / "c")
    full = TrainingData([root], **kw)
    sub = TrainingData([root], subsets=[EpisodeSubset(styles=2, episodes=3)], **kw)  # episodes 0, 1, 3
    assert len(full.pools["human"]) == 90 and len(sub.pools["human"]) == 10 + 12 + 16
    assert sorted(r[2] for r in sub.training_starts()) == [50_000, 50_001, 50_003]
    x = sub.all_actions()[:, spec.LEFT_WRIST.start]
    assert sorted(set(np.round(x * 100).astype(int).tolist())) == [0, 1, 3]
    assert sub.episodes_chosen() == [{"dataset": str(root), "episodes": 6, "chosen": 3}]
    with pytest.raises(DatasetError, match="one per dataset"):
        TrainingData([root], subsets=[EpisodeSubset(), EpisodeSubset()], **kw)
    with pytest.raises(DatasetError, match="episodes=7"):
        TrainingData([root], subsets=[EpisodeSubset(episodes=7)], **kw)


def test_borrowed_actions_come_from_the_next_chosen_episode_cut_or_padded(tmp_path):
    root = _dataset(tmp_path / "h", [10, 12, 14, 16, 18, 20])
    kw = dict(image_size=32, chunk_length=8, text_buckets=64, text_max_tokens=4, cache_dir=tmp_path / "c")
    d = TrainingData([root], subsets=[EpisodeSubset(episodes=3, actions_from="other")], **kw)  # 0 <- 1 <- 2 <- 0
    s = d.sources[0]
    wx = lambda e: s.actions[s.ep_start[e] : s.ep_start[e] + s.ep_len[e], spec.LEFT_WRIST.start]  # noqa: E731
    assert np.allclose(wx(0), 0.01)  # 10 steps of episode 1's 12: cut
    assert np.allclose(wx(1), 0.02)  # 12 steps of episode 2's 14: cut
    assert np.allclose(wx(2), 0.0) and len(wx(2)) == 14  # episode 0's 10 steps, then its last action repeated
    assert np.allclose(wx(3), 0.03), "an episode not chosen keeps its own"
    ref = TrainingData([root], subsets=[EpisodeSubset(episodes=3)], **kw)
    assert np.array_equal(np.asarray(d.sources[0].frames), np.asarray(ref.sources[0].frames)), "frames kept"
    with pytest.raises(DatasetError, match="at least 2"):
        TrainingData([root], subsets=[EpisodeSubset(episodes=1, actions_from="other")], **kw)


def test_subsets_in_the_training_config_and_its_overrides():
    cfg = override(get_config("tiny"), "subsets=[{episodes: 100}, {styles: 2, actions_from: other}]")
    assert cfg.subsets == (EpisodeSubset(episodes=100), EpisodeSubset(styles=2, actions_from="other"))
    from egohumanoid.learn.configs import from_dict, to_dict

    assert from_dict(to_dict(cfg)) == cfg  # a checkpoint's config.json round trip
    with pytest.raises(ValueError, match="episode"):
        override(get_config("tiny"), "subsets=[{episode: 3}]")
