"""Image augmentation for training: a random shift and a colour jitter, seeded by (seed, step).

Why: every trial (a demonstration's or an evaluation's) jitters the head camera (+-1 cm, +-2 deg of
pitch: tasks/config.py ``camera_pos_jitter_m``, ``camera_pitch_jitter_deg``), and a policy trained on exactly one camera pose reads the stop from a few pixels.
The recipe is DrQ's / Diffusion Policy's random shift (pad by ``shift_px`` with the edge pixels,
crop back at a random offset: at 96 px and a 70 deg vertical field of view, 2 deg of pitch is
~2.7 px) plus brightness / contrast / saturation jitter as LeRobot's and Diffusion Policy's
image transforms. The draws are a function of ``(seed, step)``, so a resumed run repeats the
uninterrupted one; every sample of a batch gets its own draw. Inference never augments.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch


@dataclass(frozen=True)
class AugmentConfig:
    shift_px: int = 4  # max random shift per axis [px at the model's input size]; 0 = off
    brightness: float = 0.15  # multiplicative factor drawn from [1 - b, 1 + b]; 0 = off
    contrast: float = 0.15  # blend with the image's mean grey, factor from [1 - c, 1 + c]; 0 = off
    saturation: float = 0.15  # blend with the pixel's grey, factor from [1 - s, 1 + s]; 0 = off

    def __post_init__(self):
        if self.shift_px < 0:
            raise ValueError(f"augment.shift_px must be >= 0, got {self.shift_px}")
        for k in ("brightness", "contrast", "saturation"):
            v = getattr(self, k)
            if not 0.0 <= v < 1.0:
                raise ValueError(f"augment.{k} must be in [0, 1), got {v}")

    @property
    def enabled(self) -> bool:
        return self.shift_px > 0 or self.brightness > 0 or self.contrast > 0 or self.saturation > 0


def generator(seed: int, step: int) -> torch.Generator:
    return torch.Generator().manual_seed(int(np.random.default_rng([seed, step, 11]).integers(2**62)))


def augment(
    images: torch.Tensor, cfg: AugmentConfig, g: torch.Generator, first: int = 0, total: int | None = None
) -> torch.Tensor:
    """(N, H, W, 3) uint8 -> (N, H, W, 3) uint8, each sample shifted and colour-jittered. The draws are
    made for ``total`` samples (default N) and samples ``first .. first + N`` take theirs: the processes
    of a distributed run augment their slices of the global batch as one process would."""
    if not cfg.enabled or len(images) == 0:
        return images
    n, h, w, _ = images.shape
    total = n if total is None else int(total)
    sl = slice(first, first + n)
    off_all = torch.randint(0, 2 * cfg.shift_px + 1, (total, 2), generator=g)
    fac_all = torch.rand(total, 3, generator=g) * 2 - 1
    out = images
    if cfg.shift_px > 0:
        p = cfg.shift_px
        x = images.permute(0, 3, 1, 2).float()
        x = torch.nn.functional.pad(x, (p, p, p, p), mode="replicate")
        off = off_all[sl]
        x = torch.stack([x[i, :, off[i, 0] : off[i, 0] + h, off[i, 1] : off[i, 1] + w] for i in range(n)])
        out = x.permute(0, 2, 3, 1)
    x = out.float()

    fac = 1.0 + fac_all[sl] * torch.tensor([cfg.brightness, cfg.contrast, cfg.saturation])
    fb, fc, fs = (fac[:, k].view(n, 1, 1, 1) for k in range(3))
    x = x * fb
    grey = (x * torch.tensor([0.299, 0.587, 0.114])).sum(-1, keepdim=True)
    x = grey.mean(dim=(1, 2, 3), keepdim=True) + (x - grey.mean(dim=(1, 2, 3), keepdim=True)) * fc
    grey = (x * torch.tensor([0.299, 0.587, 0.114])).sum(-1, keepdim=True)
    x = grey + (x - grey) * fs
    # contiguous (N, H, W, 3): the model's fast path reads channels-last input (learn/kernels.py)
    return x.round_().clamp_(0, 255).to(torch.uint8).contiguous()
