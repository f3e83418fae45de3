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
    if path.is_dir():
        raise ValueError(f"action file {path} is a directory; give a (T, {spec.ACTION_DIM}) .npy or .csv file")
    try:
        if path.suffix == ".npy":
            a = np.load(path, allow_pickle=False)
            if not isinstance(a, np.ndarray):
                raise ValueError("holds several arrays (an .npz?), expected one (T, 18) array")
            if not (np.issubdtype(a.dtype, np.floating) or np.issubdtype(a.dtype, np.integer)):
                raise ValueError(f"dtype {a.dtype}, expected a numeric (float) array")
        elif path.suffix == ".csv":
            with open(path) as f:
                first = f.readline()
            has_header = any(c.isalpha() for c in first.replace("e-", "").replace("e+", "").replace("nan", ""))
            if has_header:
                names = [c.strip() for c in first.strip().split(",")]
                if names != list(spec.ACTION_NAMES):
                    raise ValueError(
                        f"header must name the {spec.ACTION_DIM} action columns in order "
                        f"({', '.join(spec.ACTION_NAMES[:3])}, ...), got {', '.join(names[:3])}, ..."
                    )
            a = np.loadtxt(path, delimiter=",", skiprows=1 if has_header else 0, ndmin=2)
        else:
            raise ValueError(
                f"use .npy (a (T, {spec.ACTION_DIM}) array) or .csv ({spec.ACTION_DIM} columns), "
                f"not '{path.suffix or 'no extension'}'"
            )
        if a.ndim == 2 and a.shape[0] == 0:
            raise ValueError("holds no actions (0 rows)")
        return spec.validate_actions(a)
    except (ValueError, OSError, EOFError) as e:  # np.load/loadtxt errors name neither the file nor the fix
        raise ValueError(f"action file {path}: {e}") from None


def check_bounds(
    actions: np.ndarray, max_translation_m: float, max_rotation_rad: float, max_delta_height_m: float
) -> None:
    """Raise ValueError naming the first step whose per-step delta exceeds the controller's chunk bounds
    (config/controller.yaml ``chunk.max_*``): the controller would reject every chunk holding it."""
    a = np.asarray(actions, dtype=float)
    checks = [
        (
            f"{side} wrist translation",
            np.linalg.norm(a[:, sl.start : sl.start + 3], axis=1),
            max_translation_m,
            "max_wrist_translation_m",
        )
        for side, sl in (("left", spec.LEFT_WRIST), ("right", spec.RIGHT_WRIST))
    ]
    checks += [
        (
            f"{side} wrist rotation",
            np.linalg.norm(a[:, sl.start + 3 : sl.stop], axis=1),
            max_rotation_rad,
            "max_wrist_rotation_rad",
        )
        for side, sl in (("left", spec.LEFT_WRIST), ("right", spec.RIGHT_WRIST))
    ]
    checks.append(("delta height", np.abs(a[:, spec.DELTA_HEIGHT]), max_delta_height_m, "max_delta_height_m"))
    for what, v, bound, key in checks:
        bad = np.flatnonzero(v > bound)
        if bad.size:
            i = int(bad[0])
            raise ValueError(
                f"step {i} ({i * spec.STEP_PERIOD_S:.2f} s): {what} {v[i]:.4g} per step exceeds the "
                f"controller's bound {bound:g} (chunk.{key}); {bad.size} steps do; the controller would "
                "reject every chunk holding them: split the motion over more steps"
            )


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
