"""Inpainting, feathered paste-back, temporal consistency, and the image metrics."""

import numpy as np
import pytest

from egohumanoid.align.view import (
    OpenCVInpainter,
    ProviderUnavailable,
    SD2Inpainter,
    TemporalConsistency,
    flicker,
    paste_back,
    psnr,
    ssim,
)
from egohumanoid.align.view.metrics import mse


def _scene(seed=0, h=96, w=96):
    rng = np.random.default_rng(seed)
    img = np.zeros((h, w, 3), np.uint8)
    y, x = np.mgrid[0:h, 0:w]
    img[..., 0] = (128 + 100 * np.sin(x / 9.0)).astype(np.uint8)
    img[..., 1] = (128 + 100 * np.cos(y / 7.0)).astype(np.uint8)
    img[..., 2] = (128 + 60 * np.sin((x + y) / 11.0) + rng.integers(-8, 9, (h, w))).astype(np.uint8)
    hole = np.zeros((h, w), bool)
    hole[30:50, 20:45] = True
    hole[80:, :] = True
    return img, hole


@pytest.mark.parametrize("method", ["telea", "ns"])
def test_opencv_fills_holes_and_keeps_known_pixels(method):
    img, hole = _scene()
    warped = img.copy()
    warped[hole] = 0
    gen = OpenCVInpainter(method, 3).fill([warped], [hole])[0]
    out = paste_back(warped, hole, gen, feather_px=4, base=gen)
    np.testing.assert_array_equal(out[~hole], warped[~hole])
    # the fill continues smooth channels far better than leaving black holes
    assert psnr(out, img, hole) > psnr(warped, img, hole) + 10


@pytest.mark.parametrize("levels", [1, 2])
def test_the_pyramid_fill_is_as_close_as_the_full_resolution_one(levels):
    """Filling at 1/2^L resolution keeps every known pixel, takes no colour from the holes' content,
    and continues the smooth channels about as well as the full-resolution fill (PSNR in the holes
    within 1 dB on average, 2 dB at worst), over random masks
    (the pipeline's default: config/view.yaml inpaint.pyramid_levels)."""
    rng = np.random.default_rng(levels)
    diffs = []
    for seed in range(6):
        img, hole = _scene(seed, h=int(rng.integers(60, 140)), w=int(rng.integers(60, 140)))
        hole |= _random_mask(rng, *hole.shape, "blobs")
        warped = img.copy()
        warped[hole] = rng.integers(0, 256, (int(hole.sum()), 3), dtype=np.uint8)  # garbage in the holes
        full = OpenCVInpainter("telea", 3).fill([warped], [hole])[0]
        pyr = OpenCVInpainter("telea", 3, pyramid_levels=levels).fill([warped], [hole])[0]
        np.testing.assert_array_equal(pyr[~hole], warped[~hole])
        diffs.append(psnr(pyr, img, hole) - psnr(full, img, hole))
        other = warped.copy()
        other[hole] = 255 - other[hole]  # other garbage: the fill must not see it
        np.testing.assert_array_equal(OpenCVInpainter("telea", 3, pyramid_levels=levels).fill([other], [hole])[0], pyr)
    assert np.mean(diffs) > -1.0 and min(diffs) > -2.0, diffs
    # level 0 is cv2.inpaint itself; a frame too small for a level is filled at full resolution
    img, hole = _scene()
    np.testing.assert_array_equal(
        OpenCVInpainter("telea", 3, 0).fill([img], [hole])[0], OpenCVInpainter("telea", 3).fill([img], [hole])[0]
    )
    small, small_hole = img[:12, :12].copy(), hole[:12, :12].copy()
    small_hole[2:6, 2:6] = True
    np.testing.assert_array_equal(
        OpenCVInpainter("telea", 3, 2).fill([small], [small_hole])[0],
        OpenCVInpainter("telea", 3, 0).fill([small], [small_hole])[0],
    )
    for bad in (-1, 1.5, 9):
        with pytest.raises(ValueError, match="pyramid_levels"):
            OpenCVInpainter("telea", 3, bad)


