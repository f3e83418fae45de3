"""Resampling irregular streams onto a uniform grid (linear, vectorised)."""

from __future__ import annotations

import numpy as np


def uniform_grid(t: np.ndarray, rate_hz: float) -> np.ndarray:
    """Grid from t[0] to t[-1] (inclusive where it lands) at ``rate_hz``."""
    dt = 1.0 / rate_hz
    n = int(np.floor((t[-1] - t[0]) / dt + 1e-9)) + 1
    return t[0] + np.arange(n) * dt


def interp_index(t: np.ndarray, grid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Left neighbour index and fraction for linear interpolation of samples at ``t`` onto ``grid``."""
    i = np.clip(np.searchsorted(t, grid, side="right") - 1, 0, len(t) - 2)
    a = (grid - t[i]) / (t[i + 1] - t[i])
    return i, np.clip(a, 0.0, 1.0)


def lerp(x: np.ndarray, i: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Interpolate (N, ...) samples with the indices from :func:`interp_index`. NaN neighbours give NaN."""
    aa = a.reshape((-1,) + (1,) * (x.ndim - 1))
    x0 = x[i]
    out = x[i + 1]
    out -= x0
    out *= aa
    out += x0  # in place: two copies instead of five temporaries (this is the hot spot)
    return out


def valid_at(valid: np.ndarray, i: np.ndarray, a: np.ndarray) -> np.ndarray:
    """A grid sample is valid when the neighbours it draws from are valid."""
    aa = a.reshape((-1,) + (1,) * (valid.ndim - 1))
    left = valid[i] | (aa >= 1.0)
    right = valid[i + 1] | (aa <= 0.0)
    return left & right


def fill_gaps(x: np.ndarray, valid: np.ndarray, max_gap: int) -> tuple[np.ndarray, np.ndarray]:
    """Fill invalid samples of (N, ...) ``x``: linear across gaps of at most ``max_gap`` samples
    bounded by valid samples, otherwise hold the last valid sample (the first valid one before it).

    Returns the filled array and a bool mask of samples that were held rather than interpolated.
    With no valid sample at all, returns zeros and all-held.
    """
    n = len(x)
    held = np.zeros(n, dtype=bool)
    if valid.all():
        return x.copy(), held
    if not valid.any():
        return np.zeros_like(x), ~held
    idx = np.arange(n)
    prev = np.maximum.accumulate(np.where(valid, idx, -1))
    nxt = np.minimum.accumulate(np.where(valid, idx, n)[::-1])[::-1]
    inner = (~valid) & (prev >= 0) & (nxt < n) & ((nxt - prev - 1) <= max_gap)
    out = x.copy()
    src_hold = np.where(prev >= 0, prev, nxt)
    hold = (~valid) & ~inner
    out[hold] = x[src_hold[hold]]
    held[hold] = True
    if inner.any():
        p, q = prev[inner], nxt[inner]
        a = ((idx[inner] - p) / (q - p)).reshape((-1,) + (1,) * (x.ndim - 1))
        out[inner] = x[p] * (1 - a) + x[q] * a
    return out, held
