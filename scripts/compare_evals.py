#!/usr/bin/env python3
"""Paired comparison of two evaluations of the same starts (method A, then method B): Average Score
(mean of the per-start differences B - A with its paired bootstrap 95 % interval, paired permutation
p) and success (exact McNemar p on the discordant starts), with the analysis the experiment harness
uses (python/egohumanoid/experiment/analysis.py, docs/results/ANALYSIS.md).

    scripts/compare_evals.py A/results.json[:LABEL] B/results.json[:LABEL] [--json]

LABEL picks a policy of a multi-policy eval (default: its only one). Both evals must be of the same
task, scene family and starts (the same eval seed), or the comparison is refused.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _policy(arg: str) -> tuple[dict, dict]:
    path, _, label = arg.rpartition(":") if not Path(arg).exists() else (arg, "", "")
    res = json.loads(Path(path).read_text())
    pols = res["policies"]
    if label:
        pols = [p for p in pols if p["label"] == label]
        if not pols:
            raise ValueError(f"{path}: no policy '{label}' (has {', '.join(p['label'] for p in res['policies'])})")
    if len(pols) != 1:
        raise ValueError(f"{path}: {len(pols)} policies; name one as {path}:LABEL")
    return res, pols[0]


def compare(a_arg: str, b_arg: str) -> dict:
    from egohumanoid.experiment.analysis import compare_task

    (ra, pa), (rb, pb) = _policy(a_arg), _policy(b_arg)
    for k in ("task", "scene", "seed"):
        if ra[k] != rb[k]:
            raise ValueError(f"not the same eval: {k} {ra[k]} vs {rb[k]} (a paired comparison needs the same starts)")
    sa = {(t["index"], t["trial_seed"]) for t in pa["per_trial"]}
    sb = {(t["index"], t["trial_seed"]) for t in pb["per_trial"]}
    if sa != sb:
        raise ValueError(f"the evals ran different starts ({len(sa ^ sb)} differ)")
    errored = [p["label"] for p in (pa, pb) if any(t.get("error") for t in p["per_trial"])]
    if errored:
        raise ValueError(f"errored trials in {', '.join(errored)}: run that eval again (it resumes them) first")
    out = {"task": ra["task"], "scene": ra["scene"], "seed": ra["seed"], "a": pa["label"], "b": pb["label"]}
    for metric in ("score", "success"):
        out[metric] = compare_task([pa["per_trial"]], [pb["per_trial"]], metric)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("a", help="method A's results.json[:LABEL] (the baseline)")
    p.add_argument("b", help="method B's results.json[:LABEL]")
    p.add_argument("--json", action="store_true", help="one JSON object")
    args = p.parse_args(argv)
    try:
        c = compare(args.a, args.b)
    except (OSError, ValueError, KeyError) as e:
        print(f"compare_evals: {e}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(c, indent=1))
        return 0
    s, k = c["score"], c["success"]
    print(
        f"{c['task']} {c['scene']} seed {c['seed']}, {s['pairs']} paired starts: Average Score {c['a']} {s['a']:.3f} "
        f"-> {c['b']} {s['b']:.3f}, difference {s['diff']:+.3f} [{s['diff_ci95'][0]:+.3f}, {s['diff_ci95'][1]:+.3f}] "
        f"(permutation p = {s['p']:.3g}); success {k['a']:.2f} -> {k['b']:.2f}, {k['only_b']} starts only "
        f"{c['b']} passed, {k['only_a']} only {c['a']} (McNemar p = {k['p']:.3g})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
