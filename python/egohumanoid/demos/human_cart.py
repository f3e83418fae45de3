"""The human's plan for Cart Stowing: walk to the cart, take its bar with both palms down, push it
to the table, stow the toy (the other plans and the primitives they share: human_tasks.py)."""

from __future__ import annotations

import math

import numpy as np

from egohumanoid.demos.human_body import BodyShape
from egohumanoid.demos.human_motion import Timeline
from egohumanoid.demos.human_tasks import PALM_DOWN, SceneInfo, _pace, _start, walk_to_pose
from egohumanoid.formats.human_hdf5 import HAND
from egohumanoid.formats.synthetic import hand_joints_in_ee


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _to_world(now: dict, shape: BodyShape, p_base) -> np.ndarray:
    """A point in the sway-free base frame of timeline state ``now`` (origin at the squatted pelvis) -> world."""
    c, s = math.cos(now["yaw"]), math.sin(now["yaw"])
    p = np.asarray(p_base, float)
    return np.array(
        [now["x"] + c * p[0] - s * p[1], now["y"] + s * p[0] + c * p[1], shape.pelvis_z - now["squat"] + p[2]]
    )


def _to_base(xy, yaw: float, shape: BodyShape, p_world) -> np.ndarray:
    """A world point in the base frame of a standing pelvis at ``xy`` heading ``yaw`` (before any squat)."""
    d = np.asarray(p_world, float) - [xy[0], xy[1], shape.pelvis_z]
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])


def wrist_reach_squat(
    shape: BodyShape, palm_base, lean: float, side: int, reach_frac: float = 0.95, max_squat_m: float = 0.32
) -> float:
    """The smallest squat [m] that puts the wrist of a palm-down, fingers-forward hand (``PALM_DOWN``)
    at a palm target (base frame of the standing pelvis) within ``reach_frac`` of the arm's length
    from its shoulder, the torso leaning ``lean`` (what the two-bone arm reaches without stretching)."""
    wrist = np.asarray(palm_base, float) + hand_joints_in_ee(np.zeros(1), "left")[0][HAND["wrist"]] * shape.hand_scale
    sgn = 1.0 if side == 0 else -1.0
    for squat in np.arange(0.0, max_squat_m + 1e-9, 0.01):
        shoulder = np.array(
            [shape.torso_m * math.sin(lean), sgn * shape.shoulder_half, shape.torso_m * math.cos(lean) - squat]
        )
        if np.linalg.norm(wrist - shoulder) <= reach_frac * shape.arm_m:
            return float(squat)
    return float(max_squat_m)


#: The palm's centre this far above the handle bar's axis when holding it (the palm on top of the
#: 1.5 cm bar, the fingers curled round it) [m].
PALM_ABOVE_BAR_M = 0.025


def _take_bar(
    tl: Timeline,
    shape: BodyShape,
    grips,
    lean: float,
    gaze: float,
    rng: np.random.Generator,
    squat: float | None = None,
) -> float:
    """Reach both palms (palms down) onto the bar's grip points (world, left then right, palm centres)
    from the current stance and close the hands; the squat that reaches them (arms nearly straight)
    is returned: it must not change while the hands hold the bar (the palms would lift the cart)."""
    now = tl.now
    pb = [_to_base((now["x"], now["y"]), now["yaw"], shape, g) for g in grips]
    if squat is None:
        squat = max(wrist_reach_squat(shape, pb[h], lean, h, reach_frac=0.97, max_squat_m=0.15) for h in (0, 1))
    pb = [p + [0.0, 0.0, squat] for p in pb]
    tl.move(
        float(rng.uniform(1.0, 1.4)),
        squat=squat,
        lean=lean,
        gaze=gaze,
        left_pos=pb[0] + [-0.07, 0.0, 0.06],
        right_pos=pb[1] + [-0.07, 0.0, 0.06],
    )
    tl.move(0.7, left_pos=pb[0], right_pos=pb[1]).hold(0.2)
    tl.move(float(rng.uniform(0.5, 0.7)), lcurl=1.0, rcurl=1.0).hold(0.3)
    return squat


