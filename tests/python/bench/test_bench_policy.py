"""``egohumanoid bench policy --json`` runs and reports every part, the CPU time and the target verdicts
(the figures themselves are the benchmark's business, not a test's)."""

from __future__ import annotations

import json
import subprocess
import sys


def test_bench_policy_reports_parts_cpu_and_baseline():
    r = subprocess.run(
        [sys.executable, "-m", "egohumanoid.cli", "bench", "policy", "--json", "--iterations", "2", "--threads", "1"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    rep = json.loads(r.stdout.strip().splitlines()[-1])
    one = rep["per_chunk_ms"]["threads_1"]
    for part in ("preprocess", "vision_text", "flow", "discrete", "postprocess", "total", "cpu"):
        assert one[part]["p50"] > 0, part
    assert one["image_size"] == 96 and one["parameters"] > 100_000
    assert rep["baseline_224px_ms"]["threads_1"]["p50"] > 0
    assert rep["meets_target_p50"] == (rep["best_p50_ms"] <= rep["target_ms"])
    assert rep["cpu_meets_target_p50"] == (rep["best_cpu_p50_ms"] <= rep["target_ms"])
