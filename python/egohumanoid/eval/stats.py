"""Rates with Wilson score intervals, the Average Score with a trial bootstrap interval, and the
per-policy aggregate of trial records."""

from __future__ import annotations

import math

#: Two-sided 95 % normal quantile.
Z95 = 1.959963984540054


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k/n (``(0, 1)`` for n = 0)."""
    if n < 0 or k < 0 or k > n:
        raise ValueError(f"wilson: need 0 <= k <= n, got k={k} n={n}")
    if n == 0:
        return 0.0, 1.0
    p = k / n
    z2 = z * z
    den = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / den
    half = z / den * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    # it contains k/n exactly (at k = 0 or n the bound equals p in exact arithmetic; rounding can cross it)
    return min(p, max(0.0, centre - half)), max(p, min(1.0, centre + half))


def rate(k: int, n: int) -> dict:
    lo, hi = wilson(k, n)
    return {"rate": k / n if n else 0.0, "k": int(k), "n": int(n), "ci95": [lo, hi]}


#: Bootstrap resamples of the Average Score's interval, and the seed that makes it reproducible.
BOOTSTRAP_N, BOOTSTRAP_SEED = 10_000, 0


def bootstrap_mean(values: list[float], n_boot: int = BOOTSTRAP_N, seed: int = BOOTSTRAP_SEED) -> tuple[float, float]:
    """Percentile 95 % interval of the mean of ``values`` over trials resampled with replacement (the
    same numbers for the same values: a fixed seed); ``(0, 1)`` for no values."""
    import numpy as np

    v = np.asarray(values, dtype=float)
    if len(v) == 0:
        return 0.0, 1.0
    idx = np.random.default_rng(seed).integers(0, len(v), (n_boot, len(v)))
    means = v[idx].mean(axis=1)
    return float(np.quantile(means, 0.025)), float(np.quantile(means, 0.975))


def aggregate(records: list[dict], stages: list[tuple[str, str]]) -> dict:
    """One policy's trials (JSONL records) -> success rate, Average Score and per-stage consecutive
    rates. Success and stage rates carry Wilson 95 % intervals; the Average Score (the mean over trials
    of the share of stages passed) a trial bootstrap interval (``ci95``: trials resampled, so the
    stages of one trial stay together), and beside it ``ci95_stage_wilson``, the older interval that
    treats the n x K stage outcomes as independent Bernoulli trials (narrower: they are correlated)."""
    n = len(records)
    names = [s for s, _ in stages]
    passed = [[bool(r["stages"].get(s, False)) for s in names] for r in records]
    per_stage = [sum(p[j] for p in passed) for j in range(len(names))]
    succ = sum(all(p) for p in passed)
    total = sum(per_stage)
    avg = rate(total, n * len(names))
    ended: dict[str, int] = {}
    for r in records:
        ended[r.get("ended") or "unknown"] = ended.get(r.get("ended") or "unknown", 0) + 1
    return {
        "trials": n,
        "success": rate(succ, n),
        "average_score": {
            "value": avg["rate"],
            "ci95": list(bootstrap_mean([sum(p) / len(names) for p in passed])) if names else [0.0, 1.0],
            "ci95_stage_wilson": avg["ci95"],
            "stage_passes": total,
            "stage_trials": avg["n"],
        },
        "stages": [{"name": s, "kind": kind, **rate(per_stage[j], n)} for j, (s, kind) in enumerate(stages)],
        "ended": ended,
        "errors": sum(1 for r in records if r.get("error")),
    }
