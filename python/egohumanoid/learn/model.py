"""The local VLA: one head-camera image + the instruction -> a (50, 18) action chunk.

Architecture (``ModelConfig`` sizes it):

- **Vision**: a narrow ResNet-18 topology (stem + 4 stages x 2 basic blocks, widths
  ``widths``), GroupNorm instead of BatchNorm (batch-size independent, so 1 and N processes train
  the same model), trained from scratch on the image downsampled to ``image_size``; read out by
  a spatial softmax (expected x, y per channel) plus global average pooling.
- **Language**: a hashed bag of words and bigrams (``learn.text``) embedded with an
  ``EmbeddingBag``; it modulates every vision stage by FiLM (per-channel scale and shift) and
  joins the context vector.
- **Continuous dims** (wrist deltas, delta height; quantile-normalised): a flow-matching head
  as in pi0: ``x_t = t * noise + (1 - t) * a``, target velocity ``u = noise - a``, ``t`` drawn
  from Beta(1.5, 1) scaled into [0.001, 1] (more weight on noisy times); at inference 10 Euler
  steps from pure noise at t = 1 to t = 0. The velocity network treats each step of the
  chunk as a token (temporal convolution + per-step MLP), conditioned on the context and the time
  by adaptive LayerNorm scale/shift/gate.
- **Discrete dims**: the locomotion bins get a 3-way categorical per step and dimension, the
  grippers a Bernoulli per step and hand. Flow matching would produce values between the set's
  members (a bin of 0.4, a half-closed gripper) that the controller rejects or must round, and
  rounding a continuous sample is biased near decision boundaries; a classifier gives exact
  members of the set and its probability, trains with cross-entropy, and does not need a
  normalisation of a value that has no scale.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from egohumanoid import spec
from egohumanoid.learn import kernels
from egohumanoid.learn.norm import CONTINUOUS_DIMS

NUM_CONT = len(CONTINUOUS_DIMS)
NUM_BINS = spec.LOCOMOTION.stop - spec.LOCOMOTION.start
NUM_GRIP = spec.GRIPPER.stop - spec.GRIPPER.start
BIN_VALUES = (-1.0, 0.0, 1.0)  # class k <-> bin value BIN_VALUES[k]


@dataclass(frozen=True)
class ModelConfig:
    image_size: int = 96  # the model's input side [px] (frames are resized to it)
    widths: tuple[int, ...] = (16, 32, 64, 128)  # channels of the 4 ResNet stages
    blocks_per_stage: int = 2  # basic blocks per stage (2: ResNet-18 topology)
    groups: int = 8  # GroupNorm groups
    text_buckets: int = 4096  # hashed vocabulary size
    text_max_tokens: int = 32  # word + bigram ids per instruction
    text_dim: int = 64  # instruction embedding width
    context_dim: int = 256  # fused image + text feature width
    flow_width: int = 128  # velocity network token width (one token per chunk step)
    flow_hidden: int = 256  # its per-step MLP width
    flow_blocks: int = 3  # its residual blocks
    discrete_hidden: int = 256  # hidden width of the bin / gripper heads
    flow_steps: int = 10  # Euler steps at inference (pi0: 10)
    time_beta: tuple[float, float] = (1.5, 1.0)  # Beta(a, b) of the flow time in training (pi0)
    bins_weight: float = 1.0  # loss weight of the locomotion cross-entropy
    gripper_weight: float = 1.0  # loss weight of the gripper BCE
    chunk_length: int = spec.CHUNK_LENGTH  # actions per chunk


def _gn(c: int, groups: int) -> nn.GroupNorm:
    return nn.GroupNorm(min(groups, c), c)


class _Block(nn.Module):
    fast = True  # learn.kernels (VLA.set_fast); False: the reference ops below

    def __init__(self, cin: int, cout: int, stride: int, groups: int):
        super().__init__()
        self.c1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.n1 = _gn(cout, groups)
        self.c2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.n2 = _gn(cout, groups)
        self.skip = None
        if stride != 1 or cin != cout:
            self.skip = nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False), _gn(cout, groups))

    def forward(self, x, film: tuple[torch.Tensor, torch.Tensor] | None = None):
        """film (fast path only): the stage's FiLM (scale, shift), applied to the output."""
        if self.fast:
            y = kernels.group_norm(self.c1(x), self.n1, relu=True)
            r = x if self.skip is None else kernels.group_norm(self.skip[0](x), self.skip[1], relu=False)
            return kernels.group_norm(self.c2(y), self.n2, residual=r, relu=True, film=film)
        y = F.relu(self.n1(self.c1(x)))
        y = self.n2(self.c2(y))
        return F.relu(y + (x if self.skip is None else self.skip(x)))


