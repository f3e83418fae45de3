"""Predicates on ``TaskState`` (thresholds from config/tasks.yaml ``thresholds:``, reasons there).

- a hand *holds* an object: its measured closure >= ``closed_min`` and its palm lies inside the
  object's grip box grown by ``palm_margin_m``;
- an object is *held* (by ``hands``: "any", "both", "left" or "right"): those hands hold it, it
  touches no surface it could rest on (``RESTING``: it is off its support; grazing a wall or rim
  does not count) and it moves with the holding palm (speed difference below
  ``carry_rel_speed_m_s``);
- *released*: no hand holds it; *withdrawn*: both palms at least ``withdraw_m`` outside its box;
- *at rest*: COM speed below ``rest_speed_m_s`` and angular speed below ``rest_ang_speed_rad_s``;
- the robot is *stopped* below ``stop_speed_m_s`` and ``stop_yaw_rate_rad_s``.
"""

from __future__ import annotations

import math

import numpy as np

from egohumanoid.tasks.config import Thresholds
from egohumanoid.tasks.state import Box, Face, TaskState

HANDS = {"left": (0,), "right": (1,), "both": (0, 1), "any": (0, 1)}


def hand_holds(s: TaskState, h: int, box: Box, th: Thresholds, margin: float | None = None) -> bool:
    m = th.palm_margin_m if margin is None else margin
    return bool(s.closure[h] >= th.closed_min and box.contains(s.palms[h], m))


def holding_hands(s: TaskState, obj: str, th: Thresholds, margin: float | None = None) -> tuple[int, ...]:
    box = s.objects[obj].box
    return tuple(h for h in (0, 1) if hand_holds(s, h, box, th, margin))


#: Surface groups an object can rest on: touching one means it is (partly) supported, not carried.
#: Grazing a wall or a rim while in the hand (group "rim", other furniture) does not un-hold it.
RESTING = ("support", "target", "floor", "inside", "basket")


def supported(s: TaskState, obj: str) -> bool:
    return any(s.touching(obj, g) for g in RESTING)


def held(s: TaskState, obj: str, th: Thresholds, hands: str = "any") -> bool:
    holding = holding_hands(s, obj, th)
    need = HANDS[hands]
    ok = any(h in holding for h in need) if hands == "any" else all(h in holding for h in need)
    if not ok or supported(s, obj):
        return False
    o = s.objects[obj]
    return any(np.linalg.norm(o.vel - s.palm_vel[h]) <= th.carry_rel_speed_m_s for h in holding)


def released(s: TaskState, obj: str, th: Thresholds) -> bool:
    return not holding_hands(s, obj, th)


def withdrawn(s: TaskState, obj: str, th: Thresholds) -> bool:
    box = s.objects[obj].box
    return all(box.distance(s.palms[h]) >= th.withdraw_m for h in (0, 1))


def at_rest(s: TaskState, obj: str, th: Thresholds) -> bool:
    o = s.objects[obj]
    return bool(np.linalg.norm(o.vel) < th.rest_speed_m_s and np.linalg.norm(o.ang_vel) < th.rest_ang_speed_rad_s)


def stopped(s: TaskState, th: Thresholds) -> bool:
    return bool(np.linalg.norm(s.base_vel[:2]) < th.stop_speed_m_s and abs(s.base_yaw_rate) < th.stop_yaw_rate_rad_s)


def xy_distance(a, b) -> float:
    return float(math.hypot(a[0] - b[0], a[1] - b[1]))


def front_distance(s: TaskState, face: Face) -> float:
    """How far the pelvis stands in front of a furniture face along its outward normal [m]."""
    return float(np.dot((s.base_pos - face.pos)[:2], face.normal[:2]))


def heading_error(s: TaskState, target) -> float:
    """Angle between the pelvis heading and the direction to ``target`` (xy) [rad]."""
    want = math.atan2(target[1] - s.base_pos[1], target[0] - s.base_pos[0])
    return abs((want - s.base_yaw + math.pi) % (2 * math.pi) - math.pi)


def facing_error(s: TaskState, face: Face) -> float:
    """Angle between the pelvis heading and the face's inward normal (squarely facing it) [rad]."""
    want = math.atan2(-face.normal[1], -face.normal[0])
    return abs((want - s.base_yaw + math.pi) % (2 * math.pi) - math.pi)


def left_shoulder_point(s: TaskState, offset_m: float = 0.15) -> np.ndarray:
    """A point ``offset_m`` to the pelvis' left (the left arm's base, for left-hand reach) [m]."""
    return s.base_pos + offset_m * np.array([-math.sin(s.base_yaw), math.cos(s.base_yaw), 0.0])
