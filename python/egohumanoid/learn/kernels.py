"""The training step's fast kernels (``VLA.fast``, on by default): the same maths as the reference
modules of ``learn/model.py``, equal to float rounding, at a fraction of their CPU time on this
project's 1-thread training (``egohumanoid bench train`` measures both in one run).

- ``group_norm``: GroupNorm fused with the residual add and the ReLU after it, forward and
  backward, in one C++ kernel (``native/learn.py``, cpp/src/learn/group_norm.cpp) on channels-last
  activations. torch's GroupNorm on channels-last tensors with 2 channels per group, and the add
  and ReLU beside it, are separate passes over the activations; in the 16-channel 48 x 48 stage
  these passes cost more than the convolutions. Without the library (not built, or
  ``EGOHUMANOID_LEARN_KERNELS=torch``) it falls back to torch's ops, exactly the reference.
- ``token_linear``: a per-token Linear of the flow head as a 1 x 1 convolution, i.e. through oneDNN
  instead of MKL's sgemm: this MKL build takes its AVX2 code path on AMD CPUs (its vendor check),
  oneDNN its AVX-512 kernels, about twice the FLOP/s at the flow head's sizes.
- ``temporal_conv``: the flow head's depthwise convolution over the chunk's steps on the
  (batch, steps, width) tokens seen as a channels-last image, instead of a Conv1d on their
  transpose (two copies, and oneDNN's plain-layout grouped weight gradient, a GEMM per group).
"""

from __future__ import annotations

import os
from functools import lru_cache

import torch
import torch.nn.functional as F
from torch import nn

CL = torch.channels_last


@lru_cache(maxsize=1)
def native_available() -> bool:
    """Whether the C++ group-norm kernel is used (the library is built and not switched off)."""
    if os.environ.get("EGOHUMANOID_LEARN_KERNELS", "").lower() == "torch":
        return False
    from egohumanoid.native import learn

    return learn.available()


def _ptr(t: torch.Tensor | None) -> int:
    return 0 if t is None else t.data_ptr()


class _GroupNormAct(torch.autograd.Function):
    """``relu?(group_norm(x) + residual?) * scale + shift`` through ego_learn_group_norm_forward /
    _backward (no FiLM when ``scale`` is None)."""

    @staticmethod
    def forward(ctx, x, residual, weight, bias, scale, shift, groups: int, eps: float, relu: bool):
        from egohumanoid.native import learn

        n, c, h, w = x.shape
        x = x.contiguous(memory_format=CL)
        r = residual.contiguous(memory_format=CL) if residual is not None else None
        film = scale is not None
        if film:
            scale, shift = scale.reshape(n, c).contiguous(), shift.reshape(n, c).contiguous()
        weight, bias = weight.contiguous(), bias.contiguous()
        y = torch.empty_like(x, memory_format=CL)
        z = torch.empty_like(x, memory_format=CL) if film else None
        mean, rstd = torch.empty(n, groups), torch.empty(n, groups)
        shape = (n, h * w, c, groups)
        learn.group_norm_forward(
            x.data_ptr(), _ptr(r), weight.data_ptr(), bias.data_ptr(), _ptr(scale), _ptr(shift), shape, eps, relu,
            y.data_ptr(), _ptr(z), mean.data_ptr(), rstd.data_ptr(),
        )  # fmt: skip
        ctx.save_for_backward(x, y if z is None else z, scale, mean, rstd, weight)
        ctx.shape, ctx.relu, ctx.has_residual, ctx.film = shape, relu, residual is not None, film
        return y

    @staticmethod
    def backward(ctx, gy):
        from egohumanoid.native import learn

        x, z, scale, mean, rstd, weight = ctx.saved_tensors
        n, c = x.shape[:2]
        gy = gy.contiguous(memory_format=CL)
        gx = torch.empty_like(x, memory_format=CL)
        gr = torch.empty_like(x, memory_format=CL) if ctx.has_residual else None
        dw, db = torch.empty(c), torch.empty(c)
        ds, dt = (torch.empty(n, c), torch.empty(n, c)) if ctx.film else (None, None)
        learn.group_norm_backward(
            gy.data_ptr(), x.data_ptr(), z.data_ptr(), _ptr(scale), mean.data_ptr(), rstd.data_ptr(),
            weight.data_ptr(), ctx.shape, ctx.relu, gx.data_ptr(), _ptr(gr), dw.data_ptr(), db.data_ptr(),
            _ptr(ds), _ptr(dt),
        )  # fmt: skip
        return gx, gr, dw, db, ds, dt, None, None, None