@pytest.mark.parametrize("feather", [0.0, 2.0, 6.0])
def test_paste_back_leaves_known_pixels_untouched_bit_for_bit(feather):
    img, hole = _scene(1)
    rng = np.random.default_rng(5)
    generated = rng.integers(0, 256, img.shape, dtype=np.uint8)  # a generator that changes everything
    out = paste_back(img, hole, generated, feather_px=feather)
    np.testing.assert_array_equal(out[~hole], img[~hole])
    if feather == 0:
        np.testing.assert_array_equal(out[hole], generated[hole])


def test_feathering_blends_from_the_rim_inwards():
    img, hole = _scene(2)
    generated = np.full_like(img, 255)
    base = np.zeros_like(img)
    out = paste_back(img, hole, generated, feather_px=8, base=base)
    # deep inside the 20x25 hole (>= 8 px from its rim) only the generator is left
    assert (out[40, 32] == 255).all()
    # one pixel inside the rim the generator is mostly blended out
    assert out[30, 32].max() < 80
    # and the weight grows monotonically towards the middle
    col = out[30:41, 32, 0].astype(int)
    assert (np.diff(col) >= 0).all()


def test_temporal_consistency_mixes_only_persistent_holes():
    img, hole = _scene(3)
    tc = TemporalConsistency(alpha=0.5)
    a = img.copy()
    b = img.copy()
    b[hole] = np.clip(b[hole].astype(int) + 40, 0, 255).astype(np.uint8)  # hole content flickers
    b[~hole] = 7  # known pixels changed too
    out_a = tc(a, hole)
    out_b = tc(b, hole)
    np.testing.assert_array_equal(out_a, a)
    np.testing.assert_array_equal(out_b[~hole], b[~hole])  # known pixels untouched
    d_raw = np.abs(b[hole].astype(int) - a[hole]).mean()
    d_tc = np.abs(out_b[hole].astype(int) - out_a[hole]).mean()
    assert d_tc < 0.6 * d_raw
    with pytest.raises(ValueError):
        TemporalConsistency(alpha=0.0)


def test_sd2_without_diffusers_or_weights_is_unavailable_with_a_reason(tmp_path, monkeypatch):
    monkeypatch.delenv("EGOHUMANOID_SD2_INPAINT", raising=False)
    with pytest.raises(ProviderUnavailable, match="diffusers|weights"):
        SD2Inpainter(model_path=str(tmp_path / "missing"))


def test_sd2_real_pipeline_when_installed():
    pytest.importorskip("diffusers", reason="optional: diffusers not installed (SD2 inpainting is optional)")
    import os

    path = os.environ.get("EGOHUMANOID_SD2_INPAINT")
    if not path or not os.path.isdir(path):
        pytest.skip("optional: EGOHUMANOID_SD2_INPAINT does not point at local SD2 inpainting weights")
    img, hole = _scene(4, 64, 64)
    gen = SD2Inpainter(path, steps=2).fill([img], [hole])[0]
    assert gen.shape == img.shape and gen.dtype == np.uint8


# ---------------------------------------------------------------------------------------------
# metrics


def test_psnr_known_values():
    a = np.zeros((10, 10, 3), np.uint8)
    b = a.copy()
    assert psnr(a, b) == float("inf")
    b[:] = 10  # MSE = 100 -> 10 log10(255^2 / 100)
    assert psnr(a, b) == pytest.approx(10 * np.log10(255**2 / 100))
    mask = np.zeros((10, 10), bool)
    mask[:5] = True
    b[5:] = 0
    assert mse(a, b, mask) == pytest.approx(100.0)
    assert mse(a, b, ~mask) == 0.0
    assert np.isnan(psnr(a, b, np.zeros((10, 10), bool)))


