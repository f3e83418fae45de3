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
from egohumanoid.formats.synthetic import Segment, SyntheticConfig, generate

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
    assert rc == 1  # some failed, the rest went on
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
    import ray  # noqa: F401  (requirements.txt installs it; a missing ray is a set-up failure)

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


def test_align_plot_draws_the_episode(inputs, tmp_path, monkeypatch):
    """What is plotted, read back from the figure the CLI saves: every curve's data is the episode's
    (wrist positions, wrist deltas, locomotion bins, grippers, cumulative height) on its time axis,
    and the PNG written is that figure (its size and non-blank pixels)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.image
    from matplotlib.figure import Figure

    from egohumanoid import spec

    saved = []
    real_savefig = Figure.savefig

    def savefig(fig, *a, **kw):
        saved.append(fig)
        return real_savefig(fig, *a, **kw)

    monkeypatch.setattr(Figure, "savefig", savefig)
    out = tmp_path / "o"
    cli_main(["align", "actions", str(inputs / "ep1.hdf5"), "--out", str(out), "--jobs", "1"])
    png = tmp_path / "ep1.png"
    assert cli_main(["align", "plot", str(out / "ep1.npz"), "--out", str(png)]) == 0
    assert len(saved) == 1
    ep = AlignedEpisode.load(out / "ep1.npz")
    t = ep.timestamps_s - ep.timestamps_s[0]
    ax = saved[0].axes
    assert len(ax) == 6

    def curves(a):
        return {ln.get_label(): (np.asarray(ln.get_xdata()), np.asarray(ln.get_ydata())) for ln in a.get_lines()}

    wrist = curves(ax[0])
    for k, side in enumerate(("left", "right")):
        for j, name in enumerate("xyz"):
            x, y = wrist[f"{side} {name}"]
            np.testing.assert_allclose(x, t)
            np.testing.assert_allclose(y, ep.wrist_poses[:, k, j, 3])
    deltas = curves(ax[1])
    np.testing.assert_allclose(deltas["L dx"][1], ep.actions[:, spec.LEFT_WRIST.start])
    np.testing.assert_allclose(deltas["R dz"][1], ep.actions[:, spec.RIGHT_WRIST.start + 2])
    bins = curves(ax[3])
    for j, name in enumerate(("vx", "vy", "yaw")):
        x, y = bins[name]
        np.testing.assert_allclose(x, t)
        np.testing.assert_allclose(y - 0.06 * (j - 1), ep.actions[:, spec.LOCOMOTION.start + j], atol=1e-6)
    assert set(np.unique(ep.actions[:, spec.LOCOMOTION.start])) >= {0.0, 1.0}  # the script walks forward
    grip = curves(ax[4])
    np.testing.assert_allclose(grip["left closed"][1], ep.actions[:, spec.GRIPPER.start], atol=1e-6)
    assert ep.actions[:, spec.GRIPPER.start].max() == 1.0  # the script grasps with the left hand
    height = curves(ax[5])["cumulative delta height [m]"]
    np.testing.assert_allclose(height[1], np.cumsum(ep.actions[:, spec.DELTA_HEIGHT]))
    assert f"{len(ep)} steps" in saved[0].get_suptitle()

    img = matplotlib.image.imread(png)
    w, h = saved[0].get_size_inches() * 90
    assert img.shape[:2] == (round(h), round(w))
    rgb = img[..., :3]
    assert (rgb.min(axis=2) < 0.5).mean() > 0.01  # drawn lines and text, not a blank canvas


@pytest.mark.slow
def test_bench_align_json(tmp_path):
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "egohumanoid.cli",
            "bench",
            "align",
            "--json",
            "--minutes",
            "1",
            "--repeats",
            "1",
            "--baseline-frames",
            "300",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    lines = [x for x in r.stdout.splitlines() if x.strip()]
    assert len(lines) == 1
    res = json.loads(lines[0])
    assert res["benchmark"] == "align" and res["recording_frames"] == 6000
    assert res["frames_per_s"] > res["baseline"]["frames_per_s"] > 0
    assert np.isfinite(res["speedup_vs_baseline"]) and "meets_target" in res