def _native_ok(x: torch.Tensor, gn: nn.GroupNorm, *others: torch.Tensor | None) -> bool:
    return (
        x.device.type == "cpu"
        and x.dim() == 4
        and gn.affine
        and all(t is None or t.dtype == torch.float32 for t in (x, gn.weight, *others))
        and native_available()
    )


def group_norm(
    x: torch.Tensor,
    gn: nn.GroupNorm,
    residual: torch.Tensor | None = None,
    relu: bool = True,
    film: tuple[torch.Tensor, torch.Tensor] | None = None,
) -> torch.Tensor:
    """``relu?(gn(x) + residual?)``, then with ``film = (scale, shift)`` (each (B, C)) ``* scale[:, :,
    None, None] + shift[:, :, None, None]``: the C++ kernel for float32 CPU tensors, torch's ops
    otherwise."""
    scale, shift = film if film is not None else (None, None)
    if _native_ok(x, gn, residual, scale, shift):
        return _GroupNormAct.apply(x, residual, gn.weight, gn.bias, scale, shift, gn.num_groups, gn.eps, relu)
    y = gn(x)
    if residual is not None:
        y = y + residual
    y = F.relu(y) if relu else y
    if film is not None:
        y = torch.addcmul(shift[:, :, None, None], y, scale[:, :, None, None])
    return y


def token_linear(x: torch.Tensor, lin: nn.Linear) -> torch.Tensor:
    """``lin(x)`` for x (B, L, C_in) contiguous, as a 1 x 1 convolution over the L tokens (oneDNN)."""
    if x.device.type != "cpu" or x.dtype != torch.float32 or not x.is_contiguous():
        return lin(x)
    b, length, c = x.shape
    y = F.conv2d(x.view(b, 1, length, c).permute(0, 3, 1, 2), lin.weight[:, :, None, None], lin.bias)
    return y.permute(0, 2, 3, 1).reshape(b, length, -1)


def temporal_conv(y: torch.Tensor, conv: nn.Conv1d) -> torch.Tensor:
    """``conv(y.transpose(1, 2)).transpose(1, 2)`` for the depthwise Conv1d on y (B, L, C): the
    tokens as a channels-last (B, C, 1, L) image (a view, no copy), a (1, k) depthwise Conv2d
    (oneDNN's channels-last depthwise kernels, forward and backward)."""
    if y.device.type != "cpu" or y.dtype != torch.float32 or not y.is_contiguous():
        return conv(y.transpose(1, 2)).transpose(1, 2)
    b, length, c = y.shape
    w = conv.weight
    out = F.conv2d(
        y.view(b, 1, length, c).permute(0, 3, 1, 2),
        # a view, not w[:, :, None, :]: its gradient then has the weight's own strides (the indexing's
        # came back with another stride on the size-1 dim, and DDP warned and copied it every step)
        conv.weight.view(w.shape[0], w.shape[1], 1, w.shape[2]),
        conv.bias,
        stride=(1, conv.stride[0]),
        padding=(0, conv.padding[0]),
        dilation=(1, conv.dilation[0]),
        groups=conv.groups,
    )
    return out.permute(0, 2, 3, 1).reshape(b, out.shape[-1], -1)
