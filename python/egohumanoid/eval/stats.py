"""Rates with Wilson score intervals, and the per-policy aggregate of trial records."""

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


def aggregate(records: list[dict], stages: list[tuple[str, str]]) -> dict:
    """One policy's trials (JSONL records) -> success rate, Average Score and per-stage consecutive
    rates, each with its Wilson 95 % interval. The Average Score's interval treats the n x K stage
    outcomes as Bernoulli trials (k = stages passed): stages of one trial are correlated, so it is
    narrower than a trial-level interval would be; the success rate's interval is exact Wilson."""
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
        "average_score": {"value": avg["rate"], "ci95": avg["ci95"], "stage_passes": total, "stage_trials": avg["n"]},
        "stages": [{"name": s, "kind": kind, **rate(per_stage[j], n)} for j, (s, kind) in enumerate(stages)],
        "ended": ended,
        "errors": sum(1 for r in records if r.get("error")),
    }
