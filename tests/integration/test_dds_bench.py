"""`egohumanoid bench bridge --json` runs the real bridge and reports every figure (short run; no
timing is asserted: the figures are wall-clock on a shared machine)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from egohumanoid.paths import BUILD_DIR, REPO_ROOT

pytestmark = pytest.mark.integration
pytest.importorskip("cyclonedds", reason="cyclonedds-python is built by scripts/setup.sh")


@pytest.mark.skipif(not (BUILD_DIR / "bin" / "ego_dds_bridge").exists(), reason="ego_dds_bridge not built")
def test_bench_bridge_reports_latency_rate_and_baseline(lcm_netns):
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "egohumanoid.cli",
            "bench",
            "bridge",
            "--json",
            "--seconds",
            "1.5",
            "--rate-hz",
            "200",
            "--port",
            "17631",
        ],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    for k in ("p50", "p99", "max"):
        assert out["latency_us"][k] > 0 and out["baseline_lcm_hop_us"][k] > 0
    assert out["commands_sent"] > 100
    assert out["lowcmd_received"] >= 0.9 * out["commands_sent"]  # every command becomes a LowCmd_
    assert out["ratio_p50"] is not None and out["bridge"]["states_bad_crc"] == 0
