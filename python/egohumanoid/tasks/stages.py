"""Each task's ordered stages as checks on ``TaskState``, after the paper's appendix criteria.

A stage check returns ``SUCCESS``, a failure reason (a string) or ``None`` (undecided yet). A check
that needs a condition to last (at rest for ``rest_s``, not held for ``drop_grace_s``) asks
``c.lasted(key, cond, seconds)``. Stage-local memory (the toy's start height, the cart's position
when the toy was stowed) lives in ``c.mem``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from egohumanoid.tasks import predicates as p
from egohumanoid.tasks.config import TaskConfig, Thresholds
from egohumanoid.tasks.state import TaskState, tilt_rad

SUCCESS = True
Outcome = bool | str | None


@dataclass
class StageCtx:
    th: Thresholds
    task: TaskConfig
    t: float = 0.0
    mem: dict = field(default_factory=dict)
    _since: dict = field(default_factory=dict)

    def lasted(self, key: str, cond: bool, seconds: float) -> bool:
        """True once ``cond`` has held continuously for ``seconds`` (re-armed when it breaks)."""
        if not cond:
            self._since.pop(key, None)
            return False
        start = self._since.setdefault(key, self.t)
        return self.t - start >= seconds - 1e-9


def _placed(s: TaskState, c: StageCtx, obj: str, target_group: str, region: str, key: str) -> Outcome:
    """A placement: in contact with the target surface, COM over the target region, released, hands
    withdrawn, at rest, all for ``rest_s``. Fails when the object touches the floor, or comes to rest
    released anywhere else for ``rest_s``."""
    th = c.th
    if s.touching(obj, "floor"):
        return f"{obj} fell off onto the floor"
    settled = p.released(s, obj, th) and p.at_rest(s, obj, th)
    on_target = s.touching(obj, target_group)
    inside = s.regions[region].contains_xy(s.objects[obj].pos)
    if c.lasted(f"{key}.ok", settled and on_target and inside and p.withdrawn(s, obj, th), th.rest_s):
        return SUCCESS
    if c.lasted(f"{key}.out", settled and on_target and not inside, th.rest_s):
        return f"{obj} placed outside the target region"
    if c.lasted(f"{key}.off", settled and not on_target, th.rest_s):
        return f"{obj} released off the target surface"
    return None


def _carry_fail(s: TaskState, c: StageCtx, obj: str, hands: str, key: str) -> Outcome:
    if c.lasted(f"{key}.drop", not p.held(s, obj, c.th, hands), c.th.drop_grace_s):
        return f"{obj} dropped or released during the carry"
    return None


# ---- Pillow Placement -------------------------------------------------------------------------
def pillow_carry(s: TaskState, c: StageCtx) -> Outcome:
    fail = _carry_fail(s, c, "pillow", "any", "s1")
    if fail:
        return fail
    front = p.front_distance(s, s.faces["bed"])
    near = p.xy_distance(s.base_pos, s.regions["target"].center) <= c.task.reach_m
    ok = p.held(s, "pillow", c.th) and p.stopped(s, c.th) and c.task.stop_front_m[0] <= front <= c.task.stop_front_m[1]
    return SUCCESS if ok and near else None


def pillow_place(s: TaskState, c: StageCtx) -> Outcome:
    return _placed(s, c, "pillow", "target", "target", "s2")


# ---- Trash Disposal ---------------------------------------------------------------------------
def trash_approach(s: TaskState, c: StageCtx) -> Outcome:
    fail = _carry_fail(s, c, "trash", "any", "s1")
    if fail:
        return fail
    opening = s.regions["opening"].center
    front = p.front_distance(s, s.faces["bin"])
    ok = (
        p.held(s, "trash", c.th)
        and p.stopped(s, c.th)
        and c.task.stop_front_m[0] <= front <= c.task.stop_front_m[1]
        and p.xy_distance(s.base_pos, opening) <= c.task.reach_m
        and p.facing_error(s, s.faces["bin"]) <= math.radians(c.task.facing_tol_deg)
    )
    return SUCCESS if ok else None


def trash_insert(s: TaskState, c: StageCtx) -> Outcome:
    th = c.th
    if s.touching("trash", "floor"):
        return "trash left outside the container (on the floor)"
    settled = p.released(s, "trash", th) and p.at_rest(s, "trash", th)
    inside = s.regions["interior"].contains(s.objects["trash"].pos)
    if c.lasted("s2.ok", settled and inside, th.rest_s):
        return SUCCESS
    if c.lasted("s2.rim", settled and not inside and s.touching("trash", "rim"), th.rest_s):
        return "trash stuck at the rim"
    if c.lasted("s2.out", settled and not inside, th.rest_s):
        return "trash left outside the container"
    return None


# ---- Toy Transfer -----------------------------------------------------------------------------
def toy_reach(s: TaskState, c: StageCtx) -> Outcome:
    toy = s.objects["toy"].pos
    c.mem.setdefault("toy_z0", float(toy[2]))
    if s.touching("toy", "floor"):
        return "toy knocked off the stand"
    ok = (
        p.stopped(s, c.th)
        and s.touching("toy", "support")
        and p.xy_distance(s.base_pos, toy) <= c.task.reach_m
        and p.heading_error(s, toy) <= math.radians(c.task.facing_tol_deg)
    )
    return SUCCESS if ok else None


def toy_grasp(s: TaskState, c: StageCtx) -> Outcome:
    th = c.th
    if s.touching("toy", "floor"):
        return "toy dropped"
    lifted = s.objects["toy"].pos[2] >= c.mem.get("toy_z0", s.objects["toy"].pos[2]) + c.task.lift_m
    off = not p.supported(s, "toy")
    if c.lasted("s2.one", off and lifted and len(p.holding_hands(s, "toy", th)) == 1, th.drop_grace_s):
        return "one-hand grasp (the toy needs both hands)"
    return SUCCESS if c.lasted("s2.ok", lifted and p.held(s, "toy", th, "both"), c.task.hold_s) else None


def toy_carry(s: TaskState, c: StageCtx) -> Outcome:
    fail = _carry_fail(s, c, "toy", "both", "s3")
    if fail:
        return fail
    target = s.regions["target"].center
    ok = (
        p.held(s, "toy", c.th, "both")
        and p.stopped(s, c.th)
        and p.xy_distance(s.base_pos, target) <= c.task.reach_m
        and p.heading_error(s, target) <= math.radians(c.task.facing_tol_deg)
    )
    return SUCCESS if ok else None


def toy_place(s: TaskState, c: StageCtx) -> Outcome:
    return _placed(s, c, "toy", "target", "target", "s4")


# ---- Cart Stowing -----------------------------------------------------------------------------
def _cart_common(s: TaskState, c: StageCtx) -> Outcome:
    if tilt_rad(s.objects["cart"].rot) > math.radians(c.th.tilt_max_deg):
        return "cart tipped over"
    if s.touching("toy", "floor"):
        return "toy on the floor"
    return None


def _handle_held(s: TaskState, c: StageCtx) -> bool:
    return bool(p.holding_hands(s, "cart", c.th, c.task.handle_margin_m))


def cart_push_to_table(s: TaskState, c: StageCtx) -> Outcome:
    fail = _cart_common(s, c)
    if fail:
        return fail
    reach = p.xy_distance(p.left_shoulder_point(s), s.objects["toy"].pos) <= c.task.left_reach_m
    return SUCCESS if _handle_held(s, c) and p.stopped(s, c.th) and reach else None


def cart_grasp(s: TaskState, c: StageCtx) -> Outcome:
    fail = _cart_common(s, c)
    if fail:
        return fail
    return SUCCESS if not _handle_held(s, c) and p.held(s, "toy", c.th, "left") else None


def cart_stow(s: TaskState, c: StageCtx) -> Outcome:
    fail = _cart_common(s, c)
    if fail:
        return "toy released outside the basket" if fail == "toy on the floor" else fail
    th = c.th
    settled = p.released(s, "toy", th) and p.at_rest(s, "toy", th)
    inside = s.regions["basket"].contains(s.objects["toy"].pos)
    if c.lasted("s3.ok", settled and inside, th.rest_s):
        c.mem["cart_at_stow"] = s.objects["cart"].pos.copy()
        return SUCCESS
    if c.lasted("s3.out", settled and not inside, th.rest_s):
        return "toy released outside the basket"
    return None


def cart_push_on(s: TaskState, c: StageCtx) -> Outcome:
    fail = _cart_common(s, c)
    if fail:
        return fail
    if not s.regions["basket"].contains(s.objects["toy"].pos):
        return "toy left the basket while pushing"
    moved = p.xy_distance(s.objects["cart"].pos, c.mem["cart_at_stow"]) >= c.task.push_m
    return SUCCESS if moved and _handle_held(s, c) else None


Check = Callable[[TaskState, StageCtx], Outcome]
CHECKS: dict[str, tuple[Check, ...]] = {
    "pillow_placement": (pillow_carry, pillow_place),
    "trash_disposal": (trash_approach, trash_insert),
    "toy_transfer": (toy_reach, toy_grasp, toy_carry, toy_place),
    "cart_stowing": (cart_push_to_table, cart_grasp, cart_stow, cart_push_on),
}

#: Objects whose contact with the floor makes the task impossible (the robot cannot pick things up
#: from the floor in these tasks).
KEY_OBJECTS = {"pillow_placement": "pillow", "trash_disposal": "trash", "toy_transfer": "toy", "cart_stowing": "toy"}