def test_ssim_properties():
    img, _ = _scene(6, 64, 64)
    rng = np.random.default_rng(0)
    assert ssim(img, img) == pytest.approx(1.0)
    noisy1 = np.clip(img + rng.normal(0, 10, img.shape), 0, 255).astype(np.uint8)
    noisy2 = np.clip(img + rng.normal(0, 40, img.shape), 0, 255).astype(np.uint8)
    s1, s2 = ssim(img, noisy1), ssim(img, noisy2)
    assert 1.0 > s1 > s2 > 0.0
    assert ssim(noisy1, img) == pytest.approx(s1)  # symmetric
    # a constant brightness offset keeps structure: SSIM = luminance term only, computable exactly
    flat = np.full((64, 64, 3), 100, np.uint8)
    shifted = np.full((64, 64, 3), 120, np.uint8)
    c1 = (0.01 * 255) ** 2
    assert ssim(flat, shifted) == pytest.approx((2 * 100 * 120 + c1) / (100**2 + 120**2 + c1), rel=1e-6)
    # masked SSIM uses only windows inside the mask
    mask = np.zeros((64, 64), bool)
    mask[:, :32] = True
    half = img.copy()
    half[:, 40:] = 0
    assert ssim(img, half, mask) == pytest.approx(1.0)


def test_flicker():
    frames = np.zeros((3, 4, 4, 3), np.uint8)
    frames[1] = 10
    frames[2] = 10
    assert flicker(frames) == pytest.approx(5.0)
    masks = np.zeros((3, 4, 4), bool)
    masks[1:, :2] = True
    assert flicker(frames, masks) == pytest.approx(0.0)  # only the pair (1, 2) counts: no change


def _random_mask(rng, h, w, kind):
    import cv2

    if kind == "empty":
        return np.zeros((h, w), bool)
    if kind == "full":
        return np.ones((h, w), bool)
    if kind == "pixels":
        return rng.random((h, w)) < 0.05
    m = np.zeros((h, w), np.uint8)
    for _ in range(int(rng.integers(1, 6))):
        cv2.ellipse(
            m,
            (int(rng.integers(w)), int(rng.integers(h))),
            (int(rng.integers(1, w // 3)), int(rng.integers(1, h // 3))),
            float(rng.uniform(0, 180)),
            0,
            360,
            1,
            -1,
        )
    m[-int(rng.integers(0, h // 4)) or h :] = 1  # a band at the bottom, like a lowered camera's
    return m.astype(bool)


@pytest.mark.parametrize("kind", ["empty", "full", "pixels", "blobs", "blobs2"])
@pytest.mark.parametrize("seed", [0, 1])
def test_paste_back_on_random_masks_changes_only_holes_and_blends_within_bounds(kind, seed):
    rng = np.random.default_rng(seed)
    h, w = int(rng.integers(40, 120)), int(rng.integers(40, 120))
    known = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    hole = _random_mask(rng, h, w, kind)
    generated = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    base = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    for feather in (0.0, 1.0, 3.5, 10.0):
        out = paste_back(known, hole, generated, feather, base=base)
        np.testing.assert_array_equal(out[~hole], known[~hole])
        lo = np.minimum(generated, base).astype(int) - 1
        hi = np.maximum(generated, base).astype(int) + 1
        assert ((out[hole] >= lo[hole]) & (out[hole] <= hi[hole])).all()  # a blend of the two, nothing else
        if feather == 0:
            np.testing.assert_array_equal(out[hole], generated[hole])
    # default base (Telea of the known pixels) too
    np.testing.assert_array_equal(paste_back(known, hole, generated, 4.0)[~hole], known[~hole])


def test_pipeline_keeps_every_reprojected_pixel_with_and_without_temporal_option():
    import dataclasses

    from egohumanoid.align.view import align_view, load_view_config

    rng = np.random.default_rng(3)
    cfg = load_view_config()
    frames = [rng.integers(0, 256, (90, 160, 3), dtype=np.uint8) for _ in range(4)]
    depths = [
        np.where(rng.random((90, 160)) < 0.1, 0.0, rng.uniform(1.0, 4.0, (90, 160))).astype(np.float32)
        for _ in range(4)
    ]
    for temporal in (False, True):
        c = dataclasses.replace(cfg, inpaint=dataclasses.replace(cfg.inpaint, temporal=temporal))
        res = align_view(frames, depths, c, details=True)
        assert (~res.valid).any()
        for i in range(4):
            np.testing.assert_array_equal(res.images[i][res.valid[i]], res.reprojected[i][res.valid[i]])
