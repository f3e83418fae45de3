"""Forward warp: exact landing on a shifted plane, z-buffer order, hole masks, invalid depth, cracks;
every test runs on both z-buffer backends (the C++ splat and its numpy reference), which must agree
bit for bit."""

import numpy as np
import pytest

from egohumanoid.align.view import reproject
from egohumanoid.align.view.warp import auto_decimate, auto_supersample
from egohumanoid.native import view as native_view

H, W = 60, 80
K = np.array([[100.0, 0.0, 39.5], [0.0, 100.0, 29.5], [0.0, 0.0, 1.0]])


def _T(t):
    T = np.eye(4)
    T[:3, 3] = t
    return T


def _texture(seed=0):
    return np.random.default_rng(seed).integers(0, 256, (H, W, 3), dtype=np.uint8)


@pytest.fixture(autouse=True, params=["native", "numpy"])
def backend(request, monkeypatch):
    if request.param == "native" and not native_view.available():
        pytest.skip("the C++ library is not built (make build): the native splat is not tested")
    monkeypatch.setenv("EGOHUMANOID_WARP", request.param)
    return request.param


def test_a_bad_backend_is_refused(monkeypatch):
    rgb = _texture()
    with pytest.raises(ValueError, match="warp backend must be one of"):
        reproject(rgb, np.full((H, W), 3.0), K, np.eye(4), K, (H, W), backend="cuda")
    monkeypatch.setenv("EGOHUMANOID_WARP", "fast")
    with pytest.raises(ValueError, match="EGOHUMANOID_WARP"):
        reproject(rgb, np.full((H, W), 3.0), K, np.eye(4), K, (H, W))


def test_identity_is_exact():
    rgb = _texture()
    out, valid = reproject(rgb, np.full((H, W), 3.0), K, np.eye(4), K, (H, W), supersample=1)
    assert valid.all()
    np.testing.assert_array_equal(out, rgb)


@pytest.mark.parametrize("t,du,dv", [((0.06, 0.10, 0.0), 3, 5), ((-0.04, 0.0, 0.0), -2, 0), ((0.0, -0.14, 0.0), 0, -7)])
def test_fronto_parallel_plane_lands_where_geometry_says(t, du, dv):
    # A plane at Z = 2 m; translating its points by t moves them by f * t / Z pixels exactly.
    rgb = _texture(1)
    depth = np.full((H, W), 2.0, np.float32)
    out, valid = reproject(rgb, depth, K, _T(t), K, (H, W), supersample=1, fill_cracks=False)
    expected_valid = np.zeros((H, W), bool)
    expected = np.zeros_like(rgb)
    ys, xs = np.mgrid[0:H, 0:W]
    src_y, src_x = ys - dv, xs - du
    inside = (src_y >= 0) & (src_y < H) & (src_x >= 0) & (src_x < W)
    expected_valid[inside] = True
    expected[inside] = rgb[src_y[inside], src_x[inside]]
    np.testing.assert_array_equal(valid, expected_valid)
    np.testing.assert_array_equal(out, expected)
    # with automatic supersampling the footprint is the same, to the pixel
    _, valid_ss = reproject(rgb, depth, K, _T(t), K, (H, W), fill_cracks=False)
    assert auto_supersample(K, K) == 2
    np.testing.assert_array_equal(valid_ss, expected_valid)


