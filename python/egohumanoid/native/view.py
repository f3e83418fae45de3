"""The view alignment's forward splat through the C ABI (cpp/capi/ego_view.h): the z-buffer pass of
``align/view/warp.py`` ``reproject`` in one C++ loop, bit-identical to its numpy reference.

    from egohumanoid.native.view import splat
    zbuf = splat(z, (g0, g1, g2), k, rgba, tag, near_m, out_h, out_w)   # (out_h * out_w,) uint64
"""

from __future__ import annotations

import ctypes

import numpy as np

from egohumanoid.native import _lib

_F = ctypes.POINTER(ctypes.c_float)
_U32 = ctypes.POINTER(ctypes.c_uint32)
_U8 = ctypes.POINTER(ctypes.c_uint8)
_U64 = ctypes.POINTER(ctypes.c_uint64)
_I64 = ctypes.POINTER(ctypes.c_int64)
_C = _lib.Symbols(
    {
        "ego_view_splat": (
            [_F, _F, _F, _F, _F, _U32, _U8, ctypes.c_int64, ctypes.c_float, ctypes.c_int, ctypes.c_int, _U64, _I64],
            ctypes.c_int,
        )
    }
)


def available() -> bool:
    """Whether the library is built and has the splat (else the numpy reference is the only path)."""
    try:
        _C.ego_view_splat  # noqa: B018 - the lookup itself is the check
    except (_lib.NativeLibraryMissing, OSError):
        return False
    return True


def _arr(x, dtype, n: int, name: str) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=dtype).reshape(-1)
    if a.size != n:
        raise ValueError(f"{name} has {a.size} entries, expected {n} (one per source point)")
    return a


def splat(z, g, k, rgba, tag, near_m: float, out_h: int, out_w: int) -> np.ndarray:
    """The (out_h * out_w,) uint64 z-buffer keys of ``n = z.size`` points (see ego_view.h): z float32
    depths, ``g`` three float32 (n,) geometry rows, ``k`` three float32 offsets, ``rgba`` uint32 colours,
    ``tag`` uint8 position tags."""
    zf = np.ascontiguousarray(z, dtype=np.float32).reshape(-1)
    n = zf.size
    if len(g) != 3:
        raise ValueError(f"g must hold the geometry's three rows, got {len(g)}")
    g0, g1, g2 = (_arr(r, np.float32, n, f"g[{i}]") for i, r in enumerate(g))
    kk = _arr(k, np.float32, 3, "k")
    col = _arr(rgba, np.uint32, n, "rgba")
    tg = _arr(tag, np.uint8, n, "tag")
    out = np.empty(int(out_h) * int(out_w), np.uint64)
    landed = ctypes.c_int64(0)
    _lib.check(
        _C.ego_view_splat(
            zf.ctypes.data_as(_F),
            g0.ctypes.data_as(_F),
            g1.ctypes.data_as(_F),
            g2.ctypes.data_as(_F),
            kk.ctypes.data_as(_F),
            col.ctypes.data_as(_U32),
            tg.ctypes.data_as(_U8),
            n,
            float(np.float32(near_m)),
            int(out_h),
            int(out_w),
            out.ctypes.data_as(_U64),
            ctypes.byref(landed),
        ),
        "ego_view_splat",
    )
    return out
