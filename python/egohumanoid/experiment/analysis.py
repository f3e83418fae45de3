"""The tests the analysis plan fixes (docs/results/ANALYSIS.md): a paired permutation test of the
Average Score per task, McNemar's exact test of success per task, Holm's correction across the
tasks of a comparison, the reproduced / contradicted / inconclusive rule, and the power statement.

Pairs are trials on the same start (the same eval seed and trial index). With several training
seeds per method, the unit is the start: each method's per-start score is the mean over its seeds
(the permutation test), and for success the seeds pair by position (seed list order), every
(seed pair, start) one McNemar pair.
"""

from __future__ import annotations

import math

import numpy as np

ALPHA = 0.05
PERMUTATIONS = 100_000  # exact (every sign pattern) when 2^n is at most this, else Monte Carlo
PERMUTATION_SEED = 0


def paired_permutation(a: list[float], b: list[float], n_resamples: int = PERMUTATIONS) -> float:
    """Two-sided p of the mean paired difference b - a under random sign flips of the pairs
    (scipy.stats.permutation_test, permutation_type='samples'); 1.0 when every pair ties."""
    from scipy import stats

    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape or a.ndim != 1 or len(a) == 0:
        raise ValueError(f"paired_permutation: two equal-length non-empty lists, got {a.shape} and {b.shape}")
    if np.all(a == b):
        return 1.0
    res = stats.permutation_test(
        (a, b),
        lambda x, y, axis: np.mean(y - x, axis=axis),
        permutation_type="samples",
        vectorized=True,
        n_resamples=n_resamples,
        alternative="two-sided",
        random_state=PERMUTATION_SEED,
    )
    return float(min(1.0, res.pvalue))


def mcnemar_exact(a: list[bool], b: list[bool]) -> tuple[float, int, int]:
    """(two-sided exact p, pairs only B passed, pairs only A passed): a binomial test of the discordant pairs."""
    from scipy import stats

    if len(a) != len(b) or not a:
        raise ValueError(f"mcnemar_exact: two equal-length non-empty lists, got {len(a)} and {len(b)}")
    only_b = sum(1 for x, y in zip(a, b) if y and not x)
    only_a = sum(1 for x, y in zip(a, b) if x and not y)
    if only_a + only_b == 0:
        return 1.0, 0, 0
    return float(stats.binomtest(only_b, only_a + only_b, 0.5).pvalue), only_b, only_a


def holm(pvalues: list[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values (same order as given)."""
    m = len(pvalues)
    order = sorted(range(m), key=lambda i: pvalues[i])
    adj = [0.0] * m
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * pvalues[i]))
        adj[i] = running
    return adj


def verdict(diff: float, paper_diff: float | None, p_adjusted: float, alpha: float = ALPHA) -> str:
    """reproduced: the paper's direction, significant after correction; contradicted: the opposite
    direction, significant; otherwise inconclusive (also when the paper gives no direction)."""
    if p_adjusted >= alpha or diff == 0 or not paper_diff:
        return "inconclusive"
    return "reproduced" if (diff > 0) == (paper_diff > 0) else "contradicted"


def trials_per_arm(p1: float, p2: float, alpha: float = ALPHA, power: float = 0.8) -> int:
    """Trials per arm for a two-sided two-proportion z-test to detect p1 vs p2 (unpaired: pairing
    only helps), the power statement's formula."""
    from scipy.stats import norm

    if p1 == p2:
        raise ValueError("trials_per_arm: p1 == p2 cannot be detected")
    za, zb = norm.ppf(1 - alpha / 2), norm.ppf(power)
    pbar = (p1 + p2) / 2
    n = (za * math.sqrt(2 * pbar * (1 - pbar)) + zb * math.sqrt(p1 * (1 - p1) + p2 * (1 - p2))) ** 2 / (p1 - p2) ** 2
    return math.ceil(n)


def trial_value(t: dict, metric: str, stage: str | None = None) -> float:
    """A trial's value under ``metric``: its Average Score, success (0/1), or one stage passed (0/1;
    ``stage:K`` metrics, ``stage`` the task's K-th stage name)."""
    if metric == "score":
        return float(t["score"])
    if metric == "success":
        return float(bool(t["success"]))
    return float(bool((t.get("stages") or {}).get(stage)))


def compare_task(a_runs: list[dict], b_runs: list[dict], metric: str, stage: str | None = None) -> dict:
    """One task of a comparison: ``a_runs`` / ``b_runs`` are the per-trial lists (one per training
    seed) of methods A and B on the same eval. Returns means, the difference, its paired bootstrap
    interval, the raw p and what was paired. ``metric``: score (the permutation test), success or
    stage:K (McNemar on the pass / fail pairs; ``stage`` the K-th stage's name)."""
    from egohumanoid.eval.stats import bootstrap_mean

    idx = sorted(set.intersection(*[{t["index"] for t in r} for r in a_runs + b_runs]))
    if not idx:
        raise ValueError("no start was run by both methods")

    def per_start(runs):
        by = [{t["index"]: trial_value(t, metric, stage) for t in r} for r in runs]
        return [float(np.mean([m[i] for m in by])) for i in idx]

    a, b = per_start(a_runs), per_start(b_runs)
    d = [y - x for x, y in zip(a, b)]
    out = {"pairs": len(idx), "seeds": [len(a_runs), len(b_runs)], "a": float(np.mean(a)), "b": float(np.mean(b))}
    out["diff"] = float(np.mean(d))
    out["diff_ci95"] = list(bootstrap_mean(d))
    if metric == "score":
        out["test"] = "paired permutation (sign flips of per-start differences)"
        out["p"] = paired_permutation(a, b)
    else:
        pa, pb = [], []
        for ra, rb in zip(a_runs, b_runs):
            ma, mb = ({t["index"]: trial_value(t, metric, stage) > 0 for t in r} for r in (ra, rb))
            pa += [ma[i] for i in idx]
            pb += [mb[i] for i in idx]
        out["test"] = "McNemar exact (binomial test of discordant pairs)"
        out["p"], out["only_b"], out["only_a"] = mcnemar_exact(pa, pb)
    return out
