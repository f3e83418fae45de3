"""``replay:PATH``: play an 18-D action file recorded or written at 20 Hz.

Accepted files: ``.npy`` holding a (T, 18) array, or ``.csv`` with 18 numeric columns (an optional
header row naming the columns ``left_wrist_delta.dx`` ... as in egohumanoid.spec.ACTION_NAMES).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from egohumanoid import spec
from egohumanoid.policy.sequence import SequencePolicy


def load_actions(path: str | Path) -> np.ndarray:
    """(T, 18) float32 actions from a .npy or .csv file; errors say what is wrong with the file."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"action file {path} does not exist")
    if path.suffix == ".npy":
        a = np.load(path, allow_pickle=False)
    elif path.suffix == ".csv":
        with open(path) as f:
            first = f.readline()
        has_header = any(c.isalpha() for c in first.replace("e-", "").replace("e+", "").replace("nan", ""))
        a = np.loadtxt(path, delimiter=",", skiprows=1 if has_header else 0, ndmin=2)
        if has_header:
            names = [c.strip() for c in first.strip().split(",")]
            if names != list(spec.ACTION_NAMES):
                raise ValueError(f"{path}: header must name the {spec.ACTION_DIM} action columns in order "
                                 f"({', '.join(spec.ACTION_NAMES[:3])}, ...)")
    else:
        raise ValueError(f"action file {path}: use .npy (a (T, {spec.ACTION_DIM}) array) or .csv")
    try:
        return spec.validate_actions(a)
    except ValueError as e:
        raise ValueError(f"action file {path}: {e}") from None


def save_actions(path: str | Path, actions: np.ndarray) -> Path:
    """Write (T, 18) actions as .npy or .csv (with the header)."""
    path = Path(path)
    a = spec.validate_actions(actions)
    if path.suffix == ".npy":
        np.save(path, a)
    elif path.suffix == ".csv":
        np.savetxt(path, a, delimiter=",", header=",".join(spec.ACTION_NAMES), comments="", fmt="%.9g")
    else:
        raise ValueError(f"{path}: use .npy or .csv")
    return path


class ReplayPolicy(SequencePolicy):
    def __init__(self, path: str | Path):
        super().__init__(load_actions(path), name=f"replay:{path}")
        self.path = Path(path)
