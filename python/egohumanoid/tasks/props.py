"""Primitive props for task scenes, added to an ``MjSpec`` in the task frame.

Collision classes (as the fake's grasp expects, sim/scenes.py): the robot's geoms have contype 2 /
conaffinity 1, furniture and the floor MuJoCo's default 1 / 1 (the robot's limbs touch them),
graspable and movable objects (pillow, trash, toy, cart) 4 / 5: they rest on furniture and on each
other but never collide with the robot, so a hand can close around them (grasp by attachment).
Decor (rugs, pictures) has 0 / 0. Every geom is a box, cylinder, capsule, sphere or plane.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from egohumanoid.tasks.style import Style

G = mujoco.mjtGeom
OBJECT_CLASS = {"contype": 4, "conaffinity": 5}
DECOR_CLASS = {"contype": 0, "conaffinity": 0}
_BUILTIN = {
    "checker": mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
    "gradient": mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
    "flat": mujoco.mjtBuiltin.mjBUILTIN_FLAT,
}
_MARK = {"none": mujoco.mjtMark.mjMARK_NONE, "edge": mujoco.mjtMark.mjMARK_EDGE, "random": mujoco.mjtMark.mjMARK_RANDOM}


def yaw_quat(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def rgba(rgb, a: float = 1.0) -> list[float]:
    return [float(rgb[0]), float(rgb[1]), float(rgb[2]), a]


def box(parent, name: str, center, half, rgb, **kw):
    return parent.add_geom(
        name=name, type=G.mjGEOM_BOX, pos=list(map(float, center)), size=list(map(float, half)), rgba=rgba(rgb), **kw
    )


def add_room(spec: mujoco.MjSpec, style: Style) -> None:
    """Floor (procedural texture), four walls, the style's lights, optional rug and pictures."""
    spec.add_texture(
        name="floor_tex",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=_BUILTIN[style.floor_builtin],
        mark=_MARK[style.floor_mark],
        random=0.02,
        markrgb=[0.2, 0.2, 0.2],
        rgb1=list(style.floor_rgb[0]),
        rgb2=list(style.floor_rgb[1]),
        width=128,
        height=128,
    )
    spec.add_material(name="floor_mat", textures=["", "floor_tex"], texrepeat=[6, 6], texuniform=True)
    spec.add_texture(
        name="wall_tex",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=_BUILTIN["gradient"],
        rgb1=list(style.wall_rgb),
        rgb2=[c * 0.85 for c in style.wall_rgb],
        width=64,
        height=64,
    )
    spec.add_material(name="wall_mat", textures=["", "wall_tex"], texrepeat=[1, 1])
    hx, hy = style.room_half_m
    cx = hx - 3.6  # the room spans x in [-3.6, 2 hx - 3.6]: the tasks lie ahead
    spec.worldbody.add_geom(name="floor", type=G.mjGEOM_PLANE, size=[0, 0, 0.05], material="floor_mat")
    h = 1.4
    for i, (c, half) in enumerate(
        (
            ([cx + hx, 0, h], [0.05, hy, h]),
            ([cx - hx, 0, h], [0.05, hy, h]),
            ([cx, hy, h], [hx, 0.05, h]),
            ([cx, -hy, h], [hx, 0.05, h]),
        )
    ):
        spec.worldbody.add_geom(name=f"wall_{i}", type=G.mjGEOM_BOX, pos=c, size=half, material="wall_mat")
    for i, light in enumerate(style.lights):
        spec.worldbody.add_light(
            name=f"light_{i}",
            pos=list(light.pos),
            dir=list(light.dir),
            castshadow=False,
            diffuse=[light.diffuse] * 3,
            specular=[0.1, 0.1, 0.1],
        )
    if style.rug:
        spec.add_texture(
            name="rug_tex",
            type=mujoco.mjtTexture.mjTEXTURE_2D,
            builtin=_BUILTIN["checker"],
            mark=_MARK["edge"],
            markrgb=list(style.accent_rgb),
            rgb1=list(style.accent_rgb),
            rgb2=[c * 0.6 for c in style.accent_rgb],
            width=64,
            height=64,
        )
        spec.add_material(name="rug_mat", textures=["", "rug_tex"], texrepeat=[3, 2])
        spec.worldbody.add_geom(
            name="rug",
            type=G.mjGEOM_BOX,
            pos=[0.9, 0.0, 0.002],
            size=[1.0, 0.7, 0.002],
            material="rug_mat",
            **DECOR_CLASS,
        )
    for i in range(style.pictures):
        y = -hy * 0.6 + i * hy * 0.6
        box(
            spec.worldbody,
            f"picture_{i}",
            [cx + hx - 0.06, y, 1.5],
            [0.01, 0.3, 0.22],
            [c * 0.8 for c in style.accent_rgb[::-1]],
            **DECOR_CLASS,
        )


def add_table(spec: mujoco.MjSpec, name: str, center_xy, yaw: float, half_xy, top_z: float, rgb) -> None:
    """A static table: a 3 cm top (geom ``{name}_top``) on four legs."""
    b = spec.worldbody.add_body(name=name, pos=[center_xy[0], center_xy[1], 0.0], quat=yaw_quat(yaw))
    box(b, f"{name}_top", [0, 0, top_z - 0.015], [half_xy[0], half_xy[1], 0.015], rgb)
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        box(
            b,
            f"{name}_leg_{i}",
            [sx * (half_xy[0] - 0.03), sy * (half_xy[1] - 0.03), (top_z - 0.03) / 2],
            [0.02, 0.02, (top_z - 0.03) / 2],
            [c * 0.8 for c in rgb],
        )


