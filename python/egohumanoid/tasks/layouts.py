"""The four tasks' layouts: furniture, objects, target regions and reference faces, in the task frame
(x forward from the robot's nominal start, z up), sized by the style and jittered by the trial rng.

Each builder returns the metadata the predicates need (python/egohumanoid/tasks/predicates.py):
``objects`` (per movable body the box around its grip geometry, in the body frame), ``regions``
(role -> box site), ``faces`` (role -> site whose x axis is the furniture's outward normal, origin
on the face), ``surfaces`` (group -> geom names), ``graspable``, ``held_at_start``, ``stages``.
Objects that start in a hand have their frame origin at that palm (the grasp's zone centre).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from egohumanoid.tasks import props as P
from egohumanoid.tasks.config import TaskConfig
from egohumanoid.tasks.style import Style, lerp

G = mujoco.mjtGeom


@dataclass
class Ctx:
    spec: mujoco.MjSpec
    task: TaskConfig
    style: Style
    rng: np.random.Generator
    start: np.ndarray  # robot start (x, y, yaw) in the task frame
    palms: np.ndarray  # (2, 3) left, right palm in the robot frame, standing pose [m]
    keepout: list = field(default_factory=list)  # (x0, y0, x1, y1) rectangles for distractors

    def u(self, r) -> float:
        return float(self.rng.uniform(r[0], r[1]))

    def palm_task(self, h: int, forward: float = 0.0) -> np.ndarray:
        """Palm ``h`` in the task frame at the start (optionally ``forward`` metres further ahead)."""
        x, y, yaw = self.start
        p = self.palms[h] + [forward, 0, 0]
        c, s = math.cos(yaw), math.sin(yaw)
        return np.array([x + c * p[0] - s * p[1], y + s * p[0] + c * p[1], p[2]])

    def face(self, body, name: str, pos, normal_yaw: float) -> None:
        body.add_site(
            name=name,
            pos=list(map(float, pos)),
            quat=P.yaw_quat(normal_yaw),
            size=[0.02, 0, 0],
            group=4,
            rgba=[1, 0, 0, 0.3],
        )


def _half_sep(ctx: Ctx) -> float:
    return float(ctx.palms[0, 1] - ctx.palms[1, 1]) / 2


def pillow_placement(ctx: Ctx) -> dict:
    st, sp = ctx.style, ctx.spec
    d, lateral = ctx.u(ctx.task.start_distance_m), ctx.u(ctx.task.target_lateral_m)
    length = 1.9 if st.lab else 2.05
    width = 0.75 if st.lab else lerp((0.9, 1.5), st.size_u)
    top = 0.42 if st.lab else lerp((0.45, 0.58), st.height_u)
    side = 1.0 if st.lab or st.variant % 2 == 0 else -1.0  # which end is the head
    cy = lateral - side * (length / 2 - 0.35)  # head region centre at y = lateral
    bed = sp.worldbody.add_body(name="bed", pos=[d + width / 2, cy, 0.0])
    frame_rgb, sheet = st.furniture_rgb, st.object_rgb if not st.lab else (0.3, 0.45, 0.3)
    if st.lab:  # camp bed: a fabric top on a tube frame
        P.box(
            bed,
            "bed_frame",
            [0, 0, (top - 0.06) / 2],
            [width / 2 - 0.04, length / 2 - 0.04, (top - 0.06) / 2],
            frame_rgb,
        )
    else:
        P.box(bed, "bed_frame", [0, 0, (top - 0.18) / 2], [width / 2, length / 2, (top - 0.18) / 2], frame_rgb)
        P.box(
            bed,
            "bed_headboard",
            [0, side * (length / 2 + 0.03), top + 0.2],
            [width / 2, 0.03, top / 2 + 0.2],
            frame_rgb,
        )
    mattress_h = 0.06 if st.lab else 0.18
    P.box(
        bed,
        "bed_mattress",
        [0, 0, top - mattress_h / 2],
        [width / 2, length / 2, mattress_h / 2],
        [0.5 + 0.5 * c for c in sheet],
    )
    head_y = side * (length / 2 - 0.35)
    P.add_region_site(bed, "bed_head_region", [-width / 2 + 0.3, head_y, top + 0.08], [0.27, 0.27, 0.1])
    ctx.face(bed, "bed_front", [-width / 2, head_y, top], math.pi)
    ctx.keepout.append((d - 0.1, cy - length / 2 - 0.1, d + width + 0.1, cy + length / 2 + 0.1))
    if not st.lab:  # a nightstand by the head end
        ns = sp.worldbody.add_body(name="nightstand", pos=[d + 0.25, cy + side * (length / 2 + 0.35), 0.0])
        P.box(ns, "nightstand_body", [0, 0, 0.25], [0.22, 0.2, 0.25], [c * 0.9 for c in frame_rgb])
        ns.add_geom(
            name="nightstand_lamp",
            type=G.mjGEOM_CYLINDER,
            pos=[0, 0, 0.62],
            size=[0.1, 0.12],
            rgba=P.rgba(st.accent_rgb),
        )
        ctx.keepout.append((d, cy + side * (length / 2 + 0.1) - 0.3, d + 0.5, cy + side * (length / 2 + 0.1) + 0.6))
    # the pillow, held between the palms: frame origin at the left palm, box centred between them
    sep = _half_sep(ctx)
    pillow = P.add_free_object(sp, "pillow", ctx.palm_task(0), ctx.start[2])
    half = [0.17, sep - 0.02, 0.065]
    centre = [0.05, -sep, 0.0]
    P.box(
        pillow, "pillow_geom", centre, half, (0.95, 0.95, 0.92) if st.lab else st.object_rgb, mass=0.5, **P.OBJECT_CLASS
    )
    return {
        "graspable": ["pillow"],
        "held_at_start": {"left": "pillow", "right": "pillow"},
        "objects": {"pillow": {"box_center": centre, "box_half": half}},
        "regions": {"target": "bed_head_region"},
        "faces": {"bed": "bed_front"},
        "surfaces": {"target": ["bed_mattress"], "support": ["bed_frame", "bed_headboard"], "floor": ["floor"]},
        "look_at": [d, lateral, 0.5],
    }


def trash_disposal(ctx: Ctx) -> dict:
    st, sp = ctx.style, ctx.spec
    d, lateral = ctx.u(ctx.task.start_distance_m), ctx.u(ctx.task.target_lateral_m)
    hx = 0.2 if st.lab else (0.3, 0.22, 0.25, 0.35)[st.variant]
    hy = 0.24 if st.lab else lerp((0.22, 0.34), st.size_u)
    z_open = 0.76 if st.lab else lerp((0.64, 0.84), st.height_u)  # opening centre height
    ow, oh = 0.13, 0.11  # opening half width, half height
    height = z_open + oh + 0.12
    t = 0.02
    # a thick base: under MuJoCo's soft contacts a falling can or paper ball sinks over 2 cm into the
    # floor it lands on, so a 2 cm bin floor let it touch the room's floor beneath (the referee's
    # "trash on the floor") although it lay inside the bin
    tb = 0.06
    col = (0.25, 0.3, 0.35) if st.lab else st.accent_rgb
    b = sp.worldbody.add_body(name="bin", pos=[d + hx, lateral, 0.0])
    inner = [
        ("bin_floor", [0, 0, tb / 2], [hx, hy, tb / 2]),
        ("bin_back", [hx - t / 2, 0, height / 2], [t / 2, hy, height / 2]),
        ("bin_left", [0, hy - t / 2, height / 2], [hx, t / 2, height / 2]),
        ("bin_right", [0, -hy + t / 2, height / 2], [hx, t / 2, height / 2]),
    ]
    rim = [
        ("bin_front_low", [-hx + t / 2, 0, (z_open - oh) / 2], [t / 2, hy, (z_open - oh) / 2]),
        ("bin_front_high", [-hx + t / 2, 0, (height + z_open + oh) / 2], [t / 2, hy, (height - z_open - oh) / 2]),
        ("bin_front_left", [-hx + t / 2, (hy + ow) / 2, z_open], [t / 2, (hy - ow) / 2, oh]),
        ("bin_front_right", [-hx + t / 2, -(hy + ow) / 2, z_open], [t / 2, (hy - ow) / 2, oh]),
        ("bin_lid", [0, 0, height + 0.015], [hx + 0.01, hy + 0.01, 0.015]),
    ]
    for name, c, h in inner + rim:
        P.box(b, name, c, h, col if name != "bin_lid" else [x * 0.7 for x in col])
    P.add_region_site(b, "bin_interior", [0, 0, (tb + z_open - oh) / 2], [hx - t, hy - t, (z_open - oh - tb) / 2])
    P.add_region_site(b, "bin_opening", [-hx, 0, z_open], [t, ow, oh], rgb=(0.9, 0.6, 0.1))
    ctx.face(b, "bin_front", [-hx, 0, z_open], math.pi)
    ctx.keepout.append((d - 0.1, lateral - hy - 0.1, d + 2 * hx + 0.1, lateral + hy + 0.1))
    trash = P.add_free_object(sp, "trash", ctx.palm_task(1), ctx.start[2])
    paper = (not st.lab) and st.variant % 2 == 1
    if paper:  # crumpled paper: a lumpy ball
        centre, half = [0.03, 0.0, 0.0], [0.045, 0.045, 0.045]
        trash.add_geom(
            name="trash_geom",
            type=G.mjGEOM_SPHERE,
            pos=centre,
            size=[0.042],
            rgba=[0.92, 0.92, 0.85, 1],
            mass=0.03,
            **P.OBJECT_CLASS,
        )
        trash.add_geom(
            name="trash_lump",
            type=G.mjGEOM_BOX,
            pos=[0.03, 0.01, 0.02],
            size=[0.03, 0.025, 0.02],
            quat=[0.92, 0.2, 0.3, 0.1],
            rgba=[0.85, 0.85, 0.8, 1],
            mass=0.005,
            **P.OBJECT_CLASS,
        )
    else:  # a drink can, upright in the hand
        centre, half = [0.03, 0.0, 0.0], [0.033, 0.033, 0.06]
        trash.add_geom(
            name="trash_geom",
            type=G.mjGEOM_CYLINDER,
            pos=centre,
            size=[0.033, 0.06],
            rgba=[0.8, 0.15, 0.15, 1] if st.lab else P.rgba(st.object_rgb),
            mass=0.05,
            **P.OBJECT_CLASS,
        )
    return {
        "graspable": ["trash"],
        "held_at_start": {"right": "trash"},
        "objects": {"trash": {"box_center": centre, "box_half": half}},
        "regions": {"interior": "bin_interior", "opening": "bin_opening"},
        "faces": {"bin": "bin_front"},
        "surfaces": {"inside": [n for n, _, _ in inner], "rim": [n for n, _, _ in rim], "floor": ["floor"]},
        "look_at": [d, lateral, 0.5],
    }


def _toy(sp, name: str, origin, yaw: float, centre, half, rgb):
    toy = P.add_free_object(sp, name, origin, yaw)
    P.box(toy, f"{name}_body", centre, half, rgb, mass=0.25, **P.OBJECT_CLASS)
    head = [centre[0], centre[1], centre[2] + half[2] + 0.045]
    toy.add_geom(
        name=f"{name}_head", type=G.mjGEOM_SPHERE, pos=head, size=[0.05], rgba=P.rgba(rgb), mass=0.05, **P.OBJECT_CLASS
    )
    for s in (1, -1):
        toy.add_geom(
            name=f"{name}_ear_{'l' if s > 0 else 'r'}",
            type=G.mjGEOM_SPHERE,
            pos=[head[0], head[1] + s * 0.035, head[2] + 0.04],
            size=[0.018],
            rgba=[0.2, 0.15, 0.1, 1],
            mass=0.005,
            **P.OBJECT_CLASS,
        )
    return toy


def toy_transfer(ctx: Ctx) -> dict:
    st, sp = ctx.style, ctx.spec
    d, lateral = ctx.u(ctx.task.start_distance_m), ctx.u(ctx.task.target_lateral_m)
    top = 0.72 if st.lab else lerp((0.6, 0.85), st.height_u)
    col = st.furniture_rgb
    stand = sp.worldbody.add_body(name="stand", pos=[d + 0.2, lateral, 0.0])
    if st.lab or st.variant == 0:  # a pedestal
        P.box(stand, "stand_column", [0, 0, (top - 0.03) / 2], [0.06, 0.06, (top - 0.03) / 2], col)
        P.box(stand, "stand_top", [0, 0, top - 0.015], [0.2, 0.25, 0.015], col)
    else:  # cabinet / secretaire / dresser: a solid body, a wider top
        w = (0.3, 0.45, 0.6)[st.variant - 1]
        P.box(stand, "stand_column", [0.02, 0, (top - 0.03) / 2], [0.18, w, (top - 0.03) / 2], col)
        P.box(stand, "stand_top", [0, 0, top - 0.015], [0.2, w + 0.02, 0.015], [c * 1.1 for c in col])
        if st.variant == 2:  # secretaire: a back panel with a shelf
            P.box(stand, "stand_back", [0.18, 0, top + 0.3], [0.02, w, 0.3], col)
    ctx.face(stand, "stand_front", [-0.2, 0, top], math.pi)
    ctx.keepout.append((d - 0.1, lateral - 0.7, d + 0.5, lateral + 0.7))
    sep = _half_sep(ctx)
    half = [0.06, sep - 0.03, 0.07]
    tz = top + half[2] + 0.001
    toy_c = np.array([d + 0.12, lateral, tz])
    yaw_jit = float(ctx.rng.uniform(-0.1, 0.1))
    c, s = math.cos(yaw_jit), math.sin(yaw_jit)
    origin = toy_c + [-s * sep, c * sep, 0]  # the left grip point
    rgb = (0.85, 0.55, 0.25) if st.lab else st.object_rgb
    toy = _toy(sp, "toy", origin, yaw_jit, [0, -sep, 0], half, rgb)
    toy.add_site(name="toy_grip", pos=[0.0, -sep, 0.0], size=[0.02, 0, 0], group=4, rgba=[0, 1, 0, 0.3])  # box centre
    # the table: sideways of the start, its near face towards the start line
    side = 1.0 if ctx.rng.uniform() < 0.5 else -1.0
    dist = ctx.u(ctx.task.table_distance_m)
    xt = float(ctx.rng.uniform(0.2, 0.8))
    ttop = 0.70 if st.lab else lerp((0.55, 0.8), 1 - st.height_u)
    hd = 0.35  # table half depth (along y)
    P.add_table(
        sp,
        "table",
        [xt, side * (dist + hd - 0.2)],
        0.0,
        [0.55, hd],
        ttop,
        (0.6, 0.6, 0.62) if st.lab else [c * 0.9 for c in col],
    )
    tb = sp.worldbody.add_body(name="table_ref", pos=[xt, side * (dist + hd - 0.2), 0.0])
    P.add_region_site(tb, "table_region", [0, -side * (hd - 0.2), ttop + 0.08], [0.45, 0.18, 0.1])
    ctx.face(tb, "table_front", [0, -side * hd, ttop], -side * math.pi / 2)
    yc = side * (dist + hd - 0.2)
    ctx.keepout.append((xt - 0.6, yc - hd, xt + 0.6, yc + hd))
    ctx.keepout.append((-0.5, min(0.0, side * dist), d + 0.4, max(0.0, side * dist)))  # the carry path
    return {
        "graspable": ["toy"],
        "held_at_start": {},
        "two_handed": ["toy"],
        "objects": {"toy": {"box_center": [0, -sep, 0], "box_half": half}},
        "regions": {"target": "table_region"},
        "faces": {"stand": "stand_front", "table": "table_front"},
        "surfaces": {
            "support": ["stand_top", "stand_column", "stand_back"],
            "target": ["table_top"],
            "floor": ["floor"],
        },
        "look_at": [0.5 * d, 0.5 * side * dist, 0.5],
    }


def cart_stowing(ctx: Ctx) -> dict:
    st, sp = ctx.style, ctx.spec
    travel, lateral = ctx.u(ctx.task.start_distance_m), ctx.u(ctx.task.target_lateral_m)
    # the cart: frame origin at the right grip of the handle bar, 10 cm ahead of the right palm
    o = ctx.palm_task(1, forward=0.10)
    sep = _half_sep(ctx)
    zh = float(o[2])  # handle height above the floor
    cart = P.add_free_object(sp, "cart", o, ctx.start[2])
    col = (0.7, 0.72, 0.75) if st.lab else (0.75, 0.2, 0.2) if st.variant % 2 else (0.2, 0.35, 0.7)
    cart.add_geom(
        name="cart_handle",
        type=G.mjGEOM_CAPSULE,
        fromto=[0, -0.03, 0, 0, 2 * sep + 0.03, 0],
        size=[0.015, 0, 0],
        rgba=[0.1, 0.1, 0.1, 1],
        mass=0.3,
        **P.OBJECT_CLASS,
    )
    # basket extent in the cart frame: as on a shopping cart, the bar rides just ahead of the basket's
    # back wall, so a hand reaching ~6 cm past the bar (over it) is over the basket
    bx0, bx1, by0, by1 = -0.05, 0.49, -0.06, 2 * sep + 0.06
    bz = -zh + 0.38  # basket floor height (0.38 m above the floor)
    wall = 0.25
    by = (by0 + by1) / 2
    basket = [
        ("cart_basket_floor", [(bx0 + bx1) / 2, by, bz], [(bx1 - bx0) / 2, (by1 - by0) / 2, 0.01]),
        ("cart_basket_back", [bx0, by, bz + wall / 2], [0.01, (by1 - by0) / 2, wall / 2]),
        ("cart_basket_front", [bx1, by, bz + wall / 2], [0.01, (by1 - by0) / 2, wall / 2]),
        ("cart_basket_left", [(bx0 + bx1) / 2, by1, bz + wall / 2], [(bx1 - bx0) / 2, 0.01, wall / 2]),
        ("cart_basket_right", [(bx0 + bx1) / 2, by0, bz + wall / 2], [(bx1 - bx0) / 2, 0.01, wall / 2]),
    ]
    for name, c, h in basket:
        P.box(cart, name, c, h, col, mass=0.8, **P.OBJECT_CLASS)
    for k, yk in enumerate((0.0, 2 * sep)):  # uprights from the handle to the basket
        cart.add_geom(
            name=f"cart_upright_{k}",
            type=G.mjGEOM_CAPSULE,
            fromto=[0, yk, 0, bx0, yk, bz + wall],
            size=[0.012, 0, 0],
            rgba=[0.15, 0.15, 0.15, 1],
            mass=0.2,
            **P.OBJECT_CLASS,
        )
    r = 0.04
    for k, (cx, cy) in enumerate(((bx0, by0), (bx0, by1), (bx1, by0), (bx1, by1))):
        cart.add_geom(
            name=f"cart_leg_{k}",
            type=G.mjGEOM_CAPSULE,
            fromto=[cx, cy, bz, cx, cy, -zh + 2 * r],
            size=[0.012, 0, 0],
            rgba=[0.15, 0.15, 0.15, 1],
            mass=0.2,
            **P.OBJECT_CLASS,
        )
        # casters: low-friction spheres (priority 1: their friction wins over the floor's), so the cart
        # slides like rolling wheels, with a little resistance
        cart.add_geom(
            name=f"cart_caster_{k}",
            type=G.mjGEOM_SPHERE,
            pos=[cx, cy, -zh + r],
            size=[r],
            rgba=[0.05, 0.05, 0.05, 1],
            mass=0.2,
            friction=[0.02, 0.005, 0.0001],
            priority=1,
            **P.OBJECT_CLASS,
        )
    P.add_region_site(
        cart,
        "cart_basket",
        [(bx0 + bx1) / 2, by, bz + 0.01 + wall / 2],
        [(bx1 - bx0) / 2 - 0.01, (by1 - by0) / 2 - 0.01, wall / 2],
    )
    # the table (lab) or a shelf (store) to the left of the cart's path, the toy on its near corner
    toy_x, toy_y = travel + 0.3, 0.52 + lateral  # reachable when the pelvis has travelled ~travel
    edge_y = 0.42 + lateral
    tcol = (0.55, 0.42, 0.3) if st.lab else st.furniture_rgb
    if st.lab:
        top = 0.75
        P.add_table(sp, "table", [toy_x + 0.15, edge_y + 0.3], 0.0, [0.4, 0.3], top, tcol)
        support = ["table_top"]
    else:
        top = lerp((0.6, 0.9), st.height_u)  # the toy's centre at most ~0.15 m over the palm standing tall
        shelf = sp.worldbody.add_body(name="shelf", pos=[toy_x + 0.2, edge_y + 0.18, 0.0])
        levels = sorted({0.3, round(top, 3), 1.35})
        support = []
        for k, z in enumerate(levels):
            P.box(shelf, f"shelf_board_{k}", [0, 0, z - 0.015], [0.6, 0.18, 0.015], tcol)
            support.append(f"shelf_board_{k}")
            for j in range(int(ctx.rng.integers(2, 5))):  # clutter: products on the boards
                px = float(ctx.rng.uniform(-0.55, 0.55))
                if px < 0.0 and abs(z - round(top, 3)) < 1e-6:  # levels hold the rounded height
                    continue  # keep the toy's spot and the hand's way to it free
                ph = float(ctx.rng.uniform(0.06, 0.14))
                P.box(
                    shelf,
                    f"shelf_product_{k}_{j}",
                    [px, float(ctx.rng.uniform(-0.05, 0.08)), z + ph],
                    [0.04, 0.04, ph],
                    [float(c) for c in ctx.rng.uniform(0.2, 0.95, 3)],
                )
        for k, sx in enumerate((-0.6, 0.6)):
            P.box(shelf, f"shelf_side_{k}", [sx, 0, 0.75], [0.015, 0.18, 0.75], [c * 0.8 for c in tcol])
        support += ["shelf_side_0", "shelf_side_1"]
    half = [0.045, 0.045, 0.045]
    _toy(
        sp,
        "toy",
        [toy_x, toy_y, top + half[2] + 0.001],
        float(ctx.rng.uniform(-0.3, 0.3)),
        [0, 0, 0],
        half,
        (0.3, 0.7, 0.35) if st.lab else st.object_rgb,
    )
    # reference points for the oracle and the detectors: the toy's and the handle's grip points, the
    # support's near edge (outward normal towards the cart's path) at the toy
    sp.body("toy").add_site(name="toy_grip", size=[0.01, 0, 0], group=4, rgba=[1, 0, 0, 0.3])
    cart.add_site(name="cart_grip", size=[0.01, 0, 0], group=4, rgba=[1, 0, 0, 0.3])
    ref = sp.worldbody.add_body(name="support_ref", pos=[toy_x, edge_y, 0.0])
    ctx.face(ref, "support_front", [0, 0, top], -math.pi / 2)
    ctx.keepout.append((toy_x - 0.8, edge_y - 0.1, toy_x + 0.9, edge_y + 0.7))
    ctx.keepout.append((-0.5, -0.6, toy_x + 1.5, 0.6))  # the cart's path
    return {
        "graspable": ["cart", "toy"],
        "held_at_start": {},
        "objects": {"toy": {"box_center": [0, 0, 0], "box_half": half}},
        "handle": {"body": "cart", "box_center": [0, sep, 0], "box_half": [0.015, sep + 0.03, 0.015]},
        "cart_half_width_m": (by1 - by0) / 2 + r,  # about the bar's middle, casters included
        "regions": {"basket": "cart_basket"},
        "faces": {"support": "support_front"},
        "surfaces": {
            "basket": [n for n, _, _ in basket[:1]],
            "rim": [n for n, _, _ in basket[1:]],
            "support": support,
            "floor": ["floor"],
        },
        "look_at": [0.5 * toy_x, 0.3, 0.5],
    }


LAYOUTS = {
    "pillow_placement": pillow_placement,
    "trash_disposal": trash_disposal,
    "toy_transfer": toy_transfer,
    "cart_stowing": cart_stowing,
}
