"""The analysis's tests on cases worked by hand (experiment/analysis.py, docs/results/ANALYSIS.md)."""

from __future__ import annotations

import pytest

from egohumanoid.experiment.analysis import (
    compare_task,
    holm,
    mcnemar_exact,
    paired_permutation,
    trials_per_arm,
    verdict,
)


def test_paired_permutation_is_exact_on_small_samples():
    # 10 pairs all +1: of the 2^10 sign patterns only all-plus and all-minus are as extreme
    assert paired_permutation([0.0] * 10, [1.0] * 10) == pytest.approx(2 / 1024)
    # differences +1, +1, +1, -1: mean 0.5; sign patterns with sum >= 2: 1 + 4 of 16, two-sided 10 / 16
    assert paired_permutation([0, 0, 0, 1], [1, 1, 1, 0]) == pytest.approx(10 / 16)
    assert paired_permutation([0.5, 1.0], [0.5, 1.0]) == 1.0, "every pair ties"
    assert paired_permutation([1.0] * 10, [0.0] * 10) == pytest.approx(2 / 1024), "two-sided"
    with pytest.raises(ValueError, match="equal-length"):
        paired_permutation([0, 1], [1])


def test_mcnemar_counts_only_the_discordant_pairs():
    a = [False] * 8 + [True] * 5
    b = [True] * 8 + [True] * 5  # 8 pairs only B passed, 5 both passed (concordant: ignored)
    p, only_b, only_a = mcnemar_exact(a, b)
    assert (only_b, only_a) == (8, 0) and p == pytest.approx(2 * 0.5**8)
    p, only_b, only_a = mcnemar_exact([False] * 6 + [True] * 2, [True] * 6 + [False] * 2)
    assert (only_b, only_a) == (6, 2) and p == pytest.approx(2 * (28 + 8 + 1) / 256)
    assert mcnemar_exact([True, False], [True, False]) == (1.0, 0, 0)


def test_holm_adjusts_in_order_and_stays_monotone():
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert holm([0.5]) == [0.5]
    assert holm([0.2, 0.9]) == pytest.approx([0.4, 0.9])
    assert holm([]) == []


def test_the_verdict_rule():
    assert verdict(+0.2, +0.19, 0.01) == "reproduced"
    assert verdict(-0.2, +0.19, 0.01) == "contradicted"
    assert verdict(+0.2, +0.19, 0.2) == "inconclusive"
    assert verdict(-0.2, -0.1, 0.001) == "reproduced", "the paper's direction may be a drop"
    assert verdict(0.0, 0.2, 0.0) == "inconclusive"
    assert verdict(0.3, None, 0.001) == "inconclusive", "no paper direction, no claim to reproduce"


def test_the_power_statement():
    assert 88 <= trials_per_arm(0.59, 0.78) <= 95  # the "~90 trials per arm"
    assert trials_per_arm(0.31, 0.82) == 14
    with pytest.raises(ValueError):
        trials_per_arm(0.5, 0.5)


def _trials(scores, successes=None):
    return [
        {"index": i, "score": s, "success": bool(successes[i]) if successes else s == 1.0} for i, s in enumerate(scores)
    ]


def test_compare_task_pairs_by_start_and_averages_the_seeds():
    a = [_trials([0.0, 0.5, 0.0, 0.5]), _trials([0.0, 0.0, 0.5, 0.5])]  # two seeds of A
    b = [_trials([1.0, 1.0, 0.5, 1.0]), _trials([1.0, 0.5, 1.0, 1.0])]
    r = compare_task(a, b, "score")
    assert r["pairs"] == 4 and r["seeds"] == [2, 2]
    assert r["a"] == pytest.approx(0.25) and r["b"] == pytest.approx(0.875) and r["diff"] == pytest.approx(0.625)
    # per-start differences 1.0, 0.5, 0.5, 0.5 all positive: 2 of 16 sign patterns as extreme
    assert r["p"] == pytest.approx(2 / 16)
    lo, hi = r["diff_ci95"]
    assert 0.5 <= lo <= r["diff"] <= hi <= 1.0
    s = compare_task(a, b, "success")
    assert (
        s["test"].startswith("McNemar") and s["only_b"] == 6 and s["only_a"] == 0
    )  # 3 + 3 of B's 8 (seed, start) pairs
    # a start only one side ran is left out of the pairs
    r = compare_task([_trials([0.0, 0.0, 0.0])], [_trials([1.0, 1.0])], "score")
    assert r["pairs"] == 2


def test_a_stage_metric_pairs_that_stage_s_pass_or_fail():
    def trials(carry):
        return [{"index": i, "score": 0.5 * c, "success": False, "stages": {"carry": bool(c), "place": False}}
                for i, c in enumerate(carry)]  # fmt: skip

    r = compare_task([trials([0] * 8 + [1, 1])], [trials([1] * 10)], "stage:1", stage="carry")
    assert r["test"].startswith("McNemar") and (r["only_b"], r["only_a"]) == (8, 0)
    assert r["a"] == 0.2 and r["b"] == 1.0 and r["p"] == pytest.approx(2 * 0.5**8)
