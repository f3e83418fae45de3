"""Forward warping of an RGB-D frame into another pinhole camera, with a hard z-buffer.

Each source pixel with valid depth becomes a 3D point in the source camera, is moved into the
destination camera with ``T_src_to_dst`` and projected with ``K_dst`` to its nearest destination
pixel. Where several points land on one pixel the nearest one (smallest destination z) wins: the
z-buffer is one ``np.minimum.at`` over 64-bit keys ``(float32 depth bits << 32) | RGBA``, which
orders by depth (positive IEEE floats sort like their bit patterns) and carries the colour along,
so visibility and colour come out of a single scatter. The depth's lowest 8 mantissa bits carry
the sample's distance to the pixel centre instead, so that among samples of one surface (depths
equal to 3e-5) the most central one wins.

Against cracks: when the destination samples the scene more densely than the source does
(upsampling, or a move towards the scene: the sampling density follows the move's
magnification, the 95th percentile of ``z_src / z_dst``), the source is supersampled by an integer factor first (RGB bilinear, depth
replicated, so no depth is ever interpolated across an edge); after the warp, one-pixel cracks
whose two opposite neighbours lie on the same surface (depths within ``crack_rel_tol``) and are
neighbouring source samples (a position tag in the key's alpha byte) are filled with their
mean; a pixel whose source had invalid depth, or a disocclusion, stays a hole. When the destination is coarser (640x360 -> 224x224), the source is
low-pass filtered first so that point sampling approximates area resampling, and then
subsampled by an integer factor while every destination pixel still gets >= 1.4 samples per
axis (640 -> 320 columns here), which halves the work for ~0.5 dB of PSNR on the scene set
(``decimate=False`` keeps every sample).

Speed: all per-pixel constants are cached: the rays and work buffers per source grid (size,
K_src), the rays rotated and projected per geometry; the hot path is ~30 in-place numpy passes plus one ``np.minimum.at``:
about 1.7 ms per 640x360 frame on one core of the development machine (> 500 frames/s). A head
camera moves every frame (a new ``T``): with the cached float32 rays its geometry is one sgemm,
and such a frame costs 2.7 CPU-ms against 9.7 with the rays rebuilt per frame (640x360 -> 224x224,
``bench view`` ``reproject_cpu_ms_moving_camera[_uncached_rays]``, at load ~6).

Conventions (see ``camera.py``): OpenCV camera frames, z-depth [m] with 0 or non-finite meaning
invalid, integer pixel centres.
"""

from __future__ import annotations

import functools
import math
import os
import threading
from collections import OrderedDict

import cv2
import numpy as np

from egohumanoid.align.view.camera import scale_intrinsics
from egohumanoid.native.view import available, splat

#: Key of an empty pixel: depth bits 0xFFFFFFFF (above every finite positive float) and colour 0.
_EMPTY = np.uint64(0xFFFFFFFF_00000000)
_CACHE: OrderedDict[bytes, _Geometry] = OrderedDict()
_SOURCES: OrderedDict[bytes, _Source] = OrderedDict()
_CACHE_SIZE = 8
#: Pixel coordinates are offset by this before truncation to int, so truncation is floor() for
#: everything that can land in the image; anything below wraps to a huge unsigned value.
_OFFSET = 16


class _Source:
    """What depends on the source grid alone (size, K_src): every pixel's ray ``K_src^-1 [u v 1]^T``
    (3, h*w), its position tag, and work buffers (with a lock: one call at a time uses them), shared
    by every geometry (transform) of this grid, so a moving camera (a new ``T`` every frame) costs one 3x3 product
    per pixel: no solve, no grids, no fresh buffers to fault in."""

    def __init__(self, h, w, K_src):
        u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
        pix = np.stack([u.ravel(), v.ravel(), np.ones(h * w)])
        # float32: a geometry is then one sgemm, 5x cheaper than the float64 product and its casts
        # (a head camera needs one per frame); 1e-7 relative, far below a pixel
        self.rays = np.linalg.solve(K_src, pix).astype(np.float32)
        # The key's alpha byte carries the sample's source position mod 16 ((u & 15) << 4 | v & 15),
        # so the crack filler can tell a sampling gap between neighbouring samples from a pixel
        # that lacks a source (invalid depth, disocclusion), which must stay a hole.
        self.tag = (((u.ravel().astype(np.int64) & 15) << 4) | (v.ravel().astype(np.int64) & 15)).astype(np.uint8)
        self.work = _Work(h * w)
        self.lock = threading.Lock()  # held by the call using ``work``