def test_plane_lands_exactly_in_a_coarser_output_camera():
    # K_dst = K scaled by 1/2: source pixel centres (2i + 0.5) map to output pixel i; shift 4 src px = 2 dst px.
    from egohumanoid.align.view.camera import scale_intrinsics

    rgb = np.zeros((H, W, 3), np.uint8)
    rgb[20:24, 40:44] = 255  # a 4x4 white block = one 2x2 output block
    depth = np.full((H, W), 2.0, np.float32)
    K2 = scale_intrinsics(K, (H, W), (H // 2, W // 2))
    out, valid = reproject(
        rgb, depth, K, _T((0.08, 0.0, 0.0)), K2, (H // 2, W // 2), prefilter=False, decimate=False, fill_cracks=False
    )
    white = np.argwhere(out.min(axis=2) == 255)
    assert white.min(axis=0).tolist() == [10, 22] and white.max(axis=0).tolist() == [11, 23]


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_zbuffer_nearest_plane_wins_and_disocclusion_is_a_hole(sign):
    # Background plane at 4 m (red), a foreground strip at 2 m (blue) over source columns 30..49.
    rgb = np.zeros((H, W, 3), np.uint8)
    rgb[..., 0] = 200
    depth = np.full((H, W), 4.0, np.float32)
    rgb[:, 30:50] = (0, 0, 220)
    depth[:, 30:50] = 2.0
    # tx = +-0.12 m: foreground moves 6 px, background 3 px.
    out, valid = reproject(rgb, depth, K, _T((sign * 0.12, 0.0, 0.0)), K, (H, W), supersample=1, fill_cracks=False)
    fg = np.zeros(W, bool)
    fg[30 + int(sign * 6) : 50 + int(sign * 6)] = True
    bg = np.zeros(W, bool)
    for c in list(range(0, 30)) + list(range(50, W)):
        d = c + int(sign * 3)
        if 0 <= d < W:
            bg[d] = True
    blue = (out[..., 2] == 220).all(axis=0)
    red = (out[..., 0] == 200).all(axis=0)
    np.testing.assert_array_equal(blue, fg)  # foreground wins wherever it lands
    np.testing.assert_array_equal(red, bg & ~fg)  # background only where not occluded
    np.testing.assert_array_equal(valid.all(axis=0), fg | bg)
    hole_cols = np.flatnonzero(~(fg | bg))
    # the disocclusion hole is the 3 px the foreground moved past the background, next to the strip
    expected = list(range(33, 36)) + list(range(0, 3)) if sign > 0 else list(range(44, 47)) + list(range(77, 80))
    assert sorted(hole_cols.tolist()) == sorted(expected)


def test_invalid_depth_is_masked():
    rgb = _texture(2)
    depth = np.full((H, W), 2.0, np.float32)
    depth[0:10, 0:10] = 0.0
    depth[10:20, 0:10] = np.nan
    depth[20:30, 0:10] = np.inf
    depth[30:40, 0:10] = -1.0
    with np.errstate(all="raise"):
        out, valid = reproject(rgb, depth, K, np.eye(4), K, (H, W), supersample=1, fill_cracks=False)
    assert not valid[0:40, 0:10].any()
    assert (out[0:40, 0:10] == 0).all()
    assert valid[40:, :].all() and valid[:, 10:].all()


def test_points_behind_the_destination_camera_are_dropped():
    rgb = _texture(3)
    depth = np.full((H, W), 1.0, np.float32)
    _, valid = reproject(rgb, depth, K, _T((0.0, 0.0, -1.5)), K, (H, W))
    assert not valid.any()


def _slanted_plane_depth():
    # plane n . X = d with normal tilted towards the camera's y axis (a floor-like surface)
    n = np.array([0.0, -0.5, -1.0])
    n /= np.linalg.norm(n)
    d = -2.0
    u, v = np.meshgrid(np.arange(W), np.arange(H))
    rays = np.linalg.solve(K, np.stack([u.ravel(), v.ravel(), np.ones(u.size)]))
    return (d / (n @ rays)).reshape(H, W).astype(np.float32)


def test_no_cracks_when_the_camera_moves_closer():
    # Moving 0.6 m towards a slanted plane magnifies it ~1.4x: one sample per pixel leaves cracks,
    # supersampling ("auto") must leave none inside the image.
    rgb = _texture(4)
    depth = _slanted_plane_depth()
    T = _T((0.0, 0.0, -0.6))
    _, valid_1 = reproject(rgb, depth, K, T, K, (H, W), supersample=1, fill_cracks=False)
    assert (~valid_1).sum() > 100  # the test can fail: plain point splatting cracks here
    _, valid = reproject(rgb, depth, K, T, K, (H, W))
    assert valid.all()


def test_decimation_matches_area_resampling_and_keeps_the_footprint():
    import cv2

    from egohumanoid.align.view.camera import scale_intrinsics

    u, v = np.meshgrid(np.arange(W), np.arange(H))
    smooth = np.stack(
        [128 + 100 * np.sin(u / 12.0), 128 + 100 * np.cos(v / 10.0), 128 + 80 * np.sin((u + v) / 15.0)], axis=-1
    ).astype(np.uint8)
    depth = np.full((H, W), 2.0, np.float32)
    K3 = scale_intrinsics(K, (H, W), (H // 4, W // 4))
    assert auto_decimate(K, K3) == (2, 2)
    a, va = reproject(smooth, depth, K, np.eye(4), K3, (H // 4, W // 4), decimate=True)
    b, vb = reproject(smooth, depth, K, np.eye(4), K3, (H // 4, W // 4), decimate=False)
    area = cv2.resize(smooth, (W // 4, H // 4), interpolation=cv2.INTER_AREA)
    assert va.all() and vb.all()
    assert np.abs(a.astype(int) - area).mean() < 4
    assert np.abs(b.astype(int) - area).mean() < 4


def test_ties_on_one_surface_go_to_the_most_central_sample():
    # 4 source pixels per output pixel at equal depth: without a tie-break the darkest would win.
    from egohumanoid.align.view.camera import scale_intrinsics

    rgb = np.zeros((H, W, 3), np.uint8)
    rgb[0::2, 0::2] = 10  # darkest sample sits at each block's top-left
    rgb[1::2, 1::2] = 250
    rgb[0::2, 1::2] = rgb[1::2, 0::2] = 120
    K2 = scale_intrinsics(K, (H, W), (H // 2, W // 2))
    # Shift by +0.25 source px: the top-left sample of each 2x2 block is then 0.25 px from the
    # output pixel centre in x and y, the others 0.75 px in x or y; the most central one must win,
    # and in the mirrored case the brightest, which no colour-ordered tie-break could do.
    for t, colour in (((0.005, 0.005, 0.0), 10), ((-0.005, -0.005, 0.0), 250)):
        out, valid = reproject(
            rgb,
            np.full((H, W), 2.0, np.float32),
            K,
            _T(t),
            K2,
            (H // 2, W // 2),
            prefilter=False,
            decimate=False,
            fill_cracks=False,
        )
        assert valid[2:-2, 2:-2].all()
        assert (out[2:-2, 2:-2] == colour).all()


def test_bad_inputs_raise_clear_errors():
    rgb = _texture()
    depth = np.full((H, W), 2.0)
    with pytest.raises(ValueError, match="uint8"):
        reproject(rgb.astype(np.float32), depth, K, np.eye(4), K, (H, W))
    with pytest.raises(ValueError, match="depth shape"):
        reproject(rgb, depth[:10], K, np.eye(4), K, (H, W))
    with pytest.raises(ValueError, match="rotation"):
        reproject(rgb, depth, K, np.diag([2.0, 1, 1, 1]), K, (H, W))
    with pytest.raises(ValueError, match="out_hw"):
        reproject(rgb, depth, K, np.eye(4), K, (0, W))


def test_cached_rays_give_the_uncached_result_for_every_camera_and_move():
    # A moving head camera reuses the per-(size, K) rays with a new transform every frame; a cache
    # keyed on the size alone (or holding a stale rotation) would warp with the wrong camera.
    from egohumanoid.align.view import warp

    rgb, depth = _texture(3), np.random.default_rng(4).uniform(1.5, 3.0, (H, W)).astype(np.float32)
    K2 = K.copy()
    K2[0, 0] = K2[1, 1] = 80.0
    moves = []
    for k, (Ks, a) in enumerate([(K, 0.0), (K, 0.05), (K2, 0.05), (K, -0.03), (K2, 0.1)]):
        T = _T((0.02 * k, 0.05, 0.0))
        T[:3, :3] = [[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]]
        moves.append((Ks, T))
    warm = [reproject(rgb, depth, Ks, T, K, (H, W)) for Ks, T in moves]
    for (Ks, T), (img, valid) in zip(moves, warm):
        warp._SOURCES.clear()
        warp._CACHE.clear()
        img0, valid0 = reproject(rgb, depth, Ks, T, K, (H, W))
        np.testing.assert_array_equal(valid, valid0)
        np.testing.assert_array_equal(img, img0)
    assert warp._source(H, W, K) is not warp._source(H, W, K2)


def test_threads_warping_on_one_source_grid_get_their_own_results():
    # Calls on one grid share its work buffers; a call that finds them in use takes its own.
    from concurrent.futures import ThreadPoolExecutor

    rgb, depth = _texture(5), np.random.default_rng(6).uniform(1.5, 3.0, (H, W)).astype(np.float32)
    moves = [_T((0.01 * k, -0.02 * k, 0.0)) for k in range(24)]
    alone = [reproject(rgb, depth, K, T, K, (H, W)) for T in moves]
    with ThreadPoolExecutor(4) as ex:
        together = list(ex.map(lambda T: reproject(rgb, depth, K, T, K, (H, W)), moves))
    for (a, va), (b, vb) in zip(alone, together):
        np.testing.assert_array_equal(va, vb)
        np.testing.assert_array_equal(a, b)
