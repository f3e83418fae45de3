"""What the human does in each task's scene: a plan (a ``Timeline``) from the scene's sites, the
body's proportions and the episode's rng (stop poses, speeds, timings and hand poses vary per
episode, as a person's do).

The demonstrator follows the paper's collection guidelines (a stable torso, hands in view,
consistent wrist orientation) and walks at a pace the robot's locomotion commands can execute
(about 0.2 m/s and 0.3 rad/s, the bins' velocities), so that the aligned actions transfer: the
plans stop where the task oracles stop (tasks/oracle.py) and turn before they translate.
Plans exist for all four tasks (``PLANS``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from egohumanoid.demos.human_body import BodyShape, palm_sides
from egohumanoid.demos.human_motion import Timeline
from egohumanoid.formats.human_hdf5 import HAND
from egohumanoid.formats.synthetic import hand_joints_in_ee

#: Palm orientations (rotation vectors in the base frame): palms facing each other, fingers forward.
LEFT_INWARD = (-math.pi / 2, 0.0, 0.0)
RIGHT_INWARD = (math.pi / 2, 0.0, 0.0)
#: Palms down, fingers forward (the end-effector frame's z, out of the back of the hand, up): a grip
#: on a horizontal bar.
PALM_DOWN = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class SceneInfo:
    """The task scene's metadata and its sites in the task frame (position, 3x3 rotation)."""

    meta: dict
    sites: dict
    sizes: dict = field(default_factory=dict)  # site name -> its size (a region's half extents) [m]

    def face(self, role: str) -> tuple[np.ndarray, np.ndarray]:
        p, R = self.sites[self.meta["faces"][role]]
        n = R[:, 0].copy()
        n[2] = 0.0
        return p, n / np.linalg.norm(n)

    def region(self, role: str) -> np.ndarray:
        return self.sites[self.meta["regions"][role]][0]

    def region_box(self, role: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A region's centre, rotation and half extents at the start."""
        name = self.meta["regions"][role]
        if name not in self.sizes:
            raise ValueError(f"scene info lacks the size of region site '{name}'")
        return (*self.sites[name], np.asarray(self.sizes[name], float))

    @property
    def toy_centre(self) -> np.ndarray:
        """The toy's grip-box centre at the start (``objects`` poses are in ``sites`` under ``body:NAME``)."""
        p, R = self.sites["body:toy"]
        return p + R @ np.asarray(self.meta["objects"]["toy"]["box_center"], float)


def reach_squat(
    shape: BodyShape, palm_base, lean: float, max_squat_m: float = 0.32, side: int = 1, reach_frac: float = 0.9
) -> float:
    """The smallest squat [m] that brings a palm target (base frame of the standing pelvis, before
    the squat) within ``reach_frac`` of the arm's reach from its shoulder with the torso leaning ``lean``."""
    p = np.asarray(palm_base, float)
    sgn = 1.0 if side == 0 else -1.0
    for squat in np.arange(0.0, max_squat_m + 1e-9, 0.01):
        shoulder = np.array(
            [shape.torso_m * math.sin(lean), sgn * shape.shoulder_half, shape.torso_m * math.cos(lean) - squat]
        )
        if np.linalg.norm(p - shoulder) + 0.4 * shape.hand <= reach_frac * shape.arm_m:
            return float(squat)
    return float(max_squat_m)


def _start(
    shape: BodyShape, start_xyyaw, left_pos, right_pos, curls=(1.0, 1.0), rot=(LEFT_INWARD, RIGHT_INWARD)
) -> dict:
    x, y, yaw = start_xyyaw
    return {
        "x": x,
        "y": y,
        "yaw": yaw,
        "squat": 0.0,
        "lean": 0.0,
        **dict(zip(("lx", "ly", "lz"), left_pos)),
        **dict(zip(("lrx", "lry", "lrz"), rot[0])),
        **dict(zip(("rx", "ry", "rz"), right_pos)),
        **dict(zip(("rrx", "rry", "rrz"), rot[1])),
        "lcurl": curls[0],
        "rcurl": curls[1],
        "gaze": 0.0,
    }


#: A stop point within this angle of the heading is reached by walking straight on and side-stepping,
#: not by turning toward it: the aligner does not label turns shorter than ~1.5 s (its yaw-rate
#: low-pass), so small turns would not transfer, while side steps do.
SIDE_STEP_BELOW_RAD = math.radians(30.0)


def walk_to_pose(tl: Timeline, xy, yaw: float, speed: float, turn_rate: float = 0.3) -> Timeline:
    """Reach a stop pose: side-step and walk straight on when the stop point lies nearly ahead, else
    turn toward it and walk; then turn to the stop heading (turns under 3 deg skipped)."""
    now = tl.now
    d = np.asarray(xy, float) - [now["x"], now["y"]]
    if np.linalg.norm(d) > 0.05:
        travel = math.atan2(d[1], d[0])
        off = (travel - now["yaw"] + math.pi) % (2 * math.pi) - math.pi
        if abs(off) < SIDE_STEP_BELOW_RAD:
            # side-step onto the line first (in the open, at the start), then walk straight in
            c, s = math.cos(now["yaw"]), math.sin(now["yaw"])
            side = -s * d[0] + c * d[1]
            if abs(side) > 0.03:
                tl.walk_to((now["x"] - s * side, now["y"] + c * side), 0.9 * speed).hold(0.4)
            tl.walk_to(xy, speed)
        else:
            if abs(off) > math.radians(3):
                tl.turn_to(travel, turn_rate).hold(0.3)
            tl.walk_to(xy, speed)
        tl.hold(0.3)
    if abs((yaw - tl.now["yaw"] + math.pi) % (2 * math.pi) - math.pi) > math.radians(3):
        tl.turn_to(yaw, turn_rate)
    return tl


def _pace(rng: np.random.Generator) -> tuple[float, float]:
    """Walking speed [m/s] and turn rate [rad/s] of this episode (near the bins' 0.2 m/s, 0.3 rad/s)."""
    return float(rng.uniform(0.19, 0.23)), float(rng.uniform(0.27, 0.32))


def _in_front(face_p: np.ndarray, n: np.ndarray, target: np.ndarray, stand_off: float) -> np.ndarray:
    """The point ``stand_off`` out from a furniture face (point ``face_p``, outward normal ``n``)
    level with ``target`` along the face: where a demonstrator stops to work on the target."""
    along = target - face_p
    along -= np.dot(along, n) * n
    return face_p + along + stand_off * n


def plan_pillow_placement(info: SceneInfo, shape: BodyShape, rng: np.random.Generator) -> Timeline:
    """Carry the pillow (both hands) to the bed's head region, squat and lean, put it down, open the
    hands, draw them back and up, stand up."""
    half_y = float(info.meta["objects"]["pillow"]["box_half"][1])
    hs = max(palm_sides(shape), half_y + 0.01)
    carry_z = float(rng.uniform(0.20, 0.26))  # forearms raised: the pillow (and hands) in view
    carry_x = float(rng.uniform(0.36, 0.40))
    tl = Timeline(_start(shape, info.meta["robot_start"], (carry_x, hs, carry_z), (carry_x, -hs, carry_z)))
    tl.hold(float(rng.uniform(0.6, 1.0)))
    face_p, n = info.face("bed")
    stand_off = float(rng.uniform(0.22, 0.28))
    stop = _in_front(face_p, n, info.region("target"), stand_off)
    speed, turn = _pace(rng)
    walk_to_pose(tl, stop[:2], math.atan2(-n[1], -n[0]), speed, turn)
    tl.hold(float(rng.uniform(0.7, 1.0))).mark("stopped")
    # the pillow's bottom 2 cm above the mattress, its centre ~0.2 m beyond the bed's edge
    top = float(face_p[2])
    fwd = stand_off + float(rng.uniform(0.16, 0.22))
    lean = float(rng.uniform(0.25, 0.35))
    z_floor = top + 0.065 + 0.02
    squat = reach_squat(shape, (fwd, -hs, z_floor - shape.pelvis_z), lean)
    z_rel = z_floor - (shape.pelvis_z - squat)
    gaze = float(rng.uniform(0.3, 0.45))  # looking down at the bed while placing
    tl.move(
        float(rng.uniform(2.2, 2.8)),
        squat=squat,
        lean=lean,
        gaze=gaze,
        left_pos=(fwd, hs, z_rel),
        right_pos=(fwd, -hs, z_rel),
    )
    tl.hold(0.4).mark("placed")
    tl.move(float(rng.uniform(0.5, 0.7)), lcurl=0.0, rcurl=0.0).hold(0.3)
    tl.move(1.2, left_pos=(fwd - 0.12, hs + 0.10, z_rel + 0.18), right_pos=(fwd - 0.12, -hs - 0.10, z_rel + 0.18))
    tl.move(
        float(rng.uniform(2.0, 2.5)),
        squat=0.0,
        lean=0.0,
        gaze=0.0,
        left_pos=(0.22, hs + 0.04, 0.02),
        right_pos=(0.22, -hs - 0.04, 0.02),
    )
    return tl.hold(1.5)


def plan_trash_disposal(info: SceneInfo, shape: BodyShape, rng: np.random.Generator) -> Timeline:
    """Carry the trash (right hand) to the bin, stop with the right hand lined up with the front
    opening, squat and lean to its height, push the hand in through it, open the hand, draw it
    back, stand up."""
    palm_y = float(rng.uniform(0.17, 0.21))
    carry = (float(rng.uniform(0.34, 0.38)), -palm_y, float(rng.uniform(0.18, 0.24)))  # in view
    rest_left = (0.20, 0.22, 0.02)
    tl = Timeline(_start(shape, info.meta["robot_start"], rest_left, carry, curls=(0.15, 1.0)))
    tl.hold(float(rng.uniform(0.6, 1.0)))
    face_p, n = info.face("bin")
    opening = info.region("opening")
    left = np.array([n[1], -n[0], 0.0])  # the human's left when facing the bin (-n)
    stand_off = float(rng.uniform(0.33, 0.38))
    stop = opening + stand_off * n + palm_y * left
    speed, turn = _pace(rng)
    walk_to_pose(tl, stop[:2], math.atan2(-n[1], -n[0]), speed, turn)
    tl.hold(float(rng.uniform(0.7, 1.0))).mark("stopped")
    lean = float(rng.uniform(0.2, 0.3))
    z_open = float(opening[2])
    inside = stand_off + float(rng.uniform(0.09, 0.12))
    squat = reach_squat(shape, (inside, -palm_y, z_open - shape.pelvis_z), lean)
    z_rel = z_open - (shape.pelvis_z - squat)
    gaze = float(rng.uniform(0.3, 0.45))  # looking down at the opening while inserting
    tl.move(
        float(rng.uniform(2.0, 2.6)), squat=squat, lean=lean, gaze=gaze, right_pos=(stand_off - 0.10, -palm_y, z_rel)
    )
    tl.hold(0.3).move(float(rng.uniform(1.2, 1.6)), right_pos=(inside, -palm_y, z_rel))
    # and down inside the bin (the forearm through the opening): a 0.6 m drop onto the bin's thin floor
    # makes the can bounce through it onto the floor for a moment, which the detectors count as a miss
    down = float(rng.uniform(0.18, 0.24))
    tl.move(0.9, right_pos=(inside + 0.03, -palm_y, z_rel - down)).hold(0.3).mark("inside")
    tl.move(float(rng.uniform(0.5, 0.7)), rcurl=0.0).hold(0.5)
    tl.move(0.9, right_pos=(inside, -palm_y, z_rel)).move(1.0, right_pos=(stand_off - 0.15, -palm_y, z_rel))
    tl.move(float(rng.uniform(1.8, 2.4)), squat=0.0, lean=0.0, gaze=0.0, right_pos=(0.18, -0.22, -0.05))
    return tl.hold(1.5)


def plan_toy_transfer(info: SceneInfo, shape: BodyShape, rng: np.random.Generator) -> Timeline:
    """Walk to the stand, reach both hands to the toy's sides, close them, lift it, draw it in,
    turn and carry it to the table, put it down on the table's region, open the hands and draw
    them out and back, stand up."""
    half = np.asarray(info.meta["objects"]["toy"]["box_half"], float)
    centre_local = np.asarray(info.meta["objects"]["toy"]["box_center"], float)
    toy_c = info.toy_centre
    hs = float(half[1]) + 0.01  # palms just outside the toy's sides
    rest = (0.22, 0.22, 0.0)
    tl = Timeline(_start(shape, info.meta["robot_start"], rest, (rest[0], -rest[1], rest[2]), curls=(0.0, 0.0)))
    tl.hold(float(rng.uniform(0.6, 1.0)))
    face_p, n = info.face("stand")
    stop = _in_front(face_p, n, toy_c, float(rng.uniform(0.26, 0.32)))
    speed, turn = _pace(rng)
    walk_to_pose(tl, stop[:2], math.atan2(-n[1], -n[0]), speed, turn)
    tl.hold(float(rng.uniform(0.7, 1.0))).mark("stopped")
    fwd = float(np.dot(toy_c - stop, -n))
    lean = float(rng.uniform(0.15, 0.25))
    squat = reach_squat(shape, (fwd, -hs, toy_c[2] - shape.pelvis_z), lean)
    z_rel = toy_c[2] - (shape.pelvis_z - squat)
    gaze = float(rng.uniform(0.3, 0.4))
    tl.move(
        float(rng.uniform(1.2, 1.6)),
        squat=squat,
        lean=lean,
        gaze=gaze,
        left_pos=(fwd - 0.08, hs + 0.06, z_rel),
        right_pos=(fwd - 0.08, -hs - 0.06, z_rel),
    )
    tl.move(1.0, left_pos=(fwd, hs, z_rel), right_pos=(fwd, -hs, z_rel)).hold(0.2)
    tl.move(float(rng.uniform(0.5, 0.7)), lcurl=1.0, rcurl=1.0).hold(0.3)
    lift = float(rng.uniform(0.08, 0.11))
    tl.move(1.0, left_pos=(fwd, hs, z_rel + lift), right_pos=(fwd, -hs, z_rel + lift)).hold(0.8).mark("lifted")
    carry = (0.36, 0.22)
    tl.move(1.5, squat=0.0, lean=0.0, gaze=0.0, left_pos=(carry[0], hs, carry[1]), right_pos=(carry[0], -hs, carry[1]))
    face_t, nt = info.face("table")
    region = info.region("target")
    t_off = float(rng.uniform(0.26, 0.32))
    stop_t = _in_front(face_t, nt, region, t_off)
    walk_to_pose(tl, stop_t[:2], math.atan2(-nt[1], -nt[0]), speed, turn)
    tl.hold(float(rng.uniform(0.7, 1.0))).mark("at_table")
    top = float(face_t[2])
    fwd_t = t_off + float(np.dot(region - face_t, -nt))
    z_floor = top + float(half[2]) + 0.02 - float(centre_local[2])
    lean = float(rng.uniform(0.15, 0.25))
    squat = reach_squat(shape, (fwd_t, -hs, z_floor - shape.pelvis_z), lean)
    z_rel = z_floor - (shape.pelvis_z - squat)
    tl.move(
        float(rng.uniform(1.8, 2.2)),
        squat=squat,
        lean=lean,
        gaze=gaze,
        left_pos=(fwd_t, hs, z_rel),
        right_pos=(fwd_t, -hs, z_rel),
    ).hold(0.3)
    tl.move(float(rng.uniform(0.5, 0.7)), lcurl=0.0, rcurl=0.0).hold(0.3)
    tl.move(1.0, left_pos=(fwd_t - 0.05, hs + 0.14, z_rel + 0.05), right_pos=(fwd_t - 0.05, -hs - 0.14, z_rel + 0.05))
    tl.move(1.0, left_pos=(fwd_t - 0.2, hs + 0.14, z_rel + 0.15), right_pos=(fwd_t - 0.2, -hs - 0.14, z_rel + 0.15))
    tl.move(
        float(rng.uniform(1.8, 2.2)),
        squat=0.0,
        lean=0.0,
        gaze=0.0,
        left_pos=rest,
        right_pos=(rest[0], -rest[1], rest[2]),
    )
    return tl.hold(1.5)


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


PLANS = {
    "pillow_placement": plan_pillow_placement,
    "trash_disposal": plan_trash_disposal,
    "toy_transfer": plan_toy_transfer,
    "cart_stowing": plan_cart_stowing,
}
