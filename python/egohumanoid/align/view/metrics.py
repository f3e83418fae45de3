"""Image quality metrics against a ground-truth view: PSNR, SSIM (optionally masked), flicker.

SSIM follows Wang et al. 2004: 11x11 Gaussian window (sigma 1.5), K1 = 0.01, K2 = 0.03, data
range 255, computed per RGB channel and averaged; a mask restricts the
average of the SSIM map to the pixels whose whole window is inside the mask (eroded mask).
"""

from __future__ import annotations

import cv2
import numpy as np

_C1 = (0.01 * 255.0) ** 2
_C2 = (0.03 * 255.0) ** 2


def _mask(mask: np.ndarray | None, shape: tuple[int, ...]) -> np.ndarray:
    if mask is None:
        return np.ones(shape[:2], bool)
    mask = np.asarray(mask, bool)
    if mask.shape != shape[:2]:
        raise ValueError(f"mask shape {mask.shape} must equal the image's (H, W) = {shape[:2]}")
    return mask


def mse(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Mean squared error over (masked) pixels and channels, on the 0..255 scale."""
    if a.shape != b.shape:
        raise ValueError(f"images differ in shape: {a.shape} vs {b.shape}")
    m = _mask(mask, a.shape)
    if not m.any():
        return float("nan")
    d = a.astype(np.float64)[m] - b.astype(np.float64)[m]
    return float(np.mean(d * d))


def psnr(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Peak signal-to-noise ratio [dB] with peak 255; inf for identical images, nan for an empty mask."""
    e = mse(a, b, mask)
    if e != e:
        return float("nan")
    return float("inf") if e == 0 else float(10.0 * np.log10(255.0**2 / e))


def ssim_map(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-pixel SSIM (H, W), averaged over channels."""
    if a.shape != b.shape:
        raise ValueError(f"images differ in shape: {a.shape} vs {b.shape}")
    x = a.astype(np.float64)
    y = b.astype(np.float64)
    if x.ndim == 2:
        x, y = x[..., None], y[..., None]

    def blur(img):
        out = cv2.GaussianBlur(img, (11, 11), 1.5, borderType=cv2.BORDER_REFLECT)
        return out if out.ndim == 3 else out[..., None]

    mx, my = blur(x), blur(y)
    sxx = blur(x * x) - mx * mx
    syy = blur(y * y) - my * my
    sxy = blur(x * y) - mx * my
    num = (2 * mx * my + _C1) * (2 * sxy + _C2)
    den = (mx * mx + my * my + _C1) * (sxx + syy + _C2)
    return (num / den).mean(axis=2)


def ssim(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Mean SSIM; with ``mask``, over pixels whose 11x11 window lies inside the mask."""
    smap = ssim_map(a, b)
    if mask is None:
        return float(smap.mean())
    m = _mask(mask, a.shape).astype(np.uint8)
    inner = cv2.erode(m, np.ones((11, 11), np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=1).astype(bool)
    if not inner.any():
        return float("nan")
    return float(smap[inner].mean())


def flicker(frames: np.ndarray, masks: np.ndarray | None = None) -> float:
    """Mean absolute temporal difference [0..255] between consecutive frames (N, H, W, 3).

    With ``masks`` (N, H, W) only pixels inside the mask in both frames of a pair count, e.g. the
    inpainted regions, so the number measures how much generated content changes frame to frame.
    """
    frames = np.asarray(frames)
    if frames.ndim != 4 or len(frames) < 2:
        raise ValueError(f"flicker needs (N>=2, H, W, 3) frames, got shape {frames.shape}")
    d = np.abs(np.diff(frames.astype(np.int16), axis=0)).mean(axis=3)
    if masks is None:
        return float(d.mean())
    m = np.asarray(masks, bool)
    both = m[1:] & m[:-1]
    return float(d[both].mean()) if both.any() else float("nan")