def plan_cart_stowing(info: SceneInfo, shape: BodyShape, rng: np.random.Generator) -> Timeline:
    """Walk up to the cart's handle bar and take it with both hands (palms down); turn to the
    table's (shelf's) edge, push the cart along it and park it beside the toy; let go, side-step
    left, take the toy with the left hand from above and lift it over the bar's height, step back
    behind the cart, lean over and lower it into the basket's left half and let it drop; take the
    bar again and push the cart on. The cart moves only under physics (the palms' connect
    constraints, demos/human_scene.py), so the plan predicts where the bar is from where the palms
    held it."""
    grip_r, R_cart = info.sites["cart_grip"]
    grip_l = grip_r + R_cart @ (2 * np.asarray(info.meta["handle"]["box_center"], float))
    up = np.array([0.0, 0.0, PALM_ABOVE_BAR_M])
    grips0 = (grip_l + up, grip_r + up)
    bar_mid0 = (grip_l + grip_r) / 2
    cart_yaw = math.atan2(R_cart[1, 0], R_cart[0, 0])
    fwd = np.array([math.cos(cart_yaw), math.sin(cart_yaw), 0.0])
    face_p, n = info.face("support")
    v = -n  # towards the support (the human's left while pushing)
    u = np.array([v[1], -v[0], 0.0])  # along its edge, the pushing direction
    yaw_u = math.atan2(u[1], u[0])
    toy = info.toy_centre
    rest = (0.22, 0.20, 0.0)
    tl = Timeline(
        _start(
            shape,
            info.meta["robot_start"],
            rest,
            (rest[0], -rest[1], rest[2]),
            curls=(0.0, 0.0),
            rot=(PALM_DOWN, PALM_DOWN),
        )
    )
    tl.hold(float(rng.uniform(0.6, 1.0)))
    speed, turn = _pace(rng)
    # 1. up to the bar, both hands on it
    walk_to_pose(tl, (bar_mid0 - float(rng.uniform(0.27, 0.32)) * fwd)[:2], cart_yaw, speed, turn)
    tl.hold(0.3)
    # looking down at the hands and the basket while pushing (the hands in the head camera's view)
    lean, gaze = float(rng.uniform(0.12, 0.2)), float(rng.uniform(0.3, 0.4))
    _take_bar(tl, shape, grips0, lean, gaze, rng)
    tl.mark("holding")
    # 2. turn to the edge's heading, push the cart along it; park with its side `clear` off the edge
    #    and the toy ahead-left of the pelvis (within the left arm's reach)
    if abs(_wrap(yaw_u - tl.now["yaw"])) > math.radians(3):
        tl.turn_to(yaw_u, turn).hold(0.3)
    now = tl.now
    mid_v = float(
        np.dot(
            _to_world(now, shape, [(now["lx"] + now["rx"]) / 2, (now["ly"] + now["ry"]) / 2, 0.0])
            - [now["x"], now["y"], 0.0],
            v,
        )
    )
    clear, behind = float(rng.uniform(0.05, 0.09)), float(rng.uniform(0.24, 0.34))
    half_w = float(info.meta["cart_half_width_m"])
    park = face_p + (np.dot(toy - face_p, u) - behind) * u - (clear + half_w + mid_v) * v
    walk_to_pose(tl, park[:2], yaw_u, speed, turn)
    tl.hold(float(rng.uniform(0.8, 1.1))).mark("parked")
    # 3. let go; the bar stays where the palms held it
    now = tl.now
    grips = [_to_world(now, shape, [now[f"{c}x"], now[f"{c}y"], now[f"{c}z"]]) for c in ("l", "r")]
    d_yaw = _wrap(now["yaw"] - cart_yaw)  # the cart turned with the human
    tl.move(float(rng.uniform(0.5, 0.7)), lcurl=0.0, rcurl=0.0).hold(0.2)
    tl.move(
        0.8,
        lean=0.05,
        gaze=float(rng.uniform(0.3, 0.4)),
        left_pos=(now["lx"] - 0.08, now["ly"], now["lz"] + 0.06),
        right_pos=(now["rx"] - 0.08, now["ry"], now["rz"] + 0.06),
    )
    # 4. side-step left; the left palm onto the toy's top, fingers round it; close, lift it off
    lat = float(rng.uniform(0.20, 0.26))
    xy = np.array([now["x"], now["y"], 0.0])
    at = xy + (np.dot(toy - xy, v) - lat) * v
    tl.walk_to(at[:2], 0.9 * speed).hold(0.3)
    palm_toy = np.array([-0.03, 0.0, 0.04])  # the palm on the toy, in the base frame
    p = _to_base(at[:2], yaw_u, shape, toy) + palm_toy
    lean_g = float(rng.uniform(0.15, 0.3))
    squat = wrist_reach_squat(shape, p, lean_g, 0)
    z = p[2] + squat
    tl.move(
        float(rng.uniform(1.2, 1.6)),
        squat=squat,
        lean=lean_g,
        gaze=float(rng.uniform(0.35, 0.45)),
        left_pos=(p[0] - 0.1, p[1] - 0.02, z + 0.08),
        right_pos=(rest[0], -rest[1], rest[2]),
    )
    tl.move(0.8, left_pos=(p[0], p[1], z)).hold(0.2)
    tl.move(float(rng.uniform(0.5, 0.7)), lcurl=1.0).hold(0.3)
    tl.move(0.8, left_pos=(p[0], p[1], z + float(rng.uniform(0.05, 0.08)))).hold(0.3).mark("taken")
    # 5. stand up with the toy's bottom over the bar's height, step back behind the cart
    half_toy = float(np.max(info.meta["objects"]["toy"]["box_half"]))
    carry_z = max(
        _to_world(tl.now, shape, [0, 0, tl.now["lz"]])[2],
        float(grip_r[2]) + 0.015 + half_toy + float(rng.uniform(0.04, 0.07)) + palm_toy[2],
    )
    tl.move(
        float(rng.uniform(1.0, 1.3)),
        squat=0.0,
        lean=0.1,
        gaze=0.3,
        left_pos=(p[0] - 0.05, p[1], carry_z - shape.pelvis_z),
    )
    mid = (grips[0] + grips[1]) / 2
    behind_b = float(rng.uniform(0.22, 0.28))
    stance = mid - behind_b * u
    tl.walk_to(stance[:2], 0.9 * speed).hold(0.3)
    # 6. over the basket's left half, 13-18 cm past the bar; lean over, lower it and let it drop
    c0, R0, half = info.region_box("basket")
    Rz = np.array([[math.cos(d_yaw), -math.sin(d_yaw), 0.0], [math.sin(d_yaw), math.cos(d_yaw), 0.0], [0.0, 0.0, 1.0]])
    c1 = mid - up + Rz @ (c0 - bar_mid0)  # the basket where the cart was parked
    drop = c1 + Rz @ R0 @ [
        -half[0] + float(rng.uniform(0.17, 0.22)),
        float(rng.uniform(0.03, 0.08)),
        half[2] + half_toy + float(rng.uniform(0.05, 0.08)),
    ]
    p = _to_base(stance[:2], yaw_u, shape, drop) + palm_toy
    tl.move(
        float(rng.uniform(1.2, 1.5)),
        gaze=float(rng.uniform(0.35, 0.45)),
        left_pos=(p[0], p[1], carry_z - shape.pelvis_z),
    )
    lean_d = float(rng.uniform(0.35, 0.45))
    squat = wrist_reach_squat(shape, p, lean_d, 0)
    tl.move(float(rng.uniform(1.2, 1.5)), squat=squat, lean=lean_d, left_pos=(p[0], p[1], p[2] + squat)).hold(0.3)
    tl.move(float(rng.uniform(0.4, 0.6)), lcurl=0.0).hold(0.4).mark("dropped")
    tl.move(0.8, left_pos=(p[0] - 0.06, p[1], p[2] + squat + 0.12))
    # 7. both hands on the bar again, push the cart on
    _take_bar(tl, shape, grips, float(rng.uniform(0.12, 0.2)), float(rng.uniform(0.3, 0.4)), rng)
    on = np.array([tl.now["x"], tl.now["y"], 0.0]) + float(rng.uniform(0.65, 0.8)) * u
    tl.walk_to(on[:2], speed).hold(float(rng.uniform(0.8, 1.0))).mark("pushed_on")
    tl.move(float(rng.uniform(0.5, 0.7)), lcurl=0.0, rcurl=0.0).hold(0.2)
    tl.move(
        float(rng.uniform(1.2, 1.6)),
        squat=0.0,
        lean=0.0,
        gaze=0.0,
        left_pos=rest,
        right_pos=(rest[0], -rest[1], rest[2]),
    )
    return tl.hold(1.0)
