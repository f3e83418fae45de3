"""Observations as openpi dicts, and back.

The robot side sends what the paper's pi0.5 setup reads (one head image at 224 x 224 and the
prompt; no proprioception) under configurable keys, plus, unless ``send_state`` is off, the
project's own fields under ``state_prefix`` (capture time, frame number, joints, base pose and
palm poses) so that any project policy served by ``egohumanoid serve`` sees the same
``Observation`` it would see locally. openpi input transforms pick their keys and ignore the rest.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import cv2
import numpy as np

from egohumanoid.policy.base import Observation


@dataclass(frozen=True)
class OpenpiKeys:
    image: str = "observation/image"  # key of the head camera image, (H, W, 3) uint8 RGB
    prompt: str = "prompt"  # key of the language instruction (str)
    state_prefix: str = "egohumanoid/"  # prefix of the project's own fields (timestamp_us, q, ee_poses_base, ...)


# field -> (shape, dtype); None: a scalar int
_FIELDS: dict[str, tuple[tuple[int, ...] | None, type]] = {
    "timestamp_us": (None, np.int64),
    "seq": (None, np.int64),
    "q": ((29,), np.float64),
    "hand_q": ((14,), np.float64),
    "base_pos": ((3,), np.float64),
    "base_quat": ((4,), np.float64),
    "ee_poses_base": ((2, 4, 4), np.float64),
}


class ObservationError(ValueError):
    """An observation dict is malformed; the text names the key and what it should be."""


def resize_with_pad(img: np.ndarray, width: int, height: int) -> np.ndarray:
    """(H, W, 3) uint8 to (height, width, 3), keeping the aspect ratio, black bars (openpi's client does the
    same before sending, to keep the message small)."""
    h, w = img.shape[:2]
    if (w, h) == (width, height):
        return img
    s = min(width / w, height / h)
    nw, nh = max(1, round(w * s)), max(1, round(h * s))
    small = cv2.resize(img, (nw, nh), interpolation=cv2.INTER_AREA)
    out = np.zeros((height, width, 3), np.uint8)
    y, x = (height - nh) // 2, (width - nw) // 2
    out[y : y + nh, x : x + nw] = small
    return out


def to_openpi(
    obs: Observation, keys: OpenpiKeys, prompt: str, image_size: tuple[int, int] | None, send_state: bool = True
) -> dict:
    """The dict a robot sends for one observation. ``image_size`` (width, height) resizes with padding."""
    d: dict = {keys.prompt: prompt}
    if obs.image is not None:
        img = np.ascontiguousarray(obs.image, dtype=np.uint8)
        d[keys.image] = resize_with_pad(img, *image_size) if image_size else img
    if send_state:
        p = keys.state_prefix
        d[p + "timestamp_us"] = int(obs.timestamp_us)
        d[p + "seq"] = int(obs.seq)
        for name in ("q", "hand_q", "base_pos", "base_quat", "ee_poses_base"):
            v = getattr(obs, name)
            if v is not None:
                d[p + name] = np.ascontiguousarray(v, dtype=np.float64)
    return d


def _field(d: dict, key: str, name: str):
    shape, dtype = _FIELDS[name]
    v = d[key]
    if shape is None:
        if isinstance(v, np.generic):
            v = v.item()
        if not isinstance(v, int) or isinstance(v, bool):
            raise ObservationError(f"'{key}' must be an integer, got {type(v).__name__}")
        return v
    a = np.asarray(v)
    if a.shape != shape or not (np.issubdtype(a.dtype, np.floating) or np.issubdtype(a.dtype, np.integer)):
        raise ObservationError(f"'{key}' must be a numeric array of shape {shape}, got {a.dtype} {a.shape}")
    a = a.astype(dtype)
    if not np.all(np.isfinite(a)):
        raise ObservationError(f"'{key}' holds non-finite values")
    return a


def from_openpi(d, keys: OpenpiKeys, now_us: int | None = None) -> Observation:
    """The Observation a served policy gets. Without ``<prefix>timestamp_us`` the server's receive time
    (wall clock) stamps it. Other keys (the prompt, any openpi key) land in ``Observation.extras``."""
    if not isinstance(d, dict):
        raise ObservationError(f"an observation must be a map of str keys, got {type(d).__name__}")
    bad = [k for k in d if not isinstance(k, str)]
    if bad:
        raise ObservationError(f"observation keys must be strings, got {bad[0]!r}")
    p = keys.state_prefix
    f = {name: _field(d, p + name, name) for name in _FIELDS if p + name in d}
    img = d.get(keys.image)
    if img is not None:
        img = np.asarray(img)
        if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3 or 0 in img.shape:
            raise ObservationError(f"'{keys.image}' must be an (H, W, 3) uint8 RGB image, got {img.dtype} {img.shape}")
    ts = f.get("timestamp_us", now_us if now_us is not None else time.time_ns() // 1000)
    if ts <= 0:
        raise ObservationError(f"'{p}timestamp_us' must be > 0, got {ts}")
    if "base_quat" in f and abs(float(np.linalg.norm(f["base_quat"])) - 1.0) > 1e-3:
        raise ObservationError(f"'{p}base_quat' must be a unit quaternion (w x y z), got {f['base_quat'].tolist()}")
    extras = {k: v for k, v in d.items() if k != keys.image and not k.startswith(p)}
    return Observation(
        timestamp_us=int(ts),
        seq=int(f.get("seq", 0)),
        image=img,
        q=f.get("q"),
        hand_q=f.get("hand_q"),
        base_pos=f.get("base_pos"),
        base_quat=f.get("base_quat"),
        ee_poses_base=f.get("ee_poses_base"),
        extras=extras,
    )
