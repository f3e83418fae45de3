"""Depth providers: recorded files, floor-plane metric scale for scale-free depth, MoGe gating."""

import math

import cv2
import numpy as np
import pytest

from egohumanoid.align.view import (
    FileDepth,
    MoGeDepth,
    ProviderUnavailable,
    ScaleFreeDepth,
    SimDepth,
    corrupt_depth,
    fit_floor_plane,
    metric_scale_from_floor,
)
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
    pytest.importorskip("moge", reason="optional: the 'moge' package is not installed (MoGe depth is optional)")
    import os

    path = os.environ.get("EGOHUMANOID_MOGE_WEIGHTS")
    if not path or not os.path.exists(path):
        pytest.skip("optional: EGOHUMANOID_MOGE_WEIGHTS does not point at local MoGe weights")
    s = sim_views[0]
    prov = MoGeDepth(s.K, s.human_height_m, s.pitch_down_rad, weights=path)
    d = prov.depth(s.human_rgb, "0")
    ok = (d > 0) & (s.human_depth > 0)
    assert np.median(np.abs(d[ok] / s.human_depth[ok] - 1)) < 0.15


@pytest.mark.parametrize("seed,heights,pitches", [(3, (1.1, 1.3), (10.0, 25.0)), (5, (1.7, 1.9), (35.0, 60.0))])
def test_floor_scale_on_other_scenes_heights_pitches_and_intrinsics(seed, heights, pitches):
    from egohumanoid.align.view.scenes import GroundTruthScene

    with GroundTruthScene(seed, 320, 180, 70.0) as scene:
        for p in scene.view_pairs(2, human_height_range_m=heights, pitch_range_deg=pitches, seed_offset=5):
            f = scene.render(p.T_world_human)
            k = metric_scale_from_floor(f.depth * 0.6, scene.K, float(p.T_world_human[2, 3]), p.pitch_down_rad)
            assert k == pytest.approx(1 / 0.6, rel=0.005)


def test_floor_scale_refuses_a_level_camera_that_sees_no_floor():
    from egohumanoid.align.view.scenes import GroundTruthScene

    with GroundTruthScene(4, 320, 180, 60.0) as scene:
        p = scene.view_pairs(1, pitch_range_deg=(-4.0, -3.0), seed_offset=5)[0]
        f = scene.render(p.T_world_human)
    with pytest.raises(ValueError, match="floor"):
        metric_scale_from_floor(f.depth, scene.K, 1.6, p.pitch_down_rad)


def _plane_points(rng, n, y, x=(-3, 3), z=(1, 6)):
    return np.c_[rng.uniform(*x, n), np.full(n, y), rng.uniform(*z, n)]


def test_fit_floor_plane_refuses_a_table_top_when_the_floor_is_hidden():
    # a level camera (y down): a big table top 0.7 m below, a wall behind it reaching down to 1.6 m,
    # no floor in view: the table would give a scale 1.6 / 0.7 = 2.3x off
    rng = np.random.default_rng(1)
    table = _plane_points(rng, 6000, 0.7, (-1.5, 1.5), (0.8, 2.5))
    wall = np.c_[rng.uniform(-3, 3, 3000), rng.uniform(-1.0, 1.6, 3000), np.full(3000, 4.0)]
    with pytest.raises(ValueError, match="below the fitted floor"):
        fit_floor_plane(np.r_[table, wall], up_cam=np.array([0.0, -1.0, 0.0]))
    # the same with a poorly visible floor (under half the table's support): still refused, not the table
    floor = _plane_points(rng, 1500, 1.6, (-3, 3), (2.6, 3.9))
    with pytest.raises(ValueError, match="below the fitted floor"):
        fit_floor_plane(np.r_[table, wall, floor], up_cam=np.array([0.0, -1.0, 0.0]))
    # once the floor is well supported it is found
    floor = _plane_points(rng, 6000, 1.6, (-3, 3), (2.6, 3.9))
    _, c, _ = fit_floor_plane(np.r_[table, wall, floor], up_cam=np.array([0.0, -1.0, 0.0]))
    assert c == pytest.approx(1.6, abs=1e-3)  # wall bottoms touching the floor bias it by < 1 mm


def test_scale_free_provider_error_names_the_problem():
    K = cam.intrinsics_from_fovy(60, 64, 48)
    prov = ScaleFreeDepth(SimDepth({"a": np.full((48, 64), 3.0, np.float32)}), K, 1.6, math.radians(30))
    with pytest.raises(ValueError, match="floor|horizontal"):
        prov.depth(np.zeros((48, 64, 3), np.uint8), "a")
    with pytest.raises(ValueError, match="at least 50"):
        metric_scale_from_floor(np.zeros((48, 64)), K, 1.6, 0.5)


@pytest.mark.parametrize("seed", [6, 7])
def test_floor_scale_with_a_pitch_prior_off_by_up_to_10_degrees(seed):
    # a tilted hypothesis cutting through the floor used to win with a wrong prior (up to 7 % scale error)
    from egohumanoid.align.view.scenes import GroundTruthScene

    with GroundTruthScene(seed, 320, 180, 60.0) as scene:
        for p in scene.view_pairs(3, human_height_range_m=(1.1, 1.9), pitch_range_deg=(10, 60), seed_offset=11):
            f = scene.render(p.T_world_human)
            for err_deg in (-10, -5, 5, 10):
                k = metric_scale_from_floor(
                    f.depth / 2.0, scene.K, float(p.T_world_human[2, 3]), p.pitch_down_rad + math.radians(err_deg)
                )
                assert k == pytest.approx(2.0, rel=0.003), f"pitch {math.degrees(p.pitch_down_rad):.0f}{err_deg:+d}"


def test_file_depth_float_tiff_is_metres_and_8_bit_is_refused(tmp_path):
    rgb = np.zeros((6, 8, 3), np.uint8)
    d = np.linspace(0.5, 4.0, 48, dtype=np.float32).reshape(6, 8)
    assert cv2.imwrite(str(tmp_path / "a.tiff"), d)
    np.testing.assert_allclose(FileDepth(tmp_path).depth(rgb, "a"), d)
    cv2.imwrite(str(tmp_path / "b.png"), (d * 50).astype(np.uint8))
    with pytest.raises(ValueError, match="uint8 depth cannot hold metric depth"):
        FileDepth(tmp_path).depth(rgb, "b")