class _Work:
    """Per-pixel work buffers of one call."""

    def __init__(self, n: int):
        self.zd = np.empty(n, np.float32)
        self.a = np.empty(n, np.float32)
        self.b = np.empty(n, np.float32)
        self.ui = np.empty(n, np.int32)
        self.vi = np.empty(n, np.int32)
        self.c = np.empty(n, np.float32)
        self.q = np.empty(n, np.uint32)
        self.keys = np.empty(n, np.uint64)


def _source(h, w, K_src) -> _Source:
    key = b"".join([np.int64([h, w]).tobytes(), K_src.tobytes()])
    hit = _SOURCES.get(key)
    if hit is not None:
        _SOURCES.move_to_end(key)
        return hit
    src = _SOURCES[key] = _Source(h, w, K_src)
    if len(_SOURCES) > _CACHE_SIZE:
        _SOURCES.popitem(last=False)
    return src


class _Geometry:
    """Per-pixel constants of one (source size, K_src, T, K_dst, output size), and the source grid's
    work buffers (``src``).

    A source pixel with depth z lands at homogeneous ``z * G + k`` in the destination, where
    ``G = K_dst R K_src^-1 [u v 1]^T``; rows 0 and 1 carry the rounding offset (+ 0.5 + _OFFSET)
    folded in, so ``floor(x / z_dst) + _OFFSET`` is a single truncation.
    """

    def __init__(self, h, w, K_src, T, K_dst, oh, ow):
        _check_geometry(K_src, T, K_dst, (oh, ow))
        self.src = _source(h, w, K_src)
        M = K_dst @ T[:3, :3]
        k = K_dst @ T[:3, 3]
        off = 0.5 + _OFFSET
        M[:2] += off * M[2]
        k[:2] += off * k[2]
        G = M.astype(np.float32) @ self.src.rays  # (3, n) C-contiguous: its rows are too
        self.G = [G[0], G[1], G[2]]
        self.k = [np.float32(x) for x in k]


def _geometry(h, w, K_src, T, K_dst, oh, ow) -> _Geometry:
    key = b"".join([np.int64([h, w, oh, ow]).tobytes(), K_src.tobytes(), T.tobytes(), K_dst.tobytes()])
    hit = _CACHE.get(key)
    if hit is not None:
        _CACHE.move_to_end(key)
        return hit
    geo = _CACHE[key] = _Geometry(h, w, K_src, T, K_dst, oh, ow)
    if len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return geo


