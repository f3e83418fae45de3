"""The Cart Stowing oracle: push the cart beside the table (shelf), stow the toy in its basket, push on.

Privileged channel as for the other oracles (tasks/oracle_steps.py ``scene_sites_world``): the
scene file's ``cart_grip`` (the handle bar's right grip point), ``toy_grip`` and ``support_front``
(the table's or shelf's near edge at the toy, outward normal towards the cart's path) sites at the
start. Everything later is planned from observations any policy gets (pelvis pose, wrist poses):
while the hands hold the bar, the palms are where the bar is, so the oracle remembers the grip
points from the palms it observes when it lets go.

The plan, in the support's frame (u along its edge, v towards it):
1. walk to 31 cm behind the bar, reach the palms onto it and close both hands (the fake's handle
   constraint, sim/handle.py, couples them to the cart);
2. turn to the edge's heading (and let the turn coast out), then push until the pelvis is 31 cm
   behind the toy and the cart's casters 7 cm clear of the edge (S1);
3. open the hands and pull them back (the left one also in, clear of the support's edge); strafe left
   to 28 cm right of the toy; squat or raise the left palm to the toy's height, reach it, close the
   left hand and lift (S2);
4. stand up, raise the toy over the bar's height, strafe right until the left palm is over the
   basket, reach 6.5 cm past the bar (over the basket's back wall) and open the hand (S3);
5. take the bar again with both hands and push the cart 0.65 m on (S4).
"""

from __future__ import annotations

import math

import numpy as np

from egohumanoid.policy.base import Observation
from egohumanoid.tasks.oracle_steps import ScriptStep, TaskOracle, Walk, palm_z, script

PALM_FORWARD_M = 0.28  # the palms' default position ahead of the pelvis (standing pose) [m]
PALM_SIDE_M = 0.179  # ... and sideways of it [m]
REACH_M = (-0.10, 0.08)  # forward reach of a palm about its default position, as the IK achieves it [m]


