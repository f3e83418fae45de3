"""Batched SO(3)/SE(3) helpers (numpy over all frames; scipy's Rotation for log/exp).

Rotations are (..., 3, 3) matrices; rotation vectors (..., 3) [rad]; poses (..., 4, 4) homogeneous.
The tangent-space Savitzky-Golay filter never averages quaternions: each output rotation R_i is
smoothed as R_i exp(sum_k c_k log(R_i^T R_k)) over its window, with the reference R_i local to
the window, so the tangent coordinates stay small and far from the log's cut at pi.

Ends of a series: the first and last ``window // 2`` samples have no centred window. scipy's mode
'interp' evaluates the order-3 fit off-centre there: at the very first sample (window 11) the
noise is 1.95x the centre's. These samples instead get a straight line fitted to the same window
(EDGE_ORDER): 1.24x, exact for constant velocity. This matters: the first pose of an episode is
where integrated deltas start from (tested in tests/python/align/test_align_filters.py).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.signal import savgol_coeffs, savgol_filter
from scipy.spatial.transform import Rotation


def so3_log(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 3) rotation vectors [rad], |w| <= pi."""
    R = np.asarray(R, dtype=np.float64)
    flat = R.reshape(-1, 3, 3)
    if flat.shape[0] == 0:
        return np.zeros(R.shape[:-2] + (3,))
    return Rotation.from_matrix(flat).as_rotvec().reshape(R.shape[:-2] + (3,))


def so3_exp(w: np.ndarray) -> np.ndarray:
    """(..., 3) rotation vectors [rad] -> (..., 3, 3) rotation matrices."""
    w = np.asarray(w, dtype=np.float64)
    flat = w.reshape(-1, 3)
    if flat.shape[0] == 0:
        return np.zeros(w.shape[:-1] + (3, 3))
    return Rotation.from_rotvec(flat).as_matrix().reshape(w.shape[:-1] + (3, 3))


def rot_z(heading: np.ndarray) -> np.ndarray:
    """(N,) yaw [rad] -> (N, 3, 3) rotations about z."""
    c, s = np.cos(heading), np.sin(heading)
    R = np.zeros(np.shape(heading) + (3, 3))
    R[..., 0, 0], R[..., 0, 1] = c, -s
    R[..., 1, 0], R[..., 1, 1] = s, c
    R[..., 2, 2] = 1.0
    return R


def make_poses(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations and (..., 3) positions -> (..., 4, 4) poses."""
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T


def inv_poses(T: np.ndarray) -> np.ndarray:
    """Inverse of (..., 4, 4) rigid poses."""
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    return make_poses(Rt, -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3]))


def pose_deltas(T: np.ndarray) -> np.ndarray:
    """(N, 4, 4) poses -> (N-1, 6) deltas D_t = inv(T_t) T_(t+1) as (translation, rotation vector)."""
    D = inv_poses(T[:-1]) @ T[1:]
    return np.concatenate([D[:, :3, 3], so3_log(D[:, :3, :3])], axis=1)


def integrate_deltas(T0: np.ndarray, deltas: np.ndarray) -> np.ndarray:
    """Numpy reference integrator: T_(t+1) = T_t D_t from ``T0`` (4, 4); returns (N+1, 4, 4).

    The controller's integrator (C++, via egohumanoid.native.actions) must agree with this.
    """
    D = make_poses(so3_exp(deltas[:, 3:6]), deltas[:, :3])
    out = np.empty((len(deltas) + 1, 4, 4))
    out[0] = T0
    for i in range(len(deltas)):
        out[i + 1] = out[i] @ D[i]
    return out


#: Polynomial order of the fit at the ends of a series (see the module docstring).
EDGE_ORDER = 1


@lru_cache(maxsize=64)
def _sg_table(window: int, order: int) -> np.ndarray:
    """(window, window) table: row ``pos`` = dot coefficients of the fit over one window evaluated at
    ``pos``: order ``order`` at the centre, min(order, EDGE_ORDER) off-centre (only the ends use those)."""
    h = window // 2
    return np.stack(
        [
            savgol_coeffs(window, order if pos == h else min(order, EDGE_ORDER), pos=pos, use="dot")
            for pos in range(window)
        ]
    )


def _fit_window(n: int, window: int, order: int) -> tuple[int, int]:
    """Shrink the window (odd, > order) for short series."""
    if n >= window:
        return window, order
    w = n if n % 2 == 1 else n - 1
    return w, min(order, w - 1)


def savgol(x: np.ndarray, window: int, order: int) -> np.ndarray:
    """Savitzky-Golay smoothing along axis 0; the first and last window // 2 samples by a fit of
    order EDGE_ORDER over the first / last window (module docstring)."""
    x = np.asarray(x, dtype=np.float64)
    w, o = _fit_window(len(x), window, order)
    if w < 3:
        return x.copy()
    y = savgol_filter(x, w, o, axis=0, mode="interp")
    h = w // 2
    tab = _sg_table(w, o)
    y[:h] = np.tensordot(tab[:h], x[:w], axes=(1, 0))
    y[len(x) - h :] = np.tensordot(tab[w - h :], x[len(x) - w :], axes=(1, 0))
    return y


def smooth_rotations(R: np.ndarray, window: int, order: int, at: np.ndarray | None = None) -> np.ndarray:
    """Savitzky-Golay filter of (N, 3, 3) rotations in the SO(3) tangent space.

    Evaluated only at the indices ``at`` (default: all), so a downsampled output costs only its
    own samples. Near the ends the window is shifted and the fit evaluated off-centre, as
    scipy's mode 'interp' does for translations.
    """
    R = np.asarray(R, dtype=np.float64)
    n = len(R)
    idx = np.arange(n) if at is None else np.asarray(at, dtype=np.int64)
    w, o = _fit_window(n, window, order)
    if w < 3:
        return R[idx].copy()
    h = w // 2
    start = np.clip(idx - h, 0, n - w)
    pos = idx - start
    coeffs = _sg_table(w, o)[pos]  # (M, w)
    win = start[:, None] + np.arange(w)[None, :]  # (M, w)
    ref_t = np.swapaxes(R[idx], -1, -2)  # (M, 3, 3)
    rel = np.einsum("mij,mkjl->mkil", ref_t, R[win])  # R_i^T R_k, (M, w, 3, 3)
    tangent = np.einsum("mk,mkj->mj", coeffs, so3_log(rel))  # (M, 3)
    return R[idx] @ so3_exp(tangent)
