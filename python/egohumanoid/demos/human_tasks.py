"""What the human does in each task's scene: a plan (a ``Timeline``) from the scene's sites, the
body's proportions and the episode's rng (stop poses, speeds, timings and hand poses vary per
episode, as a person's do).

The demonstrator follows the paper's collection guidelines (a stable torso, hands in view,
consistent wrist orientation) and walks at a pace the robot's locomotion commands can execute
(about 0.2 m/s and 0.3 rad/s, the bins' velocities), so that the aligned actions transfer: the
plans stop where the task oracles stop (tasks/oracle.py) and turn before they translate.
Plans for Pillow Placement, Trash Disposal and Toy Transfer, and the primitives they share;
Cart Stowing's, which pushes a cart by its bar, is in human_cart.py. ``human_episode.PLANS`` names all four.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from egohumanoid.demos.human_body import BodyShape, palm_sides
from egohumanoid.demos.human_motion import Timeline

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
