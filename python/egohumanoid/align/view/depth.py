"""Depth behind one interface: simulated (MuJoCo), recorded files, or the MoGe estimator.

A provider maps one frame to a metric z-depth map [m] in the frame's camera (OpenCV axes), with 0
where depth is unknown: ``provider.depth(rgb, key) -> np.ndarray (H, W) float32``. ``key`` names
the frame (a file stem such as ``"000012"``) so that recorded depth can be found.

Scale-free depth (MoGe-1's point map is affine-invariant; after its focal/shift recovery it is
defined up to one scale) is made metric by :func:`metric_scale_from_floor`: fit the floor plane
with RANSAC on the back-projected points and scale so that the camera's distance to that plane
equals the known camera height (a head-mounted camera on a standing person: 1.5-1.7 m, measured
by the VR headset's tracking). The floor is taken to be the well-supported plane, with a normal within
``max_tilt_deg`` of the expected "up" (from the camera pitch), whose points lie deepest below the
camera (table tops and seats are horizontal too, but higher); it is then refit by least squares.
Measured on the scene set (depth divided by 1.7): relative scale error < 0.1 %.
"""

from __future__ import annotations

import logging
import math
import os
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

import egohumanoid.align.view.camera as cam

log = logging.getLogger(__name__)


class ProviderUnavailable(RuntimeError):
    """An optional provider (MoGe, SD2) cannot run here; the message says what is missing."""


class DepthProvider(Protocol):
    name: str
    metric: bool  # True when the returned depth is in metres as delivered

    def depth(self, rgb: np.ndarray, key: str) -> np.ndarray: ...


# ---------------------------------------------------------------------------------------------
# Metric scale from the floor plane


