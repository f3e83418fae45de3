"""Holding a handle bar (the cart's): a physical coupling, not an attachment.

A scene whose metadata names a ``handle`` ({"body": name, "box_center", "box_half"}: the bar's box
in that body's frame [m]) gets, when it compiles, one inactive MuJoCo ``connect`` equality per hand
between the palm site's body and the handle's body (``add_handle_constraints``). When a hand's
commanded closure passes ``grasp.close_threshold`` with its palm inside the bar's box grown by
``handle.margin_m``, ``HandleCoupling`` anchors that hand's equality at the palm's current position
on both bodies (so it holds the configuration it finds, without a jump) and activates it; the
equality is deactivated when the closure falls below ``grasp.open_threshold``.

The handle's body is never moved kinematically: it moves only through the constraint forces, so
its casters, friction, inertia and tipping still act, and the arms feel its reaction (their PD
torques hold it). One hand is a ball joint at the grip (the cart can swing about it); two hands
are two points on the bar (it can pitch about the bar, not yaw).
"""

from __future__ import annotations

import mujoco
import numpy as np

from egohumanoid.sim.config import GraspConfig, HandleConfig

HANDS = ("left", "right")


def equality_name(hand: int) -> str:
    return f"ego_handle_{HANDS[hand]}"


def add_handle_constraints(spec: mujoco.MjSpec, body: str, palm_sites: tuple[str, str]) -> None:
    """Add the two (inactive) palm-to-handle ``connect`` equalities to a scene's spec before it compiles."""
    b = spec.body(body)
    if b is None:
        raise ValueError(f"scene metadata names handle body '{body}', but the scene has no such body")
    if not any(j.type == mujoco.mjtJoint.mjJNT_FREE for j in b.joints):
        raise ValueError(f"handle body '{body}' needs a free joint (it must be able to move)")
    sites = [spec.site(n) for n in palm_sites]
    for n, site in zip(palm_sites, sites):
        if site is None:
            raise ValueError(f"the robot model has no site '{n}' (model.*_ee_site in config/sim.yaml)")
    for h, site in enumerate(sites):
        spec.add_equality(
            name=equality_name(h),
            type=mujoco.mjtEq.mjEQ_CONNECT,
            objtype=mujoco.mjtObj.mjOBJ_BODY,
            name1=site.parent.name,
            name2=body,
            active=False,
        )


class HandleCoupling:
    """Activates/deactivates the palm-to-handle equalities from the hands' commanded closure. One thread."""

    def __init__(
        self, model: mujoco.MjModel, meta_handle: dict, sites: tuple[int, int], grasp: GraspConfig, cfg: HandleConfig
    ):
        self.model, self.sites, self.grasp, self.cfg = model, sites, grasp, cfg
        self.body_name = str(meta_handle["body"])
        self.body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, self.body_name)
        if self.body < 0:
            raise ValueError(f"handle body '{self.body_name}' is not a body of the model")
        self.box_center = np.asarray(meta_handle["box_center"], float)
        self.box_half = np.asarray(meta_handle["box_half"], float)
        if self.box_center.shape != (3,) or self.box_half.shape != (3,) or np.any(self.box_half <= 0):
            raise ValueError(f"handle '{self.body_name}': box_center and box_half must be 3 numbers, half sizes > 0")
        self.eq = []
        for h in range(2):
            e = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, equality_name(h))
            if e < 0:
                raise ValueError(
                    f"the scene has no equality '{equality_name(h)}' (build it with "
                    "sim/scenes.py, which adds them for a scene with a handle)"
                )
            self.eq.append(e)
        self.holding = [False, False]
        self.events: list[tuple[float, str, str, str]] = []  # (time, hand, event, body)

    @staticmethod
    def from_scene(
        model: mujoco.MjModel, meta: dict, sites: tuple[int, int], grasp: GraspConfig, cfg: HandleConfig
    ) -> HandleCoupling | None:
        return HandleCoupling(model, meta["handle"], sites, grasp, cfg) if "handle" in meta else None

    def palm_in_reach(self, data: mujoco.MjData, hand: int) -> bool:
        """The palm lies inside the handle's box grown by ``handle.margin_m``."""
        rot = data.xmat[self.body].reshape(3, 3)
        local = rot.T @ (data.site_xpos[self.sites[hand]] - data.xpos[self.body]) - self.box_center
        return bool(np.all(np.abs(local) <= self.box_half + self.cfg.margin_m))

    def update(self, data: mujoco.MjData, closure: np.ndarray, busy=(False, False)) -> None:
        """Couple/uncouple each hand from its commanded closure (2,) in [0, 1]; a ``busy`` hand (holding
        something else) does not take the handle."""
        for h in range(2):
            if (
                not self.holding[h]
                and not busy[h]
                and closure[h] >= self.grasp.close_threshold
                and self.palm_in_reach(data, h)
            ):
                self._anchor(data, h)
                data.eq_active[self.eq[h]] = 1
                self.holding[h] = True
                self.events.append((float(data.time), HANDS[h], "hold", self.body_name))
            elif self.holding[h] and closure[h] < self.grasp.open_threshold:
                data.eq_active[self.eq[h]] = 0
                self.holding[h] = False
                self.events.append((float(data.time), HANDS[h], "release", self.body_name))

    def _anchor(self, data: mujoco.MjData, h: int) -> None:
        """Anchor equality ``h`` at the palm's current position, in the palm body's and the handle's frames."""
        e, m = self.eq[h], self.model
        p = data.site_xpos[self.sites[h]]
        b1 = int(m.eq_obj1id[e])
        for k, b in enumerate((b1, self.body)):
            m.eq_data[e, 3 * k : 3 * k + 3] = data.xmat[b].reshape(3, 3).T @ (p - data.xpos[b])