def add_region_site(body, name: str, center, half, rgb=(0.1, 0.8, 0.2)) -> None:
    """A target region: an invisible box site (group 4) the predicates read back from the model."""
    body.add_site(
        name=name,
        type=G.mjGEOM_BOX,
        pos=list(map(float, center)),
        size=list(map(float, half)),
        rgba=rgba(rgb, 0.25),
        group=4,
    )


def add_free_object(spec: mujoco.MjSpec, name: str, origin, yaw: float) -> mujoco.MjsBody:
    """A movable body with a free joint whose frame origin is its grip point (the grasp's zone centre)."""
    b = spec.worldbody.add_body(name=name, pos=list(map(float, origin)), quat=yaw_quat(yaw))
    b.add_freejoint(name=f"{name}_free")
    return b


def look_at_quat(pos, target) -> list[float]:
    """Camera orientation (MuJoCo cameras look along -z, y up) from ``pos`` towards ``target``."""
    z = np.asarray(pos, float) - np.asarray(target, float)
    z /= np.linalg.norm(z)
    x = np.cross([0, 0, 1.0], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.column_stack([x, y, z]).reshape(-1))
    return q.tolist()


def place_distractors(
    spec: mujoco.MjSpec,
    rng: np.random.Generator,
    count: int,
    keepout: list[tuple],
    bounds: tuple[float, float, float, float],
    clearance: float,
    style: Style,
) -> int:
    """Place up to ``count`` static distractors (plant, stool, box stack, lamp) on the floor at random,
    never within ``clearance`` of a keep-out rectangle (x0, y0, x1, y1) or of each other. Returns how
    many were placed (rejection sampling, 200 tries each)."""
    placed: list[tuple[float, float, float]] = []
    for i in range(count):
        kind = int(rng.integers(0, 4))
        r = float(rng.uniform(0.15, 0.3))
        for _ in range(200):
            x, y = float(rng.uniform(bounds[0] + r, bounds[2] - r)), float(rng.uniform(bounds[1] + r, bounds[3] - r))
            if any(
                x0 - clearance - r < x < x1 + clearance + r and y0 - clearance - r < y < y1 + clearance + r
                for x0, y0, x1, y1 in keepout
            ):
                continue
            if any(math.hypot(x - px, y - py) < r + pr + clearance for px, py, pr in placed):
                continue
            placed.append((x, y, r))
            _distractor(spec, f"distractor_{i}", kind, x, y, r, rng, style)
            break
    return len(placed)


def _distractor(spec, name, kind, x, y, r, rng, style) -> None:
    b = spec.worldbody.add_body(name=name, pos=[x, y, 0.0], quat=yaw_quat(float(rng.uniform(0, math.pi))))
    col = [float(c) for c in rng.uniform(0.2, 0.9, 3)]
    if kind == 0:  # plant: pot and foliage
        b.add_geom(name=f"{name}_pot", type=G.mjGEOM_CYLINDER, pos=[0, 0, 0.15], size=[r * 0.7, 0.15], rgba=rgba(col))
        b.add_geom(
            name=f"{name}_leaves", type=G.mjGEOM_SPHERE, pos=[0, 0, 0.3 + r], size=[r], rgba=[0.2, 0.55, 0.25, 1]
        )
    elif kind == 1:  # stool
        b.add_geom(name=f"{name}_seat", type=G.mjGEOM_CYLINDER, pos=[0, 0, 0.45], size=[r, 0.02], rgba=rgba(col))
        b.add_geom(
            name=f"{name}_post",
            type=G.mjGEOM_CYLINDER,
            pos=[0, 0, 0.22],
            size=[0.03, 0.22],
            rgba=rgba(style.furniture_rgb),
        )
    elif kind == 2:  # stacked boxes
        h = 0.0
        for k in range(int(rng.integers(1, 4))):
            s = r * float(rng.uniform(0.6, 1.0))
            box(
                b,
                f"{name}_box_{k}",
                [0, 0, h + s * 0.6],
                [s * 0.7, s * 0.7, s * 0.6],
                [float(c) for c in rng.uniform(0.3, 0.9, 3)],
            )
            h += s * 1.2
    else:  # floor lamp
        b.add_geom(name=f"{name}_base", type=G.mjGEOM_CYLINDER, pos=[0, 0, 0.02], size=[r * 0.6, 0.02], rgba=rgba(col))
        b.add_geom(
            name=f"{name}_pole",
            type=G.mjGEOM_CAPSULE,
            fromto=[0, 0, 0.02, 0, 0, 1.4],
            size=[0.015, 0, 0],
            rgba=[0.2, 0.2, 0.2, 1],
        )
        b.add_geom(
            name=f"{name}_shade",
            type=G.mjGEOM_CYLINDER,
            pos=[0, 0, 1.45],
            size=[r * 0.8, 0.12],
            rgba=rgba(style.accent_rgb),
        )
