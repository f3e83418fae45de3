"""Preview grid of one sample: human view | depth | reprojected (holes magenta) | inpainted | robot."""

from __future__ import annotations

import cv2
import numpy as np

HOLE_COLOR = (255, 0, 255)
_LABEL_H = 22


def depth_image(depth: np.ndarray) -> np.ndarray:
    """Colour-mapped inverse depth (near = warm), unknown depth black; uint8 RGB."""
    d = np.asarray(depth, dtype=np.float32)
    ok = np.isfinite(d) & (d > 0)
    out = np.zeros(d.shape + (3,), np.uint8)
    if not ok.any():
        return out
    inv = np.zeros_like(d)
    inv[ok] = 1.0 / d[ok]
    lo, hi = np.percentile(inv[ok], [1, 99])
    t = np.clip((inv - lo) / max(hi - lo, 1e-9), 0, 1)
    col = cv2.applyColorMap((t * 255).astype(np.uint8), cv2.COLORMAP_TURBO)[..., ::-1]
    out[ok] = col[ok]
    return out


def _tile(img: np.ndarray, label: str, height: int) -> np.ndarray:
    h, w = img.shape[:2]
    width = max(1, round(w * height / h))
    body = cv2.resize(img, (width, height), interpolation=cv2.INTER_AREA if h > height else cv2.INTER_NEAREST)
    bar = np.full((_LABEL_H, width, 3), 30, np.uint8)
    cv2.putText(bar, label, (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (235, 235, 235), 1, cv2.LINE_AA)
    return np.concatenate([bar, body], axis=0)


def preview_grid(
    human: np.ndarray,
    depth: np.ndarray,
    reprojected: np.ndarray,
    valid: np.ndarray,
    inpainted: np.ndarray,
    robot: np.ndarray | None = None,
    height: int = 224,
    title: str = "",
) -> np.ndarray:
    """One row of labelled tiles (uint8 RGB), all scaled to ``height`` pixels."""
    holes = reprojected.copy()
    holes[~valid] = HOLE_COLOR
    tiles = [
        _tile(human, "human view", height),
        _tile(depth_image(depth), "depth", height),
        _tile(holes, f"reprojected ({(~valid).mean():.0%} holes)", height),
        _tile(inpainted, "inpainted", height),
    ]
    if robot is not None:
        tiles.append(_tile(robot, "true robot view", height))
    gap = np.full((height + _LABEL_H, 4, 3), 255, np.uint8)
    row = tiles[0]
    for t in tiles[1:]:
        row = np.concatenate([row, gap, t], axis=1)
    if title:
        bar = np.full((_LABEL_H, row.shape[1], 3), 60, np.uint8)
        cv2.putText(bar, title, (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
        row = np.concatenate([bar, row], axis=0)
    return row