class VisionEncoder(nn.Module):
    """Narrow ResNet-18 with GroupNorm, FiLM after every stage, spatial-softmax + mean readout."""

    fast = True

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        w = cfg.widths
        self.stem = nn.Sequential(nn.Conv2d(3, w[0], 3, 2, 1, bias=False), _gn(w[0], cfg.groups), nn.ReLU())
        stages, cin = [], w[0]
        for i, c in enumerate(w):
            blocks = [_Block(cin, c, 1 if i == 0 else 2, cfg.groups)]
            blocks += [_Block(c, c, 1, cfg.groups) for _ in range(cfg.blocks_per_stage - 1)]
            stages.append(nn.Sequential(*blocks))
            cin = c
        self.stages = nn.ModuleList(stages)
        self.out_dim = 3 * w[-1]
        self.register_buffer("mean", torch.tensor([0.485, 0.456, 0.406]).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor([0.229, 0.224, 0.225]).view(1, 3, 1, 1), persistent=False)

    def forward(self, images_u8: torch.Tensor, film: list[tuple[torch.Tensor, torch.Tensor]]) -> torch.Tensor:
        """(B, H, W, 3) uint8 -> (B, out_dim)."""
        x = images_u8.permute(0, 3, 1, 2).float()  # channels-last strides (the convolutions' fast layout)
        if self.fast:  # (x / 255 - mean) / std as one multiply-add; the stem's norm and ReLU fused
            x = torch.addcmul(-self.mean / self.std, x, 1.0 / (255.0 * self.std))
            x = kernels.group_norm(self.stem[0](x), self.stem[1], relu=True)
        else:
            x = self.stem((x.div(255.0) - self.mean) / self.std)
        for stage, (g, b) in zip(self.stages, film):
            if self.fast:  # the FiLM fused into the stage's last normalisation
                for block in stage[:-1]:
                    x = block(x)
                x = stage[-1](x, film=(1.0 + g, b))
            else:
                x = stage(x)
                x = x * (1.0 + g[:, :, None, None]) + b[:, :, None, None]
        bsz, c, h, w_ = x.shape
        att = torch.softmax(x.reshape(bsz, c, h * w_).float(), dim=-1)
        ys = torch.linspace(-1, 1, h, device=x.device).repeat_interleave(w_)
        xs = torch.linspace(-1, 1, w_, device=x.device).repeat(h)
        kp = torch.cat([(att * xs).sum(-1), (att * ys).sum(-1)], dim=1)
        return torch.cat([kp, x.float().mean(dim=(2, 3))], dim=1)


def time_embedding(t: torch.Tensor, dim: int) -> torch.Tensor:
    """Sinusoidal features of t in [0, 1], periods from 4e-3 to 4 (as pi0)."""
    half = dim // 2
    frac = torch.linspace(0.0, 1.0, half, device=t.device)
    period = 4e-3 * (4.0 / 4e-3) ** frac
    ang = t[:, None] * (2 * math.pi / period)[None]
    return torch.cat([torch.sin(ang), torch.cos(ang)], dim=1)


