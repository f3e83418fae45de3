"""Depth providers: recorded files, floor-plane metric scale for scale-free depth, MoGe gating."""

import math

import cv2
import numpy as np
import pytest

from egohumanoid.align.view import (FileDepth, MoGeDepth, ProviderUnavailable, ScaleFreeDepth, SimDepth,
                                    corrupt_depth, fit_floor_plane, metric_scale_from_floor)
from egohumanoid.align.view import camera as cam
from egohumanoid.align.view.depth import backproject


@pytest.fixture(scope="module")
def sim_views():
    from egohumanoid.align.view.evaluate import render_samples
    return render_samples([0, 1, 2], 2, progress=False)


@pytest.mark.parametrize("factor", [1.7, 0.37])
def test_floor_plane_recovers_metric_scale_of_scale_free_sim_depth(sim_views, factor):
    for s in sim_views:
        k = metric_scale_from_floor(s.human_depth / factor, s.K, s.human_height_m, s.pitch_down_rad)
        assert k == pytest.approx(factor, rel=0.005), f"scene {s.seed}"


def test_floor_scale_tolerates_a_few_degrees_of_pitch_error(sim_views):
    s = sim_views[0]
    k = metric_scale_from_floor(s.human_depth / 2.0, s.K, s.human_height_m, s.pitch_down_rad + math.radians(4))
    assert k == pytest.approx(2.0, rel=0.005)


def test_scale_free_wrapper_rescales_each_frame(sim_views):
    s = sim_views[1]
    inner = SimDepth({"a": s.human_depth * 3.0})
    prov = ScaleFreeDepth(inner, s.K, s.human_height_m, s.pitch_down_rad)
    d = prov.depth(s.human_rgb, "a")
    ok = s.human_depth > 0
    np.testing.assert_allclose(d[ok], s.human_depth[ok], rtol=0.005)
    assert prov.last_scale == pytest.approx(1 / 3.0, rel=0.005)


def test_fit_floor_plane_rejects_a_scene_without_floor():
    # a vertical wall only (normal along the camera's z): no near-horizontal plane exists
    K = cam.intrinsics_from_fovy(60, 64, 48)
    pts = backproject(np.full((48, 64), 3.0), K).reshape(-1, 3)
    with pytest.raises(ValueError, match="floor|horizontal"):
        fit_floor_plane(pts, up_cam=np.array([0.0, -1.0, 0.0]))


def test_fit_floor_plane_picks_the_floor_below_a_table():
    # points on a floor 1.6 m below and a table top 0.8 m below a level camera (y down)
    rng = np.random.default_rng(0)
    floor = np.c_[rng.uniform(-3, 3, 4000), np.full(4000, 1.6), rng.uniform(1, 6, 4000)]
    table = np.c_[rng.uniform(-0.5, 0.5, 3000), np.full(3000, 0.8), rng.uniform(1.5, 2.5, 3000)]
    n, c, support = fit_floor_plane(np.r_[floor, table], up_cam=np.array([0.0, -1.0, 0.0]))
    assert c == pytest.approx(1.6, abs=1e-6)
    np.testing.assert_allclose(n, [0, -1, 0], atol=1e-6)


def test_corrupt_depth():
    d = np.full((100, 100), 2.0, np.float32)
    d[:5] = 0
    assert np.allclose(corrupt_depth(d, scale=1.03)[5:], 2.06)
    holed = corrupt_depth(d, holes=0.1, seed=1)
    assert 0.1 <= (holed == 0).mean() - 0.05 <= 0.2
    noisy = corrupt_depth(d, noise_rel=0.02, seed=2)
    assert np.std(noisy[5:] / 2.0) == pytest.approx(0.02, rel=0.1)
    assert (noisy[:5] == 0).all()


def test_file_depth_reads_npy_metres_and_png_millimetres(tmp_path):
    rgb = np.zeros((6, 8, 3), np.uint8)
    d = np.linspace(0.5, 4.0, 48, dtype=np.float32).reshape(6, 8)
    np.save(tmp_path / "000001.npy", d)
    cv2.imwrite(str(tmp_path / "000002.png"), np.round(d * 1000).astype(np.uint16))
    prov = FileDepth(tmp_path)
    np.testing.assert_allclose(prov.depth(rgb, "000001"), d)
    np.testing.assert_allclose(prov.depth(rgb, "000002"), d, atol=6e-4)
    # a different resolution is resized (nearest) to the image
    big = np.zeros((12, 16, 3), np.uint8)
    assert prov.depth(big, "000001").shape == (12, 16)
    with pytest.raises(FileNotFoundError, match="no depth file for frame '000009'"):
        prov.depth(rgb, "000009")
    with pytest.raises(FileNotFoundError):
        FileDepth(tmp_path / "nope")


def test_moge_without_package_or_weights_is_unavailable_with_a_reason(monkeypatch, tmp_path):
    monkeypatch.delenv("EGOHUMANOID_MOGE_WEIGHTS", raising=False)
    K = cam.intrinsics_from_fovy(60, 640, 360)
    with pytest.raises(ProviderUnavailable, match="moge|MoGe"):
        MoGeDepth(K, 1.6, math.radians(30), weights=str(tmp_path / "missing.pt"))


def test_moge_real_path_when_installed(sim_views):
    pytest.importorskip("moge", reason="the 'moge' package is not installed (MoGe depth is optional)")
    import os
    path = os.environ.get("EGOHUMANOID_MOGE_WEIGHTS")
    if not path or not os.path.exists(path):
        pytest.skip("EGOHUMANOID_MOGE_WEIGHTS does not point at local MoGe weights")
    s = sim_views[0]
    prov = MoGeDepth(s.K, s.human_height_m, s.pitch_down_rad, weights=path)
    d = prov.depth(s.human_rgb, "0")
    ok = (d > 0) & (s.human_depth > 0)
    assert np.median(np.abs(d[ok] / s.human_depth[ok] - 1)) < 0.15
