"""reproject() against an independent brute-force reference on random scenes.

The reference back-projects every source pixel in float64 (``K_src^-1 [u v 1] * z``), moves it
with ``T_src_to_dst``, projects it with ``K_dst`` to the nearest pixel (``floor(u + 0.5)``) and
keeps the smallest destination z per pixel (``np.minimum.at``). Points within 2e-4 px of a
rounding boundary are marked "don't care" together with their neighbour pixels (float32 vs
float64 may round them either way). With supersampling, prefilter, decimation and crack filling
off, reproject must agree with it exactly: same valid mask, same depth (to the z-buffer's 3e-5),
and each pixel's colour is one of the nearest surface's samples.
"""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from egohumanoid.align.view import reproject
from egohumanoid.align.view.camera import scale_intrinsics

EXACT = dict(supersample=1, prefilter=False, decimate=False, fill_cracks=False)


def reference(rgb, depth, K_src, T, K_dst, out_hw, near_m=0.05, eps=2e-4):
    H, W = depth.shape
    oh, ow = out_hw
    v, u = np.mgrid[0:H, 0:W]
    z = np.asarray(depth, np.float64).ravel()
    ok = np.isfinite(z) & (z > 0)
    rays = np.linalg.solve(K_src, np.stack([u.ravel(), v.ravel(), np.ones(H * W)]))
    Y = T[:3, :3] @ (rays * np.where(ok, z, 1.0)) + T[:3, 3:4]
    p = K_dst @ Y
    with np.errstate(all="ignore"):
        uu, vv = p[0] / p[2], p[1] / p[2]
    zd = Y[2]
    ok &= (zd > near_m) & np.isfinite(uu) & np.isfinite(vv) & (np.abs(uu) < 1e7) & (np.abs(vv) < 1e7)
    ui, vi = np.floor(uu + 0.5), np.floor(vv + 0.5)
    inside = ok & (ui >= 0) & (ui < ow) & (vi >= 0) & (vi < oh)
    fu, fv = uu + 0.5 - ui, vv + 0.5 - vi
    amb = ok & ((fu < eps) | (fu > 1 - eps) | (fv < eps) | (fv > 1 - eps) | (np.abs(zd - near_m) < 1e-4))
    dont = np.zeros(oh * ow, bool)
    # an ambiguous point may land on its pixel or the neighbour across the boundary it is near
    su = np.where(fu < eps, -1, np.where(fu > 1 - eps, 1, 0))
    sv = np.where(fv < eps, -1, np.where(fv > 1 - eps, 1, 0))
    for du, dv in ((0, 0), (1, 0), (0, 1), (1, 1)):
        uu2, vv2 = ui + du * su, vi + dv * sv
        a = amb & (uu2 >= 0) & (uu2 < ow) & (vv2 >= 0) & (vv2 < oh)
        dont[(vv2[a] * ow + uu2[a]).astype(np.int64)] = True
    idx = np.flatnonzero(inside)
    lin = (vi[idx] * ow + ui[idx]).astype(np.int64)
    zmin = np.full(oh * ow, np.inf)
    np.minimum.at(zmin, lin, zd[idx])
    return dict(
        valid=np.isfinite(zmin).reshape(oh, ow),
        zmin=zmin,
        dont=dont.reshape(oh, ow),
        idx=idx,
        lin=lin,
        z=zd[idx],
        colours=rgb.reshape(-1, 3)[idx],
    )


def compare(rgb, depth, K_src, T, K_dst, out_hw, max_dont=0.02):
    out, valid, dz = reproject(rgb, depth, K_src, T, K_dst, out_hw, return_depth=True, **EXACT)
    ref = reference(rgb, depth, K_src, T, K_dst, out_hw)
    care = ~ref["dont"]
    assert ref["dont"].mean() <= max_dont, "too many ambiguous pixels for a meaningful comparison"
    np.testing.assert_array_equal(valid[care], ref["valid"][care])
    both = (valid & care).ravel()
    np.testing.assert_allclose(dz.ravel()[both], ref["zmin"][both], rtol=1e-4)
    # the colour is that of a sample on the nearest surface (ties within the z-buffer's precision)
    lin, z = ref["lin"], ref["z"]
    cand = z <= ref["zmin"][lin] * (1 + 2e-4)
    hit = (ref["colours"][cand] == out.reshape(-1, 3)[lin[cand]]).all(axis=1)
    matched = np.zeros(valid.size, bool)
    matched[lin[cand][hit]] = True
    assert matched[both].all(), f"{(~matched[both]).sum()} pixels hold a colour not on the nearest surface"
    assert (out[~valid] == 0).all()
    return out, valid, ref