class _AdaBlock(nn.Module):
    """Per-step tokens: adaptive LayerNorm (scale, shift, gate from the condition), a depthwise
    temporal convolution (neighbouring steps of the chunk) and a per-step MLP, both residual."""

    fast = True

    def __init__(self, width: int, cond: int, hidden: int):
        super().__init__()
        self.norm1 = nn.LayerNorm(width, elementwise_affine=False)
        self.norm2 = nn.LayerNorm(width, elementwise_affine=False)
        self.mod = nn.Linear(cond, 6 * width)
        self.conv = nn.Conv1d(width, width, 5, padding=2, groups=width)
        self.fc1 = nn.Linear(width, hidden)
        self.fc2 = nn.Linear(hidden, width)
        nn.init.zeros_(self.mod.weight)
        nn.init.zeros_(self.mod.bias)

    def forward(self, h, c):  # h (B, L, W), c (B, cond)
        return self.modulated(h, self.mod(c))

    def modulated(self, h, mod):  # mod (B, 6 W): this block's self.mod(c), computed ahead
        s1, b1, g1, s2, b2, g2 = (m[:, None] for m in mod.chunk(6, dim=1))
        if self.fast:
            y = torch.addcmul(b1, self.norm1(h), 1 + s1)
            h = torch.addcmul(h, 1 + g1, kernels.temporal_conv(y, self.conv))
            y = torch.addcmul(b2, self.norm2(h), 1 + s2)
            return torch.addcmul(h, 1 + g2, kernels.token_linear(F.silu(kernels.token_linear(y, self.fc1)), self.fc2))
        y = self.norm1(h) * (1 + s1) + b1
        h = h + (1 + g1) * self.conv(y.transpose(1, 2)).transpose(1, 2)
        y = self.norm2(h) * (1 + s2) + b2
        return h + (1 + g2) * self.fc2(F.silu(self.fc1(y)))


