"""The simulated teleoperator's tiers (config/teleop.yaml) and how an operator of a tier executes an
open-loop script: reaction holds, slower fine motions, overshoot and correction, pauses, all within the
controller's per-step chunk bounds (``perturb_script``). demos/teleop.py wraps an oracle's steps with
them; its walks are closed loop and perturbed there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import yaml

from egohumanoid import spec
from egohumanoid.config import ConfigError, load_dataclass
from egohumanoid.native.controller_config import load_controller_config
from egohumanoid.paths import CONFIG_DIR

Range = tuple[float, float]
_STEP = spec.STEP_PERIOD_S
#: the continuous action dimensions (wrist deltas, delta height): what motions and stretches act on
_CONT = np.r_[
    np.arange(spec.LEFT_WRIST.start, spec.LEFT_WRIST.stop),
    np.arange(spec.RIGHT_WRIST.start, spec.RIGHT_WRIST.stop),
    spec.DELTA_HEIGHT,
]


@dataclass(frozen=True)
class Tier:
    reaction_s: Range = (0.2, 0.5)
    fine_slowdown: Range = (1.0, 1.0)
    overshoot_p: float = 0.0
    overshoot_frac: Range = (0.0, 0.0)
    correction_s: Range = (0.3, 0.5)
    wrist_stop_sigma_m: float = 0.0
    pause_p: float = 0.0
    pause_s: Range = (0.2, 0.6)
    walk_overshoot_s: Range = (0.0, 0.0)
    walk_pause_rate_hz: float = 0.0
    stop_sigma_frac: float = 0.0
    dart_rate_hz: float = 0.0  # DART-style mistakes per second of walking (marked, see PERTURBATION_KINDS)
    dart_s: Range = (0.2, 0.8)  # how long one lasts
    dart_forward_min_m: float = 0.6  # a held forward bin only this far or further from the walk's goal


@dataclass(frozen=True)
class TeleopConfig:
    tiers: dict
    rate_margin: float = 0.9
    episode_time_limit_factor: float = 1.5  # a demonstration's time limit: the task's (eval) limit times this


@lru_cache(maxsize=4)
def load_teleop_config(path: str | None = None) -> TeleopConfig:
    p = Path(path) if path else CONFIG_DIR / "teleop.yaml"
    data = yaml.safe_load(p.read_text()) or {}
    tiers = {k: load_dataclass(Tier, v, f"{p.name}:tiers.{k}") for k, v in (data.pop("tiers", None) or {}).items()}
    if not tiers:
        raise ConfigError(f"{p}: no operator tiers under 'tiers:'")
    margin = data.pop("rate_margin", 0.9)
    factor = data.pop("episode_time_limit_factor", 1.5)
    if data:
        raise ConfigError(f"{p}: unknown keys {sorted(data)} (known: tiers, rate_margin, episode_time_limit_factor)")
    if not 0 < float(margin) <= 1:
        raise ConfigError(f"{p}: rate_margin must be in (0, 1], got {margin}")
    if not (isinstance(factor, (int, float)) and float(factor) >= 1.0):
        raise ConfigError(f"{p}: episode_time_limit_factor must be a number >= 1, got {factor!r}")
    return TeleopConfig(tiers=tiers, rate_margin=float(margin), episode_time_limit_factor=float(factor))


def get_tier(name: str, cfg: TeleopConfig | None = None) -> Tier:
    cfg = cfg or load_teleop_config()
    if name not in cfg.tiers:
        raise ValueError(f"unknown operator tier '{name}' (config/teleop.yaml tiers: {', '.join(cfg.tiers)})")
    return cfg.tiers[name]


def draw(rng: np.random.Generator, r: Range) -> float:
    return float(rng.uniform(r[0], r[1]))


def _min_jerk(n: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n + 1)
    return np.diff(10 * s**3 - 15 * s**4 + 6 * s**5)


def still(n: int, grip: np.ndarray) -> np.ndarray:
    a = np.zeros((max(1, n), spec.ACTION_DIM), np.float32)
    a[:, spec.GRIPPER] = grip
    return a


def _steps(seconds: float) -> int:
    return max(1, int(round(seconds / _STEP)))


def _segments(a: np.ndarray) -> list[np.ndarray]:
    """Runs of rows with the same kind: (moving or still, grippers, locomotion bins)."""
    moving = np.any(a[:, _CONT] != 0, axis=1)
    key = np.column_stack([moving, a[:, spec.GRIPPER], a[:, spec.LOCOMOTION]])
    cut = np.flatnonzero(np.any(key[1:] != key[:-1], axis=1)) + 1
    return np.split(a, cut)


def _stretch(seg: np.ndarray, factor: float) -> np.ndarray:
    """The same displacement over ``factor`` times as many steps (cumulative path resampled)."""
    n = len(seg)
    m = max(1, int(round(n * factor)))
    if m == n:
        return seg
    path = np.vstack([np.zeros(len(_CONT)), np.cumsum(seg[:, _CONT].astype(float), axis=0)])
    x = np.linspace(0.0, n, m + 1)
    new = np.column_stack([np.interp(x, np.arange(n + 1), path[:, j]) for j in range(len(_CONT))])
    out = np.repeat(seg[:1], m, axis=0)
    out[:, _CONT] = np.diff(new, axis=0)
    return out


def _wrist_cols(hand: int) -> np.ndarray:
    sl = spec.WRISTS[hand]
    return np.arange(sl.start, sl.start + 3)


def _both_holding(seg: np.ndarray) -> bool:
    """Both hands closed: a two-hand hold (a toy between the palms, the cart's handle bar)."""
    return bool(np.all(seg[0, spec.GRIPPER] >= 0.5))


def _overshoot(seg: np.ndarray, tier: Tier, rng: np.random.Generator) -> list[np.ndarray]:
    """An arm move that goes ``e`` too far, then a corrected move back to (near) the goal. With both
    hands holding one thing the operator moves them as one: the same stop error for both, so the palms
    keep their distance (a two-hand hold lets go when they part; the cart's bar is rigid)."""
    e = draw(rng, tier.overshoot_frac)
    over = seg.copy()
    corr = still(_steps(draw(rng, tier.correction_s)), seg[0, spec.GRIPPER])
    inc = _min_jerk(len(corr))[:, None]
    stop = [rng.normal(0.0, tier.wrist_stop_sigma_m, 3) for _ in (0, 1)]
    if _both_holding(seg):
        stop[1] = stop[0]
    for h in (0, 1):
        cols = _wrist_cols(h)
        d = seg[:, cols].sum(axis=0)
        if not np.any(d):
            continue
        over[:, cols] *= 1.0 + e
        corr[:, cols] = inc * (-e * d + stop[h])
    return [over, corr]


def _rate_limit(a: np.ndarray, margin: float, bounds: tuple[float, float, float]) -> np.ndarray:
    """Rows whose per-step delta exceeds ``margin`` x the controller's chunk bounds, spread over more steps."""
    bt, br, bh = (margin * b for b in bounds)
    rows = []
    for r in a:
        ratio = max(
            [np.linalg.norm(r[sl.start : sl.start + 3]) / bt for sl in spec.WRISTS]
            + [np.linalg.norm(r[sl.start + 3 : sl.stop]) / br for sl in spec.WRISTS]
            + [abs(r[spec.DELTA_HEIGHT]) / bh]
        )
        k = int(math.ceil(ratio)) if ratio > 1 else 1
        if k == 1:
            rows.append(r[None])
        else:
            part = np.repeat(r[None], k, axis=0)
            part[:, _CONT] /= k
            rows.append(part)
    return np.concatenate(rows).astype(np.float32)


def chunk_bounds() -> tuple[float, float, float]:
    """The controller's per-step bounds (config/controller.yaml): wrist translation [m], wrist rotation
    [rad], height [m]."""
    c = load_controller_config().chunk
    return c.max_wrist_translation_m, c.max_wrist_rotation_rad, c.max_delta_height_m


def perturb_script(
    actions: np.ndarray,
    tier: Tier,
    rng: np.random.Generator,
    margin: float = 0.9,
    bounds: tuple[float, float, float] | None = None,
) -> np.ndarray:
    """The oracle's open-loop (T, 18) script as an operator executes it: a reaction hold first and
    before every gripper change, arm/height motions slowed, some overshot and corrected (ending
    within ``wrist_stop_sigma_m`` of the goal), pauses between segments; within the chunk bounds."""
    a = spec.validate_actions(actions)
    if len(a) == 0:
        return a
    out = [still(_steps(draw(rng, tier.reaction_s)), a[0, spec.GRIPPER])]
    prev_grip = a[0, spec.GRIPPER]
    for i, seg in enumerate(_segments(a)):
        grip = seg[0, spec.GRIPPER]
        if i > 0 and rng.random() < tier.pause_p:
            out.append(still(_steps(draw(rng, tier.pause_s)), prev_grip))
        if np.any(grip != prev_grip):
            out.append(still(_steps(draw(rng, tier.reaction_s)), prev_grip))
        if np.any(seg[:, _CONT] != 0):
            seg = _stretch(seg, draw(rng, tier.fine_slowdown))
            moves_wrist = np.any(seg[:, np.r_[_wrist_cols(0), _wrist_cols(1)]] != 0)
            if moves_wrist and rng.random() < tier.overshoot_p:
                out += _overshoot(seg, tier, rng)
            else:
                out.append(seg)
        else:
            out.append(seg)
        prev_grip = grip
    return _rate_limit(np.concatenate(out), margin, bounds or chunk_bounds())
