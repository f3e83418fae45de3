"""scripts/compare_evals.py: the paired comparison of two evals of the same starts (the numbers the
results files report for co-training vs robot-only), and its refusals."""

from __future__ import annotations

import json
import subprocess
import sys

from egohumanoid.paths import REPO_ROOT

SCRIPT = REPO_ROOT / "scripts" / "compare_evals.py"


def _results(path, label, scores, seed=7):
    trials = [
        {"index": i, "trial_seed": 100 + i, "score": s, "success": s == 1.0, "stages": {}, "error": None}
        for i, s in enumerate(scores)
    ]
    path.write_text(
        json.dumps(
            {
                "task": "pillow_placement",
                "scene": "lab",
                "seed": seed,
                "policies": [{"label": label, "per_trial": trials}],
            }
        )
    )
    return path


def _run(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True, timeout=120)


def test_paired_difference_and_mcnemar(tmp_path):
    a = _results(tmp_path / "a.json", "ro", [0.5, 0.5, 1.0, 0.5, 1.0, 0.5])
    b = _results(tmp_path / "b.json", "co", [1.0, 1.0, 1.0, 0.5, 0.5, 1.0])
    r = _run(a, b, "--json")
    assert r.returncode == 0, r.stderr
    c = json.loads(r.stdout)
    s, k = c["score"], c["success"]
    assert s["pairs"] == 6 and abs(s["a"] - 4 / 6) < 1e-12 and abs(s["b"] - 5 / 6) < 1e-12
    assert abs(s["diff"] - 1 / 6) < 1e-12 and s["diff_ci95"][0] <= s["diff"] <= s["diff_ci95"][1]
    assert (k["only_b"], k["only_a"]) == (3, 1) and 0 < k["p"] <= 1 and 0 < s["p"] <= 1
    assert "3 starts only co passed, 1 only ro" in _run(a, b).stdout


def test_other_starts_or_errored_trials_are_refused(tmp_path):
    a = _results(tmp_path / "a.json", "ro", [0.5, 1.0])
    other = _results(tmp_path / "o.json", "co", [0.5, 1.0], seed=8)
    r = _run(a, other)
    assert r.returncode == 2 and "not the same eval: seed 7 vs 8" in r.stderr
    short = _results(tmp_path / "s.json", "co", [0.5])
    assert "ran different starts" in _run(a, short).stderr
    bad = json.loads(a.read_text())
    bad["policies"][0]["per_trial"][1]["error"] = "TimeoutError"
    (tmp_path / "e.json").write_text(json.dumps(bad))
    assert "errored trials in ro" in _run(a, tmp_path / "e.json").stderr
    assert "no policy 'zz'" in _run(f"{a}:zz", a).stderr
