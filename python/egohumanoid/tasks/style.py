"""Scene styles: appearance and furniture dimensions drawn from a seed.

A style is a deterministic function of its name (the seed is the CRC-32 of ``task/style``): the
palette (floor, walls, furniture, accent), the floor and wall textures (MuJoCo's procedural
builtins), the lights (count, intensity, direction), the room size, decor (rug, wall pictures) and
a per-style scale of the task's furniture heights (bed, stand, bin opening, shelf). The lab style
of every task is the same plain room. Per-trial variation (layout jitter, camera jitter,
distractor placement) comes from the trial seed, not from here.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Light:
    pos: tuple[float, float, float]  # task frame [m]
    dir: tuple[float, float, float]  # unit direction
    diffuse: float  # grey level in [0, 1]


@dataclass(frozen=True)
class Style:
    name: str
    lab: bool
    floor_rgb: tuple[tuple[float, float, float], tuple[float, float, float]]  # two texture colours
    floor_builtin: str  # checker | gradient | flat
    floor_mark: str  # none | edge | random (procedural speckle)
    wall_rgb: tuple[float, float, float]
    furniture_rgb: tuple[float, float, float]
    accent_rgb: tuple[float, float, float]
    object_rgb: tuple[float, float, float]
    lights: tuple[Light, ...]
    room_half_m: tuple[float, float]  # room half extents behind/ahead (x) and sideways (y) [m]
    rug: bool
    pictures: int  # pictures on the walls
    height_u: float  # in [0, 1]: where in its range the task's furniture height lies
    size_u: float  # in [0, 1]: where in its range the furniture footprint lies
    variant: int  # 0..3: the task's furniture variant (bin shape, bed kind, ...)


def style_seed(task: str, name: str) -> int:
    return zlib.crc32(f"{task}/{name}".encode())


def _hsv(h: float, s: float, v: float) -> tuple[float, float, float]:
    i = int(h * 6) % 6
    f = h * 6 - int(h * 6)
    p, q, t = v * (1 - s), v * (1 - f * s), v * (1 - (1 - f) * s)
    return tuple(float(x) for x in [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)][i])


LAB = Style(
    name="lab",
    lab=True,
    floor_rgb=((0.62, 0.62, 0.6), (0.52, 0.52, 0.5)),
    floor_builtin="checker",
    floor_mark="none",
    wall_rgb=(0.85, 0.85, 0.82),
    furniture_rgb=(0.45, 0.47, 0.5),
    accent_rgb=(0.2, 0.45, 0.75),
    object_rgb=(0.85, 0.85, 0.9),
    lights=(Light((0.5, 0.0, 3.0), (0.0, 0.0, -1.0), 0.7), Light((2.5, 1.5, 2.8), (-0.3, -0.3, -0.9), 0.3)),
    room_half_m=(4.6, 3.8),
    rug=False,
    pictures=0,
    height_u=0.5,
    size_u=0.5,
    variant=0,
)


def make_style(task: str, name: str, lab: bool) -> Style:
    """The style ``name`` of ``task`` (``lab`` styles share the plain lab room, with the name kept)."""
    if lab:
        return Style(**{**LAB.__dict__, "name": name})
    rng = np.random.default_rng(style_seed(task, name))
    hue = rng.uniform()
    floor_v = rng.uniform(0.3, 0.75)
    floor = (_hsv(hue, rng.uniform(0.1, 0.5), floor_v), _hsv((hue + 0.05) % 1, rng.uniform(0.1, 0.5), floor_v * 0.75))
    n_lights = int(rng.integers(1, 4))
    lights = []
    for _ in range(n_lights):
        pos = (float(rng.uniform(-1, 3)), float(rng.uniform(-2, 2)), float(rng.uniform(2.4, 3.2)))
        d = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), -1.0])
        d /= np.linalg.norm(d)
        lights.append(Light(pos, tuple(float(x) for x in d), float(rng.uniform(0.7, 1.0) / math.sqrt(n_lights))))
    return Style(
        name=name,
        lab=False,
        floor_rgb=floor,
        floor_builtin=str(rng.choice(["checker", "gradient", "flat"])),
        floor_mark=str(rng.choice(["none", "edge", "random"])),
        wall_rgb=_hsv(rng.uniform(), rng.uniform(0.05, 0.35), rng.uniform(0.6, 0.95)),
        furniture_rgb=_hsv(rng.uniform(0.05, 0.12), rng.uniform(0.3, 0.7), rng.uniform(0.25, 0.7)),
        accent_rgb=_hsv(rng.uniform(), rng.uniform(0.5, 0.9), rng.uniform(0.5, 0.9)),
        object_rgb=_hsv(rng.uniform(), rng.uniform(0.4, 0.9), rng.uniform(0.6, 0.95)),
        lights=tuple(lights),
        room_half_m=(float(rng.uniform(4.6, 5.5)), float(rng.uniform(3.8, 4.5))),
        rug=bool(rng.uniform() < 0.7),
        pictures=int(rng.integers(0, 4)),
        height_u=float(rng.uniform()),
        size_u=float(rng.uniform()),
        variant=int(rng.integers(0, 4)),
    )


def lerp(r: tuple[float, float], u: float) -> float:
    return float(r[0] + (r[1] - r[0]) * u)
