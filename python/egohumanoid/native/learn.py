"""The VLA's training kernels through the C ABI (cpp/capi/ego_learn.h): group normalisation fused
with the residual add and the ReLU after it, forward and backward, on channels-last float32
arrays (``learn/kernels.py`` wraps them as a torch autograd function and falls back to torch's own
ops where the library is not built).

    from egohumanoid.native.learn import group_norm_forward, group_norm_backward
"""

from __future__ import annotations

import ctypes

from egohumanoid.native import _lib

_F = ctypes.POINTER(ctypes.c_float)
_I = ctypes.c_int64
_C = _lib.Symbols(
    {
        "ego_learn_group_norm_forward": (
            [_F, _F, _F, _F, _F, _F, _I, _I, _I, _I, ctypes.c_float, ctypes.c_int, _F, _F, _F, _F],
            ctypes.c_int,
        ),
        "ego_learn_group_norm_backward": (
            [_F, _F, _F, _F, _F, _F, _F, _I, _I, _I, _I, ctypes.c_int, _F, _F, _F, _F, _F, _F],
            ctypes.c_int,
        ),
    }
)


def available() -> bool:
    """Whether the library is built and has the kernels (else torch's ops are the only path)."""
    try:
        _C.ego_learn_group_norm_forward  # noqa: B018 - the lookup itself is the check
    except (_lib.NativeLibraryMissing, OSError):
        return False
    return True


def _p(address: int):
    """A float* from a data address (an int, as torch's ``data_ptr()``); NULL for 0."""
    return ctypes.cast(address, _F) if address else None


def group_norm_forward(x, residual, gamma, beta, scale, shift, shape, eps, relu, y, z, mean, rstd) -> None:
    """float32 data addresses (ints; 0 for an absent optional array) and ``shape`` = (batch, hw,
    channels, groups) as ego_learn_group_norm_forward; the caller owns the arrays and their sizes."""
    ins = [_p(a) for a in (x, residual, gamma, beta, scale, shift)]
    outs = [_p(a) for a in (y, z, mean, rstd)]
    _lib.check(_C.ego_learn_group_norm_forward(*ins, *shape, eps, int(relu), *outs), "ego_learn_group_norm_forward")


def group_norm_backward(gy, x, z, scale, mean, rstd, gamma, shape, relu, gx, gres, dgamma, dbeta, dscale, dshift):
    """float32 data addresses (ints; 0 for an absent optional array) and ``shape`` as
    ego_learn_group_norm_backward."""
    ins = [_p(a) for a in (gy, x, z, scale, mean, rstd, gamma)]
    outs = [_p(a) for a in (gx, gres, dgamma, dbeta, dscale, dshift)]
    _lib.check(_C.ego_learn_group_norm_backward(*ins, *shape, int(relu), *outs), "ego_learn_group_norm_backward")
