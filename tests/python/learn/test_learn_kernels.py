"""The training step's fast path (learn/kernels.py, ``fast_step``) against the reference code it
replaced: the fused group-norm kernel, the flow head's token ops, the whole loss and its gradients,
the optimizer and the EMA. Exact float64 torch is the yardstick where rounding differs."""

from __future__ import annotations

import copy
import dataclasses

import pytest
import torch
import torch.nn.functional as F

from egohumanoid.learn import kernels
from egohumanoid.learn.configs import TINY_MODEL, get_config
from egohumanoid.learn.model import NUM_CONT, VLA, ModelConfig
from egohumanoid.native import learn as native_learn

CL = torch.channels_last


@pytest.fixture
def native():
    if not native_learn.available():
        pytest.skip("the C++ library is not built (make build): the fused group-norm kernel is not tested")


def _torch_gn(x, gn, residual, relu, film):
    y = F.group_norm(x, gn.num_groups, gn.weight, gn.bias, gn.eps)
    if residual is not None:
        y = y + residual
    if relu:
        y = F.relu(y)
    if film is not None:
        y = y * film[0][:, :, None, None] + film[1][:, :, None, None]
    return y


@pytest.mark.parametrize(
    "channels,groups,size,residual,relu,film",
    [
        (16, 8, 12, False, True, False),  # conv -> norm -> ReLU
        (16, 8, 12, True, True, False),  # the block's end: norm + residual -> ReLU
        (32, 8, 6, False, False, False),  # the skip path: norm alone
        (32, 8, 6, True, True, True),  # a stage's end: + FiLM
        (12, 4, 5, True, False, True),  # 3 channels per group, odd sizes, no ReLU
    ],
)
def test_fused_group_norm_matches_torch_in_float64(native, channels, groups, size, residual, relu, film):
    g = torch.Generator().manual_seed(channels + size)
    gn = torch.nn.GroupNorm(groups, channels)
    with torch.no_grad():
        gn.weight.copy_(1 + 0.2 * torch.randn(channels, generator=g))
        gn.bias.copy_(0.2 * torch.randn(channels, generator=g))
    x = (torch.randn(3, channels, size, size, generator=g) * 2 + 0.5).contiguous(memory_format=CL).requires_grad_()
    r = (
        torch.randn(3, channels, size, size, generator=g).contiguous(memory_format=CL).requires_grad_()
        if residual
        else None
    )
    fm = (
        (1 + 0.3 * torch.randn(3, channels, generator=g), 0.3 * torch.randn(3, channels, generator=g)) if film else None
    )
    if fm is not None:
        fm = tuple(t.requires_grad_() for t in fm)
    gy = torch.randn(3, channels, size, size, generator=g).contiguous(memory_format=CL)
    inputs = [t for t in (x, r, gn.weight, gn.bias, *(fm or ())) if t is not None]

    y = kernels.group_norm(x, gn, residual=r, relu=relu, film=fm)
    assert y.is_contiguous(memory_format=CL)
    got = [y, *torch.autograd.grad(y, inputs, gy)]

    gn64 = copy.deepcopy(gn).double()
    ins64 = [t.detach().double().requires_grad_() for t in (x, r, *(fm or ())) if t is not None]
    x64, rest = ins64[0], ins64[1:]
    r64 = rest.pop(0) if residual else None
    fm64 = tuple(rest) if film else None
    y64 = _torch_gn(x64, gn64, r64, relu, fm64)
    order = [x64, *([r64] if residual else []), gn64.weight, gn64.bias, *(fm64 or ())]
    want = [y64, *torch.autograd.grad(y64, order, gy.double())]
    names = ["y", "x", *(["residual"] if residual else []), "gamma", "beta", *(["scale", "shift"] if film else [])]
    assert len(names) == len(got) == len(want)
    for name, a, b in zip(names, got, want):
        err = float((a.detach().double() - b.detach()).norm() / b.detach().norm())
        assert err < 1e-5, (name, err)


def test_flow_head_token_ops_equal_the_modules():
    g = torch.Generator().manual_seed(0)
    conv = torch.nn.Conv1d(32, 32, 5, padding=2, groups=32)
    lin = torch.nn.Linear(32, 48)
    y = torch.randn(4, 50, 32, generator=g, requires_grad=True)
    a = conv(y.transpose(1, 2)).transpose(1, 2)
    b = kernels.temporal_conv(y, conv)
    torch.testing.assert_close(b, a, rtol=1e-5, atol=1e-6)
    ga = torch.autograd.grad(a.square().sum(), (y, conv.weight, conv.bias))
    gb = torch.autograd.grad(b.square().sum(), (y, conv.weight, conv.bias))
    for u, v in zip(gb, ga):
        torch.testing.assert_close(u, v, rtol=1e-4, atol=1e-5)
    # the weight's gradient has the weight's strides, size-1 dims included (DDP's buckets compare them)
    kernels.temporal_conv(y, conv).sum().backward()
    assert conv.weight.grad.stride() == conv.weight.stride()
    torch.testing.assert_close(kernels.token_linear(y, lin), lin(y), rtol=1e-5, atol=1e-6)