def _yaw(obs: Observation) -> float:
    w, x, y, z = np.asarray(obs.base_quat, float)
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def _rot(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def palm_world(obs: Observation, hand: int) -> np.ndarray:
    """A palm's position in the world [m] (hand 0 left, 1 right)."""
    return np.asarray(obs.base_pos, float) + _rot(_yaw(obs)) @ np.asarray(obs.ee_poses_base)[hand][:3, 3]


def to_base(obs: Observation, d_world) -> np.ndarray:
    """A world-frame displacement in the pelvis frame."""
    return _rot(_yaw(obs)).T @ np.asarray(d_world, float)


class LazyWalk(Walk):
    """A ``Walk`` whose goal ``plan(obs) -> (xy, yaw)`` is computed on its first frame (from what the
    steps before it observed)."""

    def __init__(self, plan, **kw):
        super().__init__((0.0, 0.0), 0.0, **kw)
        self.plan, self.planned = plan, False

    def goal(self, obs: Observation) -> tuple[np.ndarray, float]:
        if not self.planned:
            xy, self.yaw = self.plan(obs)
            self.xy, self.planned = np.asarray(xy, float), True
        return self.xy, self.yaw


class CartOracle(TaskOracle):
    task = "cart_stowing"
    behind_bar_m = 0.31  # pelvis behind the bar when taking it (palms ~3 cm past their default)
    caster_clear_m = 0.07  # the cart's side (its casters) this far from the support's edge when parked
    toy_side_m = 0.28  # pelvis this far right of the toy to grasp it (the left palm reaches ~10 cm out)
    tuck_m = 0.06  # the left palm this far in from its default while strafing towards the support
    over_bar_m = 0.065  # the toy's centre this far past the bar when dropped (inside the back wall)
    clear_bar_m = 0.11  # the palm this far above the bar while the toy passes over it
    push_on_m = 0.65  # S4: push the cart this far (the detector wants 0.5 m)

    def steps(self) -> list:
        self.mem: dict = {}
        grip_r = self.sites["cart_grip"][0]
        cart_rot = self.sites["cart_grip"][1]
        meta_h = self.meta["handle"]
        grip_l = grip_r + cart_rot @ (2 * np.asarray(meta_h["box_center"], float))  # the bar's left grip point
        half_w = float(self.meta["cart_half_width_m"])  # about the bar's middle, casters included
        edge_p, n = self.face("support")
        v = -n  # towards the support (the robot's left)
        u = np.array([v[1], -v[0], 0.0])  # along the edge, forward (v turned -90 deg)
        yaw = math.atan2(u[1], u[0])
        toy = self.sites["toy_grip"][0]
        bar_mid = (grip_l + grip_r) / 2
        cart_yaw = math.atan2(cart_rot[1, 0], cart_rot[0, 0])
        fwd = np.array([math.cos(cart_yaw), math.sin(cart_yaw), 0.0])
        # 1. take the bar
        take = bar_mid - self.behind_bar_m * fwd
        # 2. park: pelvis behind the toy along u, the cart's side caster_clear_m from the edge along v
        park = edge_p + (np.dot(toy - edge_p, u) - self.behind_bar_m) * u - (half_w + self.caster_clear_m) * v
        grasp_at = toy - self.behind_bar_m * u - self.toy_side_m * v
        m = self.mem

        def reach_bar(obs: Observation) -> np.ndarray:
            sc = script(obs, (0, 0)).hold(0.2)
            d = [
                np.clip(to_base(obs, g - palm_world(obs, h)), [REACH_M[0], -0.05, -0.05], [REACH_M[1], 0.05, 0.05])
                for h, g in ((0, grip_l), (1, grip_r))
            ]
            return sc.move(1.2, d[0], d[1]).gripper(left=1, right=1, seconds=1.0).actions()

        def let_go(obs: Observation) -> np.ndarray:
            m["grips"] = (palm_world(obs, 0), palm_world(obs, 1))  # the bar is where the palms hold it
            sc = script(obs, (1, 1)).hold(0.2).gripper(left=0, right=0, seconds=0.8)
            # the left hand also comes in towards the body: the strafe that follows brings the pelvis to
            # toy_side_m of the toy, where the palm's default position lies on the support's edge line, and
            # a hand below a high shelf board's top would catch on the board's front
            return sc.move(0.6, (-0.04, -self.tuck_m, 0), (-0.04, 0, 0)).actions()

        def take_toy(obs: Observation) -> np.ndarray:
            d = to_base(obs, toy - palm_world(obs, 0))
            head = float(obs.base_pos[2])
            squat = float(np.clip(-d[2], 0.0, head - 0.47))  # lower the pelvis for a low toy
            up = float(np.clip(0.80 - head, 0.0, max(d[2], 0.0)))  # stand to full height for a high one
            sc = script(obs, (0, 0)).hold(0.2)
            if squat > 0:
                sc.height(max(1.0, squat / 0.12), -squat)
            elif up > 0:
                sc.height(1.0, up)
            dz = d[2] + squat - up
            sc.move(1.5, left_m=(0.0, 0.0, dz)).hold(0.2)
            sc.move(
                1.5, left_m=(float(np.clip(d[0], *REACH_M)), float(np.clip(d[1], -0.1, 0.15 + self.tuck_m)), 0.0)
            ).hold(0.3)
            sc.gripper(left=1, seconds=0.8).move(1.0, left_m=(0, 0, 0.05))
            m["squat"] = squat
            return sc.hold(0.5).actions()

        def raise_toy(obs: Observation) -> np.ndarray:
            sc = script(obs, (1, 0))
            if m["squat"] > 0:
                sc.height(max(1.0, m["squat"] / 0.12), m["squat"])
            bar_z = float(m["grips"][0][2])
            z_now = palm_z(obs, 0) + m["squat"]
            return sc.move(1.5, left_m=(0, 0, max(0.0, bar_z + self.clear_bar_m - z_now))).hold(0.3).actions()

        def to_basket(obs: Observation):
            # pelvis behind the bar, sideways so that the palm (as the arm holds it now) is inside the
            # basket's left wall
            gl, gr = m["grips"]
            p = np.asarray(obs.base_pos, float)
            along = np.dot((gl + gr) / 2, u) - self.behind_bar_m
            side = np.dot(p, v) + (np.dot(gl, v) - 0.07) - np.dot(palm_world(obs, 0), v)
            return (along * u + side * v)[:2], yaw

        def drop(obs: Observation) -> np.ndarray:
            gl, gr = m["grips"]
            pw = palm_world(obs, 0)
            target = pw + (np.dot((gl + gr) / 2, u) + self.over_bar_m - np.dot(pw, u)) * u
            target += (np.dot(gl, v) - 0.07 - np.dot(pw, v)) * v
            target[2] = max(pw[2], float(gl[2]) + self.clear_bar_m)
            d = to_base(obs, target - pw)
            d[0] = float(np.clip(d[0], -0.05, 0.12))
            back = np.array([-d[0] - 0.04, 0.0, 0.0])
            sc = script(obs, (1, 0)).hold(0.2).move(1.5, left_m=tuple(d)).hold(0.3)
            sc.gripper(left=0, seconds=1.0).move(1.0, left_m=tuple(back))
            # then down and sideways to 4 cm behind the palm's default position
            home = np.array([PALM_FORWARD_M - 0.04, PALM_SIDE_M, 0.015]) - (
                np.asarray(obs.ee_poses_base)[0][:3, 3] + d + back
            )
            home[0] = 0.0
            return sc.move(1.5, left_m=tuple(home)).hold(0.3).actions()

        def retake_bar(obs: Observation) -> np.ndarray:
            gl, gr = m["grips"]
            d = [
                np.clip(to_base(obs, g - palm_world(obs, h)), [REACH_M[0], -0.12, -0.12], [REACH_M[1], 0.12, 0.12])
                for h, g in ((0, gl), (1, gr))
            ]
            return script(obs, (0, 0)).hold(0.2).move(1.5, d[0], d[1]).gripper(left=1, right=1, seconds=1.0).actions()

        def push_on(obs: Observation):
            return (np.asarray(obs.base_pos, float) + self.push_on_m * u)[:2], yaw

        def turn_in_place(obs: Observation):
            return np.asarray(obs.base_pos, float)[:2], yaw

        return [
            Walk(take[:2], cart_yaw, grip=(0, 0), tol_m=0.02, lead_m=0.0, settle_frames=5),
            ScriptStep(reach_bar),
            # turn to the edge's heading before pushing, and let the turn coast out: the push's
            # bins are chosen in the pelvis frame, so translating while the heading still swings
            # takes the cart sideways towards the support (its casters caught a shelf's end)
            LazyWalk(
                turn_in_place, grip=(1, 1), tol_m=1.0, tol_yaw_rad=math.radians(2.0), lead_yaw_rad=0.1, settle_frames=10
            ),
            Walk(
                park[:2],
                yaw,
                grip=(1, 1),
                tol_m=0.04,
                tol_y_m=0.06,
                lead_m=0.07,
                tol_yaw_rad=math.radians(2.0),
                lead_yaw_rad=0.1,
                settle_frames=15,
            ),
            ScriptStep(let_go),
            Walk(
                grasp_at[:2],
                yaw,
                grip=(0, 0),
                tol_m=0.04,
                tol_y_m=0.06,
                lead_m=0.07,
                tol_yaw_rad=math.radians(2.0),
                lead_yaw_rad=0.1,
            ),
            ScriptStep(take_toy),
            ScriptStep(raise_toy),
            LazyWalk(
                to_basket,
                grip=(1, 0),
                tol_m=0.04,
                tol_y_m=0.06,
                lead_m=0.07,
                tol_yaw_rad=math.radians(2.0),
                lead_yaw_rad=0.1,
            ),
            ScriptStep(drop),
            ScriptStep(retake_bar),
            LazyWalk(push_on, grip=(1, 1), tol_m=0.04, tol_yaw_rad=math.radians(2.0), lead_yaw_rad=0.1),
        ]