def random_intrinsics(rng, h, w):
    fx = w * rng.uniform(0.6, 1.4)
    fy = fx * rng.uniform(0.8, 1.25)
    return np.array([[fx, 0.0, w * rng.uniform(0.3, 0.7)], [0.0, fy, h * rng.uniform(0.3, 0.7)], [0, 0, 1.0]])


def random_scene(rng, h, w, K, invalid=True):
    """A slanted background plane, nearer boxes (occluders) and patches of invalid depth."""
    v, u = np.mgrid[0:h, 0:w]
    rays = np.linalg.solve(K, np.stack([u.ravel(), v.ravel(), np.ones(h * w)])).T.reshape(h, w, 3)
    n = np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.6, 0.1), -1.0])
    depth = (rng.uniform(2.5, 5.0) / -(rays @ n)).astype(np.float32)
    for _ in range(int(rng.integers(3, 7))):
        y0, x0 = int(rng.integers(0, h - 2)), int(rng.integers(0, w - 2))
        y1, x1 = y0 + int(rng.integers(2, max(3, h // 3))), x0 + int(rng.integers(2, max(3, w // 3)))
        depth[y0:y1, x0:x1] = np.minimum(depth[y0:y1, x0:x1], rng.uniform(0.6, 2.0))
    if invalid:
        for bad in (0.0, np.nan, np.inf, -np.inf, -1.0):
            y0, x0 = int(rng.integers(0, h - 2)), int(rng.integers(0, w - 2))
            depth[y0 : y0 + max(2, h // 10), x0 : x0 + max(2, w // 10)] = bad
    rgb = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    return rgb, depth


def rigid(euler_deg, t):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("yxz", euler_deg, degrees=True).as_matrix()  # yaw, pitch, roll (OpenCV)
    T[:3, 3] = t
    return T


SIZES = [
    ((37, 53), (41, 29)),
    ((60, 80), (60, 80)),
    ((45, 81), (90, 160)),
    ((120, 96), (33, 47)),
    ((90, 160), (56, 56)),
]


@pytest.mark.parametrize("src_hw,out_hw", SIZES)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matches_brute_force_on_random_scenes(src_hw, out_hw, seed):
    rng = np.random.default_rng(100 * seed + src_hw[0])
    K_src = random_intrinsics(rng, *src_hw)
    K_dst = random_intrinsics(rng, *out_hw)
    rgb, depth = random_scene(rng, *src_hw, K_src)
    T = rigid(rng.uniform(-10, 10, 3), rng.uniform(-0.3, 0.3, 3))
    _, valid, ref = compare(rgb, depth, K_src, T, K_dst, out_hw)
    assert valid.mean() > 0.05  # the scene is actually seen


@pytest.mark.parametrize(
    "name,euler,t",
    [
        ("pitch", (0, 12, 0), (0, 0.25, 0)),
        ("yaw", (15, 0, 0), (0.1, 0, 0)),
        ("roll", (0, 0, 20), (0, 0, 0)),
        ("forward", (0, 0, 0), (0, 0, -0.5)),
        ("backward", (0, 0, 0), (0, 0, 0.7)),
        ("all", (-8, -6, 5), (-0.2, 0.3, 0.15)),
    ],
)
def test_rotations_and_translations(name, euler, t):
    rng = np.random.default_rng(7)
    h, w = 72, 128
    K = random_intrinsics(rng, h, w)
    rgb, depth = random_scene(rng, h, w, K)
    compare(rgb, depth, K, rigid(euler, t), scale_intrinsics(K, (h, w), (50, 50)), (50, 50))
    compare(rgb, depth, K, rigid(euler, t), K, (h, w))


def test_identity_reproduces_the_input_with_any_intrinsics():
    rng = np.random.default_rng(3)
    for h, w in ((31, 47), (64, 48)):
        K = random_intrinsics(rng, h, w)
        rgb, depth = random_scene(rng, h, w, K)
        depth[rng.random((h, w)) < 0.03] = np.nan  # isolated invalid pixels too: they must stay holes
        for kw in (EXACT, {}):  # default options too: identity is no resampling, so nothing may change
            out, valid = reproject(rgb, depth, K, np.eye(4), K, (h, w), **kw)
            ok = np.isfinite(depth) & (depth > 0.05)
            np.testing.assert_array_equal(valid, ok)
            np.testing.assert_array_equal(out[ok], rgb[ok])
            assert (out[~ok] == 0).all()


def test_points_behind_the_destination_camera_never_wrap_around():
    # destination camera 3 m ahead and turned round by 180 deg about y: the near half of the scene is
    # behind it; those points must not appear mirrored (x/z and y/z with z < 0 would land inside)
    rng = np.random.default_rng(4)
    h, w = 48, 64
    K = random_intrinsics(rng, h, w)
    rgb = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    depth = np.linspace(1.0, 5.0, h * w, dtype=np.float32).reshape(h, w)
    T = rigid((180, 0, 0), (0, 0, 0))
    T[:3, 3] = T[:3, :3] @ np.array([0.0, 0.0, -3.0])  # dst centre at z = 3 in the source frame
    out, valid, ref = compare(rgb, depth, K, T, K, (h, w))
    assert valid.any() and not valid.all()
    # and with every point behind: nothing at all
    T2 = rigid((0, 0, 0), (0, 0, -6.0))
    out, valid = reproject(rgb, depth, K, T2, K, (h, w))
    assert not valid.any() and (out == 0).all()


def test_default_options_agree_with_the_reference_footprint_at_policy_size():
    # 640x360 -> 224x224 with the paper's 0.25 m drop and a pitch: the prefiltered/decimated warp
    # covers the same pixels as the exact one (up to silhouettes) and keeps colours close.
    rng = np.random.default_rng(5)
    h, w = 360, 640
    K = np.array([[311.8, 0, 331.0], [0, 300.0, 171.0], [0, 0, 1.0]])
    v, u = np.mgrid[0:h, 0:w]
    rgb = np.stack(
        [128 + 100 * np.sin(u / 23.0), 128 + 100 * np.cos(v / 17.0), 128 + 90 * np.sin((u - v) / 31.0)], axis=-1
    ).astype(np.uint8)
    _, depth = random_scene(rng, h, w, K, invalid=False)
    T = rigid((3, -10, 2), (0.02, 0.25, 0.05))
    K_dst = scale_intrinsics(K, (h, w), (224, 224))
    _, valid_ref, _ = compare(rgb, depth, K, T, K_dst, (224, 224))
    out_ref, _ = reproject(rgb, depth, K, T, K_dst, (224, 224), **EXACT)
    out, valid = reproject(rgb, depth, K, T, K_dst, (224, 224))
    assert (valid != valid_ref).mean() < 0.01
    both = valid & valid_ref
    assert np.abs(out[both].astype(int) - out_ref[both]).mean() < 6.0


def test_upsampling_default_has_no_cracks_where_the_reference_surface_is_continuous():
    # 45x80 -> 180x320 (4x): plain splatting leaves a lattice of cracks; the default must cover
    # the interior of every surface the exact warp touches.
    import cv2

    rng = np.random.default_rng(6)
    h, w = 45, 80
    K = random_intrinsics(rng, h, w)
    rgb, depth = random_scene(rng, h, w, K, invalid=False)
    K_dst = scale_intrinsics(K, (h, w), (180, 320))
    T = rigid((4, -5, 3), (0.05, 0.2, -0.1))
    _, v1 = reproject(rgb, depth, K, T, K_dst, (180, 320), **EXACT)
    assert (~v1).mean() > 0.3  # cracks without supersampling
    _, v = reproject(rgb, depth, K, T, K_dst, (180, 320))
    # pixels inside the closed footprint of the exact warp (cracks closed morphologically)
    closed = cv2.morphologyEx(v1.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8))
    interior = cv2.erode(closed, np.ones((9, 9), np.uint8)).astype(bool)
    assert interior.mean() > 0.3
    assert v[interior].mean() > 0.995


def test_dtype_and_shape_errors():
    K = np.array([[50.0, 0, 20], [0, 50.0, 15], [0, 0, 1]])
    rgb = np.zeros((30, 40, 3), np.uint8)
    d = np.ones((30, 40), np.float32)
    with pytest.raises(ValueError, match="uint8"):
        reproject(rgb.astype(np.uint16), d, K, np.eye(4), K, (30, 40))
    with pytest.raises(ValueError, match="uint8"):
        reproject(rgb[..., 0], d, K, np.eye(4), K, (30, 40))
    with pytest.raises(ValueError, match="uint8"):
        reproject(np.zeros((30, 40, 4), np.uint8), d, K, np.eye(4), K, (30, 40))
    with pytest.raises(ValueError, match="depth"):
        reproject(rgb, d[None], K, np.eye(4), K, (30, 40))
    with pytest.raises(ValueError, match="float"):
        reproject(rgb, (d * 1000).astype(np.uint16), K, np.eye(4), K, (30, 40))  # millimetres, not metres
    with pytest.raises(ValueError, match="K_src"):
        reproject(rgb, d, K[:2], np.eye(4), K, (30, 40))
    with pytest.raises(ValueError, match="K_dst"):
        reproject(rgb, d, K, np.eye(4), np.eye(4), (30, 40))
    with pytest.raises(ValueError, match="4x4"):
        reproject(rgb, d, K, np.eye(3), K, (30, 40))
    with pytest.raises(ValueError, match="finite|NaN"):
        T = np.eye(4)
        T[0, 3] = np.nan
        reproject(rgb, d, K, T, K, (30, 40))
    with pytest.raises(ValueError, match="out_hw"):
        reproject(rgb, d, K, np.eye(4), K, (30.5, 40))
    # a non-contiguous view (e.g. BGR->RGB flip) is accepted and gives the same result
    bgr = np.random.default_rng(0).integers(0, 256, (30, 40, 3), dtype=np.uint8)
    a, _ = reproject(bgr[..., ::-1], d, K, np.eye(4), K, (30, 40))
    b, _ = reproject(np.ascontiguousarray(bgr[..., ::-1]), d, K, np.eye(4), K, (30, 40))
    np.testing.assert_array_equal(a, b)
    assert math.isfinite(float(a.mean()))


def test_concurrent_calls_with_one_geometry_are_independent():
    # the per-geometry work buffers are shared: threads (a thread-pool data loader) must not mix frames
    from concurrent.futures import ThreadPoolExecutor

    rng = np.random.default_rng(8)
    h, w = 180, 320
    K = random_intrinsics(rng, h, w)
    scenes = [random_scene(rng, h, w, K) for _ in range(6)]
    T = rigid((2, -5, 1), (0.0, 0.25, 0.0))
    K_dst = scale_intrinsics(K, (h, w), (112, 112))
    serial = [reproject(r, d, K, T, K_dst, (112, 112)) for r, d in scenes]
    with ThreadPoolExecutor(4) as pool:
        par = list(pool.map(lambda rd: reproject(rd[0], rd[1], K, T, K_dst, (112, 112)), scenes * 4))
    for i, (img, valid) in enumerate(par):
        np.testing.assert_array_equal(img, serial[i % 6][0])
        np.testing.assert_array_equal(valid, serial[i % 6][1])


@pytest.mark.parametrize("src_hw,out_hw,forward_m", [((360, 640), (224, 224), 0.6), ((120, 160), (120, 160), 0.9)])
def test_moving_closer_leaves_no_cracks_with_default_options(src_hw, out_hw, forward_m):
    # the move enlarges the surface (~1.6-2.5x): sampling density must follow the magnification,
    # not just the intrinsics' ratio (decimating 640 -> 320 columns would crack at 224 px)
    import cv2

    h, w = src_hw
    K = np.array([[0.55 * w, 0, 0.47 * w], [0, 0.6 * w, 0.52 * h], [0, 0, 1.0]])
    rng = np.random.default_rng(9)
    rgb = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    v, u = np.mgrid[0:h, 0:w]
    rays = np.linalg.solve(K, np.stack([u.ravel(), v.ravel(), np.ones(h * w)])).T.reshape(h, w, 3)
    n = np.array([0.1, -0.3, -1.0])
    depth = (1.5 / -(rays @ n)).astype(np.float32)
    T = rigid((2, 3, 0), (0.0, 0.05, -forward_m))
    K_dst = scale_intrinsics(K, src_hw, out_hw)
    _, v1 = reproject(rgb, depth, K, T, K_dst, out_hw, **EXACT)
    closed = cv2.morphologyEx(v1.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8))
    interior = cv2.erode(closed, np.ones((7, 7), np.uint8)).astype(bool)
    assert interior.mean() > 0.5
    _, v = reproject(rgb, depth, K, T, K_dst, out_hw)
    assert v[interior].mean() > 0.998


def test_crack_filling_closes_sampling_gaps_but_not_missing_source_pixels():
    # the destination is 1.25x finer in x with one sample per source pixel: every 4th-5th column is
    # a one-pixel sampling crack, which is filled; a one-pixel column of invalid depth in the
    # source is no crack and stays a hole, as does a row of invalid depth
    h, w = 60, 80
    K = np.array([[90.0, 0, 39.5], [0, 90.0, 29.5], [0, 0, 1]])
    K_dst = scale_intrinsics(K, (h, w), (h, 100))
    rgb = np.random.default_rng(2).integers(0, 256, (h, w, 3), dtype=np.uint8)
    depth = np.full((h, w), 2.5, np.float32)
    opts = dict(supersample=1, prefilter=False, decimate=False)
    _, crack = reproject(rgb, depth, K, np.eye(4), K_dst, (h, 100), **EXACT)
    _, filled = reproject(rgb, depth, K, np.eye(4), K_dst, (h, 100), **opts)
    assert (~crack).all(axis=0).sum() >= 15 and filled.all()
    depth[:, 40] = 0.0
    depth[30, :] = np.nan
    out, valid, dz = reproject(rgb, depth, K, np.eye(4), K_dst, (h, 100), return_depth=True, **opts)
    col = int(np.floor((40 + 0.5) * 1.25))  # destination column of source column 40
    assert not valid[:, col].any() and not valid[30].any()
    keep = np.ones_like(valid)
    keep[:, col - 1 : col + 2] = False  # the next column may be a sampling crack bordering the hole
    keep[30] = False
    assert valid[keep].all()
    assert (out[~valid] == 0).all() and (dz[~valid] == 0).all()