def _fixed_batch(cfg: ModelConfig, b: int = 4, seed: int = 1):
    g = torch.Generator().manual_seed(seed)
    length, s = cfg.chunk_length, cfg.image_size
    valid = torch.tensor([[length], [length * 3 // 5], [length], [length // 5]])[:b]
    return (
        torch.randint(0, 256, (b, s, s, 3), dtype=torch.uint8, generator=g),
        torch.randint(1, cfg.text_buckets, (b, cfg.text_max_tokens), generator=g),
        torch.randn(b, length, NUM_CONT, generator=g),
        torch.randint(0, 3, (b, length, 3), generator=g),
        torch.randint(0, 2, (b, length, 2), generator=g).float(),
        torch.arange(length)[None].repeat(b, 1) < valid,
        torch.randn(b, length, NUM_CONT, generator=g),
        torch.rand(b, generator=g),
    )


def _loss_and_grads(model, batch, dtype=torch.float32):
    args = [a.to(dtype) if a.dtype.is_floating_point else a for a in batch]
    model.zero_grad(set_to_none=True)
    loss, _ = model(*args)
    loss.backward()
    return float(loss.detach()), {n: p.grad.double() for n, p in model.named_parameters()}


@pytest.mark.parametrize("model_cfg", [TINY_MODEL, ModelConfig()], ids=["tiny", "default"])
def test_fast_step_gives_the_reference_loss_and_gradients(model_cfg):
    torch.manual_seed(0)
    model = VLA(model_cfg)
    with torch.no_grad():  # FiLM and the adaptive norms start at zero: make them act
        model.film.weight.normal_(0, 0.05)
        model.film.bias.normal_(0, 0.05)
        for blk in model.velocity.blocks:
            blk.mod.weight.normal_(0, 0.02)
    batch = _fixed_batch(model_cfg)
    l64, g64 = _loss_and_grads(copy.deepcopy(model).set_fast(False).double(), batch, torch.float64)
    lr, gr = _loss_and_grads(copy.deepcopy(model).set_fast(False), batch)
    lf, gf = _loss_and_grads(copy.deepcopy(model).set_fast(True), batch)
    assert lf == pytest.approx(lr, rel=1e-6) and lf == pytest.approx(l64, rel=1e-6)
    for n in g64:
        scale = float(g64[n].norm()) + 1e-12
        ref_err = float((gr[n] - g64[n]).norm()) / scale
        fast_err = float((gf[n] - g64[n]).norm()) / scale
        assert fast_err < max(1e-4, 3 * ref_err), (n, fast_err, ref_err)


def test_without_the_library_the_fast_path_falls_back_to_torch(monkeypatch):
    torch.manual_seed(0)
    model = VLA(TINY_MODEL)
    batch = _fixed_batch(TINY_MODEL)
    lr, _ = _loss_and_grads(copy.deepcopy(model).set_fast(False), batch)
    monkeypatch.setattr(kernels, "native_available", lambda: False)
    lf, gf = _loss_and_grads(copy.deepcopy(model).set_fast(True), batch)
    assert lf == pytest.approx(lr, rel=1e-6) and all(torch.isfinite(g).all() for g in gf.values())


def test_set_fast_switches_every_module_and_keeps_the_parameters():
    model = VLA(TINY_MODEL)
    keys = list(model.state_dict())
    model.set_fast(False)
    flags = {type(m).__name__: m.fast for m in model.modules() if hasattr(type(m), "fast")}
    assert set(flags) == {"VisionEncoder", "_Block", "_AdaBlock"} and not any(flags.values())
    assert list(model.set_fast(True).state_dict()) == keys


def test_fast_optimizer_clipping_and_ema_follow_the_reference():
    from egohumanoid.learn.optim import Ema, clip_gradients, make_optimizer

    base = dataclasses.replace(get_config("tiny"), ema_decay=0.9)
    runs = {}
    for fast in (False, True):
        cfg = dataclasses.replace(base, fast_step=fast)
        torch.manual_seed(0)
        model = VLA(cfg.model)
        opt = make_optimizer(cfg, model)
        assert opt.defaults["fused"] is (True if fast else None)
        ema = Ema(cfg, model)
        g = torch.Generator().manual_seed(3)
        norms = []
        for step in range(4):
            for p in model.parameters():
                p.grad = torch.randn(p.shape, generator=g) * 0.1
            norms.append(clip_gradients(cfg, model))
            opt.step()
            ema.update(step)
        runs[fast] = (model.state_dict(), ema.ema, norms)
    (w0, e0, n0), (w1, e1, n1) = runs[False], runs[True]
    assert n1 == pytest.approx(n0, rel=1e-6)
    for k in w0:
        torch.testing.assert_close(w1[k], w0[k], rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(e1[k], e0[k], rtol=1e-5, atol=1e-6)


def test_fast_clipping_lays_gradients_out_as_their_parameters():
    """Fused AdamW reads parameter, gradient and moments as flat arrays: a channels-last gradient of
    a contiguous 3 x 3 convolution weight must be reordered first, or the update is wrong."""
    from egohumanoid.learn.optim import clip_gradients, make_optimizer

    cfg = dataclasses.replace(get_config("tiny"), clip_grad_norm=1e9)
    torch.manual_seed(0)
    a, b = torch.nn.Conv2d(4, 8, 3), torch.nn.Conv2d(4, 8, 3)
    b.load_state_dict(a.state_dict())
    g = torch.randn(8, 4, 3, 3)
    for m, grad in ((a, g.clone()), (b, g.contiguous(memory_format=CL))):
        opt = make_optimizer(cfg, m)
        m.weight.grad, m.bias.grad = grad, torch.ones(8)
        clip_gradients(cfg, m)
        assert m.weight.grad.stride() == m.weight.stride()
        opt.step()
    torch.testing.assert_close(b.weight, a.weight, rtol=0, atol=0)