class VelocityNet(nn.Module):
    """v(x_t, t | context) over the (chunk, NUM_CONT) normalised continuous actions, one token per step."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        w = cfg.flow_width
        self.inp = nn.Linear(NUM_CONT, w)
        self.pos = nn.Parameter(torch.randn(cfg.chunk_length, w) * 0.02)
        self.cond = nn.Sequential(nn.Linear(cfg.context_dim + 64, cfg.context_dim), nn.SiLU())
        self.blocks = nn.ModuleList(_AdaBlock(w, cfg.context_dim, cfg.flow_hidden) for _ in range(cfg.flow_blocks))
        self.out_norm = nn.LayerNorm(w)
        self.out = nn.Linear(w, NUM_CONT)

    def forward(self, x_t, t, ctx):
        return self.forward_modulated(x_t, self.modulations(t, ctx))

    def modulations(self, t, ctx) -> list[torch.Tensor]:
        """Each block's adaptive-norm parameters (B, 6 W) for flow times ``t`` (B,) and contexts (B, C):
        they do not depend on x_t, so inference computes them for all its Euler steps in one batch."""
        c = self.cond(torch.cat([ctx, time_embedding(t, 64)], dim=1))
        return [b.mod(c) for b in self.blocks]

    def forward_modulated(self, x_t, mods: list[torch.Tensor]):
        h = self.inp(x_t) + self.pos
        for b, m in zip(self.blocks, mods):
            h = b.modulated(h, m)
        return self.out(self.out_norm(h))


class VLA(nn.Module):
    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.cfg = cfg
        self.text = nn.EmbeddingBag(cfg.text_buckets, cfg.text_dim, mode="mean", padding_idx=0)
        self.film = nn.Linear(cfg.text_dim, 2 * sum(cfg.widths))
        nn.init.zeros_(self.film.weight)
        nn.init.zeros_(self.film.bias)
        self.vision = VisionEncoder(cfg)
        self.fuse = nn.Sequential(
            nn.Linear(self.vision.out_dim + cfg.text_dim, cfg.context_dim),
            nn.SiLU(),
            nn.Linear(cfg.context_dim, cfg.context_dim),
            nn.SiLU(),
        )
        self.velocity = VelocityNet(cfg)
        chunk_length = cfg.chunk_length
        self.discrete = nn.Sequential(
            nn.Linear(cfg.context_dim, cfg.discrete_hidden),
            nn.SiLU(),
            nn.Linear(cfg.discrete_hidden, chunk_length * (NUM_BINS * 3 + NUM_GRIP)),
        )

    def set_fast(self, fast: bool) -> VLA:
        """Run the training step's fast kernels (learn/kernels.py; the default) or the reference
        ops (the code before them; ``egohumanoid bench train`` measures both). Same parameters,
        same maths: the two agree to float rounding."""
        for m in self.modules():
            if hasattr(type(m), "fast"):
                m.fast = bool(fast)
        return self

    # -- parts (the benchmark times each) --
    def embed_text(self, tokens: torch.Tensor) -> torch.Tensor:
        return self.text(tokens)

    def context(self, images_u8: torch.Tensor, text_emb: torch.Tensor) -> torch.Tensor:
        gb = self.film(text_emb)
        film, k = [], 0
        for c in self.cfg.widths:
            film.append((gb[:, k : k + c], gb[:, k + c : k + 2 * c]))
            k += 2 * c
        v = self.vision(images_u8, film)
        return self.fuse(torch.cat([v, text_emb], dim=1))

    def discrete_logits(self, ctx: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        chunk_length = self.cfg.chunk_length
        out = self.discrete(ctx)
        bins = out[:, : chunk_length * NUM_BINS * 3].view(-1, chunk_length, NUM_BINS, 3)
        grip = out[:, chunk_length * NUM_BINS * 3 :].view(-1, chunk_length, NUM_GRIP)
        return bins, grip

    # -- training --
    def forward(self, *args):
        """The training loss (``loss``): DistributedDataParallel wraps ``forward``."""
        return self.loss(*args)

    def loss(self, images_u8, tokens, cont, bins_cls, grip, mask, noise, t) -> tuple[torch.Tensor, dict]:
        """Per-batch mean of per-sample losses (each sample averaged over its valid steps).

        cont (B, L, C) normalised continuous actions; bins_cls (B, L, 3) int64 class ids; grip
        (B, L, 2) float 0/1; mask (B, L) 1 on real steps, 0 on padding; noise (B, L, C) ~ N(0, 1);
        t (B,) flow times. Returns the loss and its parts (detached floats).
        """
        ctx = self.context(images_u8, self.embed_text(tokens))
        tt = t[:, None, None]
        x_t = tt * noise + (1 - tt) * cont
        v = self.velocity(x_t, t, ctx)
        m = mask.float()
        valid = m.sum(1).clamp(min=1.0)
        flow = (((v.float() - (noise - cont)) ** 2).mean(-1) * m).sum(1) / valid
        bl, gl = self.discrete_logits(ctx)
        ce = F.cross_entropy(bl.float().reshape(-1, 3), bins_cls.reshape(-1), reduction="none").view(bins_cls.shape)
        ce = (ce.mean(-1) * m).sum(1) / valid
        bce = F.binary_cross_entropy_with_logits(gl.float(), grip, reduction="none")
        bce = (bce.mean(-1) * m).sum(1) / valid
        per = flow + self.cfg.bins_weight * ce + self.cfg.gripper_weight * bce
        parts = {
            "flow": float(flow.detach().mean()),
            "bins": float(ce.detach().mean()),
            "gripper": float(bce.detach().mean()),
        }
        return per.mean(), parts

    # -- inference --
    @torch.no_grad()
    def sample_continuous(self, ctx: torch.Tensor, noise: torch.Tensor, steps: int | None = None) -> torch.Tensor:
        """Euler integration of the learned velocity from t = 1 (noise) to t = 0."""
        n = steps or self.cfg.flow_steps
        x, dt, b = noise, -1.0 / n, noise.shape[0]
        # t_k = 1 + k dt, accumulated as the Euler loop steps it; the conditioning of all n steps in one batch
        ts = torch.cumsum(torch.cat([torch.ones(1), torch.full((n - 1,), dt)]), 0).to(x.device)
        mods = self.velocity.modulations(ts.repeat_interleave(b), ctx.repeat(n, 1))
        for k in range(n):
            x = x + dt * self.velocity.forward_modulated(x, [m[k * b : (k + 1) * b] for m in mods])
        return x

    @staticmethod
    def decode_discrete(bins_logits: torch.Tensor, grip_logits: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Most likely class per step: bins in {-1, 0, 1}, grippers in {0, 1}."""
        values = torch.tensor(BIN_VALUES, device=bins_logits.device)
        return values[bins_logits.argmax(-1)], (grip_logits > 0).float()


def sample_time(generator: torch.Generator, n: int, beta: tuple[float, float]) -> torch.Tensor:
    """pi0's flow time: Beta(a, 1) * 0.999 + 0.001, drawn from ``generator`` (deterministic per seed).

    Beta(a, 1) has the closed-form inverse CDF u^(1/a), so a seeded generator is enough (torch's
    Beta distribution samples from the global RNG). pi0 uses a = 1.5; b != 1 is rejected.
    """
    a, b = beta
    if b != 1.0:
        raise ValueError(f"time_beta {beta}: only Beta(a, 1) is supported (inverse CDF u^(1/a)); pi0 uses (1.5, 1)")
    u = torch.rand(n, generator=generator)
    return u.pow(1.0 / a) * 0.999 + 0.001
