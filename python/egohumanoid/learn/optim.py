"""The optimisation step's parts: the learning-rate schedule (linear warmup, cosine decay), AdamW,
global-norm gradient clipping and the EMA of the weights; ``fast_step`` picks their fused paths (the
same update to float rounding)."""

from __future__ import annotations

import math

import torch

from egohumanoid.learn.configs import TrainConfig


def lr_at(cfg: TrainConfig, step: int) -> float:
    """Linear warmup to cfg.lr over warmup_steps, then cosine to cfg.lr * final_lr_ratio at cfg.steps."""
    if step < cfg.warmup_steps:
        return cfg.lr * (step + 1) / cfg.warmup_steps
    span = max(1, cfg.steps - cfg.warmup_steps)
    p = min(1.0, (step - cfg.warmup_steps) / span)
    lo = cfg.lr * cfg.final_lr_ratio
    return lo + (cfg.lr - lo) * 0.5 * (1 + math.cos(math.pi * p))


def make_optimizer(cfg: TrainConfig, model: torch.nn.Module) -> torch.optim.AdamW:
    """AdamW: one fused kernel per parameter with ``fast_step`` (the reference: torch's foreach
    path, a chain of list-wide ops); the same update to float rounding, the same state_dict."""
    kw = {"fused": True} if cfg.fast_step else {"foreach": True}
    return torch.optim.AdamW(model.parameters(), lr=cfg.lr, betas=cfg.betas, weight_decay=cfg.weight_decay, **kw)


def clip_gradients(cfg: TrainConfig, model: torch.nn.Module) -> float:
    """Clip the global gradient norm to cfg.clip_grad_norm; returns the norm before clipping.

    With ``fast_step`` every gradient is first laid out as its parameter: fused AdamW reads
    parameter, gradient and moments as flat arrays of the same order, so a gradient with other
    strides (a channels-last convolution weight gradient, say) would be misread, silently."""
    if not cfg.fast_step:
        return float(torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.clip_grad_norm))
    for p in model.parameters():
        if p.grad is not None and not _same_layout(p.grad, p):
            p.grad = p.grad.contiguous() if p.is_contiguous() else torch.empty_like(p).copy_(p.grad)
    return float(torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.clip_grad_norm, foreach=True))


def _same_layout(a: torch.Tensor, b: torch.Tensor) -> bool:
    """Whether a and b store their elements in the same order (strides of size-1 dims do not count)."""
    return a.shape == b.shape and all(sa == sb for n, sa, sb in zip(a.shape, a.stride(), b.stride()) if n > 1)


class Ema:
    """The EMA of the weights (``ema`` maps state_dict names to tensors, as checkpoints store it),
    warmed up: decay min(cfg.ema_decay, (1 + k) / (10 + k)) at step k. ``fast_step``: one
    ``_foreach_lerp_`` over every floating tensor (the reference: two ops per tensor)."""

    def __init__(self, cfg: TrainConfig, model: torch.nn.Module, ema: dict[str, torch.Tensor] | None = None):
        self.cfg, self.model = cfg, model
        sd = model.state_dict()
        self.ema = ema if ema is not None else {k: v.detach().clone() for k, v in sd.items()}
        keys = [k for k, v in sd.items() if v.dtype.is_floating_point]
        self._dst = [self.ema[k] for k in keys]
        self._src = [sd[k] for k in keys]  # the live tensors: the optimizer updates them in place
        self._other = [(self.ema[k], v) for k, v in sd.items() if not v.dtype.is_floating_point]

    @torch.no_grad()
    def update(self, step: int) -> None:
        d = min(self.cfg.ema_decay, (1 + step) / (10 + step))
        if self.cfg.fast_step:
            torch._foreach_lerp_(self._dst, self._src, 1 - d)
            for e, v in self._other:
                e.copy_(v)
            return
        for k, v in self.model.state_dict().items():
            if v.dtype.is_floating_point:
                self.ema[k].mul_(d).add_(v.detach(), alpha=1 - d)
            else:
                self.ema[k].copy_(v)
