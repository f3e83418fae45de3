"""``egohumanoid align actions`` (parallel, bad files reported by name), ``align plot`` and
``bench align --json``."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from egohumanoid.align import AlignedEpisode
from egohumanoid.cli import main as cli_main
from egohumanoid.data.synthetic import Segment, SyntheticConfig, generate

SCRIPT = (Segment(1.0), Segment(3.0, vx=0.35), Segment(2.0, yaw=0.6), Segment(1.5, grasp=(1.0, 0.0)), Segment(1.0))


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli_in")
    for s in (1, 2):
        generate(d / f"ep{s}.hdf5", SyntheticConfig(seed=s, script=SCRIPT))
    (d / "broken.hdf5").write_bytes(b"not hdf5 at all")
    return d


def test_align_actions_cli_runs_in_parallel_and_reports_bad_files(inputs, tmp_path, capsys):
    out = tmp_path / "out"
    rc = cli_main(["align", "actions", str(inputs), "--out", str(out), "--jobs", "2"])
    text = capsys.readouterr().out
    assert rc == 1                                          # some failed, the rest went on
    assert (out / "ep1.npz").exists() and (out / "ep2.npz").exists()
    assert "FAILED" in text and "broken.hdf5" in text and "not a readable HDF5 file" in text
    assert "2 episodes aligned, 1 failed" in text and "yaw  bins" in text
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary["episodes"]) == 2 and summary["failures"][0]["path"].endswith("broken.hdf5")
    ep = AlignedEpisode.load(out / "ep1.npz")
    assert ep.actions.shape[1] == 18 and summary["episodes"][0]["steps"] == len(ep)
    assert summary["episodes"][0]["bins"]["yaw"]["1"] > 20


@pytest.mark.slow
def test_align_actions_on_ray_gives_the_local_results(inputs, tmp_path, capsys):
    """--executor ray runs the same per-episode work as Ray tasks on a local Ray instance: the same
    episodes, bit for bit, and the same failure, by name and reason."""
    pytest.importorskip("ray", reason="ray is not installed (requirements.txt installs it)")
    local, remote = tmp_path / "local", tmp_path / "ray"
    assert cli_main(["align", "actions", str(inputs), "--out", str(local), "--jobs", "1"]) == 1
    capsys.readouterr()
    assert cli_main(["align", "actions", str(inputs), "--out", str(remote), "--jobs", "2", "--executor", "ray"]) == 1
    text = capsys.readouterr().out
    assert "2 episodes aligned, 1 failed" in text and "not a readable HDF5 file" in text
    for name in ("ep1.npz", "ep2.npz"):
        a, b = AlignedEpisode.load(local / name), AlignedEpisode.load(remote / name)
        assert np.array_equal(a.actions, b.actions) and np.array_equal(a.flags, b.flags)
    fl = [json.loads((d / "summary.json").read_text())["failures"] for d in (local, remote)]
    assert fl[0] == fl[1]


def test_unknown_executor_is_refused_with_the_choices():
    from egohumanoid.executors import make_executor
    with pytest.raises(ValueError, match="local, ray, or ray:ADDRESS"):
        make_executor("dask", 2)


def test_align_plot_writes_a_png(inputs, tmp_path):
    out = tmp_path / "o"
    cli_main(["align", "actions", str(inputs / "ep1.hdf5"), "--out", str(out), "--jobs", "1"])
    png = tmp_path / "ep1.png"
    assert cli_main(["align", "plot", str(out / "ep1.npz"), "--out", str(png)]) == 0
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


@pytest.mark.slow
def test_bench_align_json(tmp_path):
    r = subprocess.run([sys.executable, "-m", "egohumanoid.cli", "bench", "align", "--json", "--minutes", "1",
                        "--repeats", "1", "--baseline-frames", "300"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = [x for x in r.stdout.splitlines() if x.strip()]
    assert len(lines) == 1
    res = json.loads(lines[0])
    assert res["benchmark"] == "align" and res["recording_frames"] == 6000
    assert res["frames_per_s"] > res["baseline"]["frames_per_s"] > 0
    assert np.isfinite(res["speedup_vs_baseline"]) and "meets_target" in res