def magnification(depth: np.ndarray, K_src: np.ndarray, T: np.ndarray, near_m: float = 0.05, step: int = 12) -> float:
    """How much the move enlarges the scene: the 95th percentile of ``z_src / z_dst`` over a sparse
    grid of valid points (1 for sideways moves and rotations about the centre, > 1 when moving
    closer), clipped to [1, 4]. Sampling density must follow it, or moving closer cracks."""
    d = np.asarray(depth)[step // 2 :: step, step // 2 :: step]
    h, w = d.shape
    # z_dst / z_src = T[2, :3] . K^-1 [u v 1] + T[2, 3] / z_src, linear in u and v
    a = T[2, :3] @ np.linalg.inv(K_src)
    u = (np.arange(w) * step + step // 2) * a[0]
    v = (np.arange(h) * step + step // 2) * a[1]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_mag = (v[:, None] + u[None, :] + a[2]) + T[2, 3] / d
        ok = np.isfinite(d) & (d > 0) & (inv_mag * d > near_m)
    r = inv_mag[ok]
    if r.size == 0:
        return 1.0
    k = max(0, int(0.05 * r.size) - 1)
    return float(np.clip(1.0 / np.partition(r, k)[k], 1.0, 4.0))  # 95th percentile of z_src / z_dst


def auto_supersample(K_src: np.ndarray, K_dst: np.ndarray, mag: float = 1.0) -> int:
    """Integer supersampling factor so each destination pixel receives >= ~1.5 source samples
    per axis on a fronto-parallel surface enlarged ``mag`` times by the move (1 while the source
    already gives >= 1.2 samples per destination pixel)."""
    ratio = max(abs(K_dst[0, 0] / K_src[0, 0]), abs(K_dst[1, 1] / K_src[1, 1])) * mag
    if ratio <= 1.0 / 1.2:  # >= 1.2 samples per pixel already: one-pixel cracks are filled after the warp
        return 1
    return max(2, math.ceil(1.5 * ratio - 1e-9))


def auto_decimate(K_src: np.ndarray, K_dst: np.ndarray, mag: float = 1.0) -> tuple[int, int]:
    """Integer source subsampling (x, y) keeping >= 1.4 source samples per destination pixel
    (applied after the low-pass prefilter, so it costs no visible detail), and >= 1.05 on
    surfaces enlarged ``mag`` times by the move."""
    rx = abs(K_dst[0, 0] / K_src[0, 0])
    ry = abs(K_dst[1, 1] / K_src[1, 1])
    return (
        max(1, min(math.floor(1.0 / (1.4 * rx)), math.floor(1.0 / (1.05 * rx * mag)))),
        max(1, min(math.floor(1.0 / (1.4 * ry)), math.floor(1.0 / (1.05 * ry * mag)))),
    )


def _prefilter(rgb: np.ndarray, K_src: np.ndarray, K_dst: np.ndarray) -> np.ndarray:
    """Gaussian low-pass matched to the destination pixel footprint (identity when upsampling)."""
    rx = abs(K_dst[0, 0] / K_src[0, 0])
    ry = abs(K_dst[1, 1] / K_src[1, 1])
    # A destination pixel covers 1/r source pixels; sigma = 0.5 sqrt(1/r^2 - 1) was measured to
    # match area-resampled ground truth best on the scene set (x0.29, the box's own spread, blurs
    # too little for point sampling). Kernels truncated at 1.5 sigma (renormalised) for speed.
    sx = 0.5 * math.sqrt(max(1.0 / rx**2 - 1.0, 0.0))
    sy = 0.5 * math.sqrt(max(1.0 / ry**2 - 1.0, 0.0))
    if sx < 0.2 and sy < 0.2:
        return rgb
    kx = 2 * max(1, round(1.5 * sx)) + 1 if sx >= 0.2 else 1
    ky = 2 * max(1, round(1.5 * sy)) + 1 if sy >= 0.2 else 1
    return cv2.GaussianBlur(rgb, (kx, ky), sigmaX=max(sx, 1e-3), sigmaY=max(sy, 1e-3), borderType=cv2.BORDER_REPLICATE)


def _check_image(rgb, depth):
    if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(
            f"rgb must be a uint8 (H, W, 3) array, got {getattr(rgb, 'dtype', type(rgb))} {getattr(rgb, 'shape', '')}"
        )
    depth = np.asarray(depth)
    if depth.shape != rgb.shape[:2]:
        raise ValueError(f"depth shape {depth.shape} must equal the image's (H, W) = {rgb.shape[:2]}")
    if not np.issubdtype(depth.dtype, np.floating):
        raise ValueError(
            f"depth must be a float array in metres, got {depth.dtype} (16-bit depth images in "
            "millimetres: pass depth.astype(np.float32) * 0.001)"
        )
    return depth


def _check_geometry(K_src, T, K_dst, out_hw):
    for name, K in (("K_src", K_src), ("K_dst", K_dst)):
        if K.shape != (3, 3) or not np.allclose(K[2], [0, 0, 1]) or K[0, 0] == 0 or K[1, 1] == 0:
            raise ValueError(f"{name} must be a 3x3 pinhole matrix with last row [0, 0, 1], got {K.tolist()}")
    for name, M in (("K_src", K_src), ("T_src_to_dst", T), ("K_dst", K_dst)):
        if not np.isfinite(M).all():
            raise ValueError(f"{name} has non-finite entries (NaN or inf)")
    if T.shape != (4, 4) or not np.allclose(T[3], [0, 0, 0, 1]):
        raise ValueError("T_src_to_dst must be a 4x4 rigid transform with last row [0, 0, 0, 1]")
    if not np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-6):
        raise ValueError("T_src_to_dst[:3, :3] is not a rotation matrix")
    if len(out_hw) != 2 or any(not float(x).is_integer() for x in out_hw) or min(out_hw) <= 0:
        raise ValueError(f"out_hw must be a positive integer (height, width), got {out_hw}")


BACKENDS = ("auto", "native", "numpy")


@functools.lru_cache(maxsize=1)
def _native_available() -> bool:
    return available()


def _use_native(backend: str) -> bool:
    b = os.environ.get("EGOHUMANOID_WARP", "auto") if backend == "auto" else backend
    if b not in BACKENDS:
        raise ValueError(
            f"warp backend must be one of {', '.join(BACKENDS)}, got {b!r} (the backend argument or EGOHUMANOID_WARP)"
        )
    if b == "auto":
        return _native_available()
    return b == "native"


def reproject(
    rgb: np.ndarray,
    depth: np.ndarray,
    K_src: np.ndarray,
    T_src_to_dst: np.ndarray,
    K_dst: np.ndarray,
    out_hw: tuple[int, int],
    *,
    supersample: int | str = "auto",
    prefilter: bool = True,
    decimate: bool = True,
    fill_cracks: bool = True,
    crack_rel_tol: float = 0.03,
    near_m: float = 0.05,
    return_depth: bool = False,
    backend: str = "auto",
):
    """Warp ``rgb`` with per-pixel ``depth`` into the destination camera.

    Args:
        rgb: uint8 (H, W, 3) source image.
        depth: (H, W) z-depth in the source camera [m]; 0, negative or non-finite = invalid.
        K_src, K_dst: 3x3 pixel intrinsics of source and destination.
        T_src_to_dst: 4x4, source-camera coordinates -> destination-camera coordinates.
        out_hw: destination (height, width).
        supersample: integer factor, or "auto" (see :func:`auto_supersample`).
        prefilter: low-pass the source when the destination is coarser (anti-aliasing).
        decimate: when the destination is much coarser, subsample the low-passed source by an
            integer factor (see :func:`auto_decimate`): same look, fewer points.
        fill_cracks: fill one-pixel cracks between samples of one surface.
        crack_rel_tol: relative depth agreement for a crack's two neighbours.
        near_m: points closer than this to the destination camera are dropped [m].
        return_depth: also return the destination z-depth (0 at holes).
        backend: the z-buffer pass: "native" (the C++ splat, cpp/src/view/splat.cpp), "numpy" (its
            reference, bit-identical), or "auto": the ``EGOHUMANOID_WARP`` environment variable if
            set, else native where the C++ library is built and numpy where it is not.

    Returns:
        ``(image, valid)``: uint8 (h, w, 3) with zeros in holes, and a bool (h, w) mask of pixels
        that received a source point (or, with ``fill_cracks``, a one-pixel crack filled from its two
        neighbours on one surface); plus the destination depth float32 (h, w) if asked.
    """
    K_src = np.asarray(K_src, dtype=np.float64)
    K_dst = np.asarray(K_dst, dtype=np.float64)
    T = np.asarray(T_src_to_dst, dtype=np.float64)
    depth = _check_image(rgb, depth)
    _check_geometry(K_src, T, K_dst, out_hw)
    oh, ow = int(out_hw[0]), int(out_hw[1])
    auto = supersample == "auto" or decimate
    mag = magnification(depth, K_src, T, near_m) if auto else 1.0
    s = auto_supersample(K_src, K_dst, mag) if supersample == "auto" else int(supersample)
    if s < 1:
        raise ValueError(f"supersample must be >= 1 or 'auto', got {supersample}")
    if prefilter:
        rgb = _prefilter(rgb, K_src, K_dst)
    if s > 1:
        h0, w0 = depth.shape
        # RGB bilinear only where the destination really magnifies; otherwise (supersampling just
        # against cracks) each sub-sample keeps its pixel's colour, so a pure-identity warp stays exact.
        magnify = max(abs(K_dst[0, 0] / K_src[0, 0]), abs(K_dst[1, 1] / K_src[1, 1])) * mag > 1.0 + 1e-6
        rgb = cv2.resize(rgb, (w0 * s, h0 * s), interpolation=cv2.INTER_LINEAR if magnify else cv2.INTER_NEAREST_EXACT)
        depth = np.repeat(np.repeat(depth, s, axis=0), s, axis=1)
        K_src = scale_intrinsics(K_src, (h0, w0), (h0 * s, w0 * s))
    rgba = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2RGBA).view(np.uint32)[..., 0]
    dx, dy = auto_decimate(K_src, K_dst, mag) if decimate and s == 1 else (1, 1)
    if (dx, dy) != (1, 1):
        # Keep every dx-th column / dy-th row of the (already low-passed) source: same look,
        # fewer points. Pixel i of the subsampled grid is source pixel dx * i.
        rgba = rgba[::dy, ::dx]
        depth = depth[::dy, ::dx]
        K_src = K_src.copy()
        K_src[0] /= dx
        K_src[1] /= dy
    h, w = depth.shape
    g = _geometry(h, w, K_src, T, K_dst, oh, ow)
    z = depth.reshape(-1)
    if z.dtype != np.float32:
        z = z.astype(np.float32)
    if _use_native(backend):
        zbuf = splat(z, g.G, g.k, rgba.reshape(-1), g.src.tag, near_m, oh, ow)
    else:
        zbuf = _zbuffer_numpy(z, g, rgba, near_m, oh, ow)

    valid = (zbuf != _EMPTY).reshape(oh, ow)
    # Little-endian: bytes 0-3 of a key are R, G, B, A (A = 0 for holes), bytes 4-7 the depth.
    rgba_out = np.ascontiguousarray(zbuf.view(np.uint32).reshape(oh, ow, 2)[..., 0])
    img = cv2.cvtColor(rgba_out.view(np.uint8).reshape(oh, ow, 4), cv2.COLOR_RGBA2RGB)
    dz = zbuf.view(np.float32).reshape(oh, ow, 2)[..., 1]
    dz = np.where(valid, dz, np.float32(0.0))  # accurate to ~3e-5 relative (see above)
    if fill_cracks:
        _fill_cracks(img, dz, valid, crack_rel_tol, rgba_out.view(np.uint8).reshape(oh, ow, 4)[..., 3])
    if return_depth:
        return img, valid, dz
    return img, valid


def _zbuffer_numpy(z: np.ndarray, g: _Geometry, rgba: np.ndarray, near_m: float, oh: int, ow: int) -> np.ndarray:
    """The (oh * ow,) z-buffer keys of the points ``z`` (the numpy reference of the native splat,
    cpp/src/view/splat.cpp, which must match it bit for bit)."""
    G, k, src = g.G, g.k, g.src
    n = z.size
    # the source grid's work buffers, unless another thread is using them (then this call's own)
    shared = src.lock.acquire(blocking=False)
    buf = src.work if shared else _Work(n)
    try:
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            zd, a, b = buf.zd, buf.a, buf.b
            np.multiply(z, G[2], out=zd)
            zd += k[2]  # destination z-depth
            np.divide(np.float32(1.0), zd, out=b)
            np.multiply(z, G[0], out=a)
            a += k[0]
            a *= b  # u + 0.5 + _OFFSET
            np.copyto(buf.ui, a, casting="unsafe")
            ui, vi, c = buf.ui, buf.vi, buf.c
            np.subtract(a, ui, out=c)  # fractional position in the pixel, 0..1 (0.5 = centre)
            c -= np.float32(0.5)
            c *= c
            np.multiply(z, G[1], out=a)
            a += k[1]
            a *= b  # v + 0.5 + _OFFSET
            np.copyto(vi, a, casting="unsafe")
            a -= vi
            a -= np.float32(0.5)
            a *= a
            c += a  # squared distance to the pixel centre, 0..0.5
            ui -= _OFFSET  # floor(u + 0.5) for u > -_OFFSET; NaN/inf -> INT_MIN
            vi -= _OFFSET
            ok = z > 0
            ok &= zd > near_m
            ok &= ui.view(np.uint32) < ow  # negative -> huge unsigned
            ok &= vi.view(np.uint32) < oh
            vi *= ow
            vi += ui
            lin = np.where(ok, vi, oh * ow)  # invalid points go to a trash slot past the end
            c *= np.float32(510.0)
            np.copyto(buf.q, c, casting="unsafe")

        keys = buf.keys
        halves = keys.view(np.uint32).reshape(-1, 2)  # little-endian: [low = RGBA, high = depth bits]
        halves[:, 0] = rgba.reshape(-1)
        keys.view(np.uint8).reshape(-1, 8)[:, 3] = src.tag  # alpha byte: source position tag
        # High word: the depth's float bits with the lowest 8 mantissa bits (relative 3e-5) replaced
        # by the sample's distance to the pixel centre, so among samples of one surface the most
        # central one wins, not the one with the smallest colour value.
        zbits = zd.view(np.uint32)
        zbits &= np.uint32(0xFFFFFF00)
        zbits |= buf.q
        halves[:, 1] = zbits
        zbuf = np.full(oh * ow + 1, _EMPTY, dtype=np.uint64)
        np.minimum.at(zbuf, lin, keys)
        return zbuf[:-1]
    finally:
        if shared:
            src.lock.release()


def _fill_cracks(img: np.ndarray, dz: np.ndarray, valid: np.ndarray, rel_tol: float, tags: np.ndarray) -> None:
    """In place: a hole whose left and right (else upper and lower) neighbours are valid, on one
    surface (depths within ``rel_tol``) and neighbouring samples of the source (their position
    tags differ by at most one in u and v) takes their mean colour and depth. A hole between
    samples that were not neighbours (an invalid source pixel or a disocclusion between them)
    stays a hole."""
    valid0 = valid.copy()
    hole = ~valid0
    for horizontal in (True, False):
        c = np.zeros_like(valid0)
        if horizontal:
            c[:, 1:-1] = hole[:, 1:-1] & valid0[:, :-2] & valid0[:, 2:]
        else:
            c[1:-1] = hole[1:-1] & valid0[:-2] & valid0[2:] & ~valid[1:-1]  # not filled horizontally
        ys, xs = np.nonzero(c)
        if len(ys) == 0:
            continue
        oy, ox = (0, 1) if horizontal else (1, 0)
        ya, xa, yb, xb = ys - oy, xs - ox, ys + oy, xs + ox
        za, zb = dz[ya, xa], dz[yb, xb]
        ta, tb = tags[ya, xa].astype(np.int16), tags[yb, xb].astype(np.int16)
        du = ((ta >> 4) - (tb >> 4) + 8) % 16 - 8
        dv = ((ta & 15) - (tb & 15) + 8) % 16 - 8
        ok = (np.abs(za - zb) <= rel_tol * np.minimum(za, zb)) & (np.abs(du) <= 1) & (np.abs(dv) <= 1)
        ys, xs, ya, xa, yb, xb = ys[ok], xs[ok], ya[ok], xa[ok], yb[ok], xb[ok]
        img[ys, xs] = ((img[ya, xa].astype(np.uint16) + img[yb, xb] + 1) // 2).astype(np.uint8)
        dz[ys, xs] = 0.5 * (za[ok] + zb[ok])
        valid[ys, xs] = True
