"""The co-training sampler: exact robot:human ratio in every batch, each source seen once per its epoch."""

from __future__ import annotations

import numpy as np
import pytest

from egohumanoid.learn.sampler import RatioSampler, split_counts


@pytest.mark.parametrize(
    "ratio,batch,want",
    [
        ((1, 1), 8, (4, 4)),
        ((2, 1), 9, (6, 3)),
        ((1, 2), 9, (3, 6)),
        ((1, 0), 8, (8, 0)),
        ((0, 1), 8, (0, 8)),
        ((3, 1), 16, (12, 4)),
    ],
)
def test_every_batch_has_exactly_the_ratio(ratio, batch, want):
    s = RatioSampler(n_robot=23, n_human=41, batch_size=batch, ratio=ratio, seed=3)
    for step in range(200):
        r, h = s.batch(step)
        assert (len(r), len(h)) == want
        assert r.dtype == np.int64 and (r < 23).all() and (h < 41).all()


@pytest.mark.parametrize("n_robot,n_human", [(10, 37), (7, 7), (64, 5)])
def test_every_sample_seen_once_per_its_sources_epoch(n_robot, n_human):
    s = RatioSampler(n_robot=n_robot, n_human=n_human, batch_size=6, ratio=(2, 1), seed=11)
    nr, nh = s.per_batch
    steps = 60
    r = np.concatenate([s.batch(k)[0] for k in range(steps)])
    h = np.concatenate([s.batch(k)[1] for k in range(steps)])
    for stream, n in ((r, n_robot), (h, n_human)):
        full = len(stream) // n
        assert full >= 1
        for e in range(full):  # each complete epoch is a permutation of the source
            assert sorted(stream[e * n : (e + 1) * n]) == list(range(n))
        assert len(set(stream[full * n :])) == len(stream[full * n :])  # the partial epoch: no repeats
    # the sources are shuffled on their own: consecutive epochs use different orders
    assert not np.array_equal(r[:n_robot], r[n_robot : 2 * n_robot]) or n_robot < 3


def test_deterministic_per_seed_and_pure_in_step():
    a = RatioSampler(30, 40, 8, (1, 1), seed=5)
    b = RatioSampler(30, 40, 8, (1, 1), seed=5)
    c = RatioSampler(30, 40, 8, (1, 1), seed=6)
    for k in (0, 1, 17, 500):  # batch k does not depend on the batches drawn before it
        assert all(np.array_equal(x, y) for x, y in zip(a.batch(k), b.batch(k)))
    assert not np.array_equal(a.batch(0)[0], c.batch(0)[0])


def test_bad_ratio_or_missing_source_says_what_to_do():
    with pytest.raises(ValueError, match="cannot be split exactly 1:1"):
        split_counts(7, (1, 1))
    with pytest.raises(ValueError, match="not both 0"):
        split_counts(8, (0, 0))
    with pytest.raises(ValueError, match="no human frames"):
        RatioSampler(10, 0, 8, (1, 1))
    RatioSampler(10, 0, 8, (1, 0))  # robot-only needs no human data
