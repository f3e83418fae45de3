"""Training-image augmentation (learn/augment.py): shifts and colour jitter, seeded by (seed, step)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from egohumanoid.learn.augment import AugmentConfig, augment, generator


def _images(n=6, s=24):
    rng = np.random.default_rng(0)
    return torch.from_numpy(rng.integers(0, 256, (n, s, s, 3), dtype=np.uint8))


def test_shift_only_moves_pixels_by_at_most_shift_px():
    x = _images()
    cfg = AugmentConfig(shift_px=3, brightness=0, contrast=0, saturation=0)
    y = augment(x, cfg, generator(0, 5))
    assert y.dtype == torch.uint8 and y.shape == x.shape
    p = 3
    pad = torch.nn.functional.pad(x.permute(0, 3, 1, 2).float(), (p, p, p, p), mode="replicate")
    for i in range(len(x)):  # each output is a crop of the edge-padded input at some offset within +-3
        hits = [
            (dy, dx)
            for dy in range(2 * p + 1)
            for dx in range(2 * p + 1)
            if torch.equal(pad[i, :, dy : dy + 24, dx : dx + 24].permute(1, 2, 0).to(torch.uint8), y[i])
        ]
        assert hits
    assert not all(torch.equal(x[i], y[i]) for i in range(len(x)))  # some sample moved


def test_same_seed_and_step_same_draws_and_slices_match_the_whole_batch():
    x = _images(8)
    cfg = AugmentConfig()
    a = augment(x, cfg, generator(3, 7))
    assert torch.equal(a, augment(x, cfg, generator(3, 7)))
    assert not torch.equal(a, augment(x, cfg, generator(3, 8)))
    # two processes of a distributed run: each augments its half of the global batch as one process would
    lo = augment(x[:4], cfg, generator(3, 7), first=0, total=8)
    hi = augment(x[4:], cfg, generator(3, 7), first=4, total=8)
    assert torch.equal(torch.cat([lo, hi]), a)


def test_colour_jitter_keeps_a_grey_image_grey_and_bounded():
    x = torch.full((4, 8, 8, 3), 100, dtype=torch.uint8)
    y = augment(x, AugmentConfig(shift_px=0, brightness=0.2, contrast=0.2, saturation=0.2), generator(0, 0))
    v = y.float()
    assert torch.all((v - v[..., :1]).abs() <= 1)  # saturation of grey is grey
    assert torch.all((v >= 80 - 1) & (v <= 120 + 1))  # brightness within +-20 %


def test_off_is_the_identity_and_bad_values_are_refused():
    x = _images()
    assert augment(x, AugmentConfig(0, 0, 0, 0), generator(0, 0)) is x
    with pytest.raises(ValueError, match="shift_px"):
        AugmentConfig(shift_px=-1)
    with pytest.raises(ValueError, match="brightness"):
        AugmentConfig(brightness=1.5)