def backproject(depth: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Camera-frame points (H, W, 3) [depth units] of a z-depth map."""
    h, w = depth.shape
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    x = (u - K[0, 2]) / K[0, 0]
    y = (v - K[1, 2]) / K[1, 1]
    return np.stack([x * depth, y * depth, depth], axis=-1)


def fit_floor_plane(
    points: np.ndarray,
    up_cam: np.ndarray,
    *,
    iterations: int = 500,
    inlier_rel: float = 0.01,
    max_tilt_deg: float = 15.0,
    min_support: float = 0.05,
    rel_support: float = 0.5,
    max_below: float = 0.03,
    seed: int = 0,
) -> tuple[np.ndarray, float, float]:
    """RANSAC floor plane ``n . p + c = 0`` on (N, 3) points, ``n`` pointing up (towards the camera).

    Returns ``(n, c, support)``: ``c`` is then the camera's height above the plane in the points'
    units and ``support`` the inlier fraction. Inlier tolerance is ``inlier_rel`` times the median
    point distance, so it is independent of the unknown scale. Candidates are hypotheses whose
    normal is within ``max_tilt_deg`` of ``up_cam`` and whose support is at least ``min_support``
    and ``rel_support`` times the best one's; the floor is the lowest candidate. Raises
    ValueError (never a silent wrong plane) when no candidate exists, when the plane found is
    above the camera, or when more than ``max_below`` of the points lie clearly (5 tolerances)
    below it, i.e. it is a table top with the floor hidden.
    """
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 50:
        raise ValueError(f"need at least 50 valid points to fit the floor, got {len(pts)}")
    rng = np.random.default_rng(seed)
    up = np.asarray(up_cam, dtype=np.float64) / np.linalg.norm(up_cam)
    tol = inlier_rel * float(np.median(np.linalg.norm(pts, axis=1)))
    cos_tilt = math.cos(math.radians(max_tilt_deg))
    sample = pts if len(pts) <= 5000 else pts[rng.choice(len(pts), 5000, replace=False)]
    tri = sample[rng.integers(0, len(sample), (iterations, 3))]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(n, axis=1)
    good = norm > 1e-12
    n[good] /= norm[good, None]
    n[n @ up < 0] *= -1
    c = -np.einsum("ij,ij->i", n, tri[:, 0])
    good &= (n @ up) > cos_tilt
    if not good.any():
        raise ValueError(
            f"no near-horizontal plane within {max_tilt_deg:g} deg of the pitch prior: the floor is "
            "not visible, or the camera pitch prior is wrong"
        )
    n, c = n[good], c[good]
    inlier = np.abs(sample @ n.T + c) < tol  # (samples, hypotheses)
    support = inlier.mean(axis=0)
    ok = (support >= min_support) & (support >= rel_support * support.max())
    if not ok.any():
        raise ValueError(f"no floor plane with >= {min_support:.0%} support found; is the floor visible?")
    # Among well-supported near-horizontal planes the floor is the lowest: the one whose inliers lie
    # deepest below the camera along the prior's down direction (robust to a slightly tilted
    # hypothesis, unlike the plane offset c itself).
    below = -(sample @ up)
    depth_below = (inlier * below[:, None]).sum(axis=0) / np.maximum(inlier.sum(axis=0), 1)
    lowest = np.flatnonzero(ok)[np.argmax(depth_below[ok])]
    # That hypothesis may be a slightly tilted cut through the floor (with a wrong pitch prior the
    # deepest inliers favour tilts); of the hypotheses sharing most of its inliers (the same
    # physical plane), take the best-supported one.
    share = (inlier & inlier[:, lowest : lowest + 1]).sum(axis=0) / max(int(inlier[:, lowest].sum()), 1)
    same = ok & (share >= 0.5)
    best = np.flatnonzero(same)[np.argmax(support[same])]
    n_r, c_r = n[best], c[best]
    # Least-squares refits (SVD of the centred inliers), with the tolerance halved each round so
    # wall bottoms and furniture feet near the floor drop out.
    for t in (tol, tol / 2, tol / 4):
        inl = np.abs(pts @ n_r + c_r) < t
        if inl.sum() < 3:
            break
        q = pts[inl]
        centre = q.mean(axis=0)
        _, _, vt = np.linalg.svd(q - centre, full_matrices=False)
        n_r = vt[-1] * (1.0 if vt[-1] @ up > 0 else -1.0)
        c_r = -float(n_r @ centre)
    if c_r <= 0:
        raise ValueError(
            "the only well-supported horizontal plane is above the camera (a ceiling?): the floor "
            "is not visible, or the camera pitch prior is wrong"
        )
    # Nothing real lies below the floor: a sizeable share of points well under the chosen plane
    # means it is a table top or seat and the floor itself was hidden or too poorly supported.
    below = float(np.mean(pts @ n_r + c_r < -5.0 * tol))
    if below > max_below:
        raise ValueError(
            f"{below:.0%} of the points lie below the fitted floor plane: it is not the floor "
            "(a table top or seat?); the floor is hidden or too small in this frame, so its "
            "metric scale cannot be recovered"
        )
    return n_r, c_r, float(inl.mean())


def metric_scale_from_floor(
    depth: np.ndarray,
    K: np.ndarray,
    camera_height_m: float,
    pitch_down_rad: float,
    valid: np.ndarray | None = None,
    **ransac,
) -> float:
    """Factor ``s`` such that ``s * depth`` is metric, from the known camera height [m]."""
    if camera_height_m <= 0:
        raise ValueError(f"camera_height_m must be positive, got {camera_height_m}")
    d = np.asarray(depth, dtype=np.float64)
    ok = np.isfinite(d) & (d > 0) if valid is None else (np.asarray(valid, bool) & np.isfinite(d) & (d > 0))
    pts = backproject(np.where(ok, d, 0.0), K)[ok]
    up = -cam.down_in_camera(pitch_down_rad)
    _, c, _ = fit_floor_plane(pts, up, **ransac)
    if c <= 0:
        raise ValueError("fitted floor plane is not below the camera")
    return camera_height_m / c


# ---------------------------------------------------------------------------------------------
# Providers


class SimDepth:
    """Ground-truth z-depth rendered by MuJoCo: frames come with their depth (see scenes.py).

    ``frames`` maps a key to the depth map rendered with that frame.
    """

    name = "sim"
    metric = True

    def __init__(self, frames: dict[str, np.ndarray]):
        self._frames = frames

    def depth(self, rgb: np.ndarray, key: str) -> np.ndarray:
        if key not in self._frames:
            raise KeyError(f"sim depth has no frame '{key}' (known: {len(self._frames)} frames)")
        d = self._frames[key]
        if d.shape != rgb.shape[:2]:
            raise ValueError(f"sim depth for '{key}' is {d.shape}, image is {rgb.shape[:2]}")
        return d


class FileDepth:
    """Recorded metric depth, one file per frame in ``directory``: ``<key>.npy`` (float, metres,
    times ``scale``), ``<key>.png`` / ``<key>.tiff`` 16-bit (millimetres unless ``scale`` says
    otherwise: metres = value * scale, default 0.001), or a float32 ``<key>.tiff`` (metres)."""

    name = "file"
    metric = True

    def __init__(self, directory: str | Path, scale: float | None = None):
        self.directory = Path(directory)
        if not self.directory.is_dir():
            raise FileNotFoundError(f"depth directory {self.directory} does not exist")
        self.scale = scale

    def depth(self, rgb: np.ndarray, key: str) -> np.ndarray:
        for ext in (".npy", ".png", ".tiff", ".tif"):
            p = self.directory / f"{key}{ext}"
            if p.exists():
                break
        else:
            raise FileNotFoundError(
                f"no depth file for frame '{key}' in {self.directory} (expected <key>.npy, .png or .tiff)"
            )
        if p.suffix == ".npy":
            d = np.load(p).astype(np.float32) * np.float32(1.0 if self.scale is None else self.scale)
        else:
            raw = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
            if raw is None or raw.ndim != 2:
                raise ValueError(f"{p}: expected a single-channel depth image (16-bit millimetres or float metres)")
            if raw.dtype in (np.float32, np.float64):  # float TIFF: metres already
                d = raw.astype(np.float32) * np.float32(1.0 if self.scale is None else self.scale)
            elif raw.dtype in (np.uint16, np.int32):
                d = raw.astype(np.float32) * np.float32(0.001 if self.scale is None else self.scale)
            else:
                raise ValueError(
                    f"{p}: {raw.dtype} depth cannot hold metric depth; write 16-bit millimetres or float32 metres"
                )
        if d.shape != rgb.shape[:2]:
            d = cv2.resize(d, (rgb.shape[1], rgb.shape[0]), interpolation=cv2.INTER_NEAREST)
        return d


class MoGeDepth:
    """MoGe (Wang et al. 2025) point-map estimation, made metric with the floor-plane scale.

    Follows the paper: inference at 720x1280 (that many pixels at the frame's aspect ratio), depth bilinearly upsampled to the input size, MoGe's
    validity mask applied. Weights are loaded from a local path (``weights`` or the env var
    ``EGOHUMANOID_MOGE_WEIGHTS``); nothing is downloaded.
    """

    name = "moge"
    metric = True

    def __init__(
        self,
        K: np.ndarray,
        camera_height_m: float,
        pitch_down_rad: float,
        weights: str | None = None,
        device: str = "cpu",
        infer_hw: tuple[int, int] = (720, 1280),
    ):
        try:
            import torch
            from moge.model.v1 import MoGeModel
        except ImportError as e:
            raise ProviderUnavailable(
                f"MoGe depth needs the 'moge' package (pip install from github.com/microsoft/MoGe): {e}"
            ) from e
        path = weights or os.environ.get("EGOHUMANOID_MOGE_WEIGHTS")
        if not path or not Path(path).exists():
            raise ProviderUnavailable(
                "MoGe weights not found: set depth.moge_weights in config/view.yaml "
                "or EGOHUMANOID_MOGE_WEIGHTS to a local model.pt / model folder"
            )
        self._torch = torch
        self.model = MoGeModel.from_pretrained(path).to(device).eval()
        self.device = device
        self.K = np.asarray(K, dtype=np.float64)
        self.camera_height_m = camera_height_m
        self.pitch_down_rad = pitch_down_rad
        self.infer_hw = infer_hw

    def depth(self, rgb: np.ndarray, key: str) -> np.ndarray:
        torch = self._torch
        h, w = rgb.shape[:2]
        # The paper's 720x1280 pixel budget, at the frame's own aspect ratio (stretching a 4:3 frame
        # to 16:9 would give MoGe non-square pixels and bend its geometry).
        s = math.sqrt(self.infer_hw[0] * self.infer_hw[1] / (h * w))
        big = cv2.resize(rgb, (round(w * s), round(h * s)), interpolation=cv2.INTER_LINEAR)
        x = torch.from_numpy(big).to(self.device).permute(2, 0, 1).float() / 255.0
        fov_x = math.degrees(2 * math.atan(0.5 * w / self.K[0, 0]))
        with torch.no_grad():
            out = self.model.infer(x, fov_x=fov_x)
        d = out["depth"].float().cpu().numpy()
        mask = out["mask"].cpu().numpy().astype(np.uint8)
        d = cv2.resize(d, (w, h), interpolation=cv2.INTER_LINEAR)
        mask = cv2.resize(mask, (w, h), interpolation=cv2.INTER_NEAREST).astype(bool)
        d = np.where(mask & np.isfinite(d), d, 0.0).astype(np.float32)
        s = metric_scale_from_floor(d, self.K, self.camera_height_m, self.pitch_down_rad, valid=mask)
        return d * np.float32(s)


class ScaleFreeDepth:
    """Wraps a provider whose depth is right up to one unknown scale and rescales each frame with
    :func:`metric_scale_from_floor` (used for MoGe-like input and tested with scaled sim depth)."""

    metric = True

    def __init__(self, inner: DepthProvider, K: np.ndarray, camera_height_m: float, pitch_down_rad: float):
        self.inner = inner
        self.name = f"{inner.name}+floor_scale"
        self.K = np.asarray(K, dtype=np.float64)
        self.camera_height_m = camera_height_m
        self.pitch_down_rad = pitch_down_rad
        self.last_scale = float("nan")

    def depth(self, rgb: np.ndarray, key: str) -> np.ndarray:
        d = self.inner.depth(rgb, key)
        self.last_scale = metric_scale_from_floor(d, self.K, self.camera_height_m, self.pitch_down_rad)
        return d * np.float32(self.last_scale)


def corrupt_depth(
    depth: np.ndarray, *, scale: float = 1.0, noise_rel: float = 0.0, holes: float = 0.0, seed: int = 0
) -> np.ndarray:
    """Simulated depth error: global ``scale`` factor, multiplicative Gaussian noise of relative
    std ``noise_rel``, and ``holes`` fraction of the image removed in random blobs (set to 0)."""
    rng = np.random.default_rng(seed)
    d = depth.astype(np.float32) * np.float32(scale)
    if noise_rel > 0:
        d = d * (1.0 + noise_rel * rng.standard_normal(d.shape)).astype(np.float32)
    if holes > 0:
        h, w = d.shape
        mask = np.zeros((h, w), np.uint8)
        while mask.mean() < holes:
            r = int(rng.integers(max(2, min(h, w) // 40), max(3, min(h, w) // 10)))
            cv2.circle(mask, (int(rng.integers(w)), int(rng.integers(h))), r, 1, -1)
        d[mask.astype(bool)] = 0.0
    d[depth <= 0] = 0.0
    return d
