"""Grasping by attachment: a simplification of contact grasping.

Contact-rich finger grasps are hard to simulate stably at 500 Hz on a CPU; the fake instead
attaches an object to a hand when the hand's commanded closure passes ``close_threshold`` while
the object's centre is within ``zone_radius_m`` of the palm site, and keeps the object's pose fixed
relative to the palm (kinematic attachment) until the closure drops below ``open_threshold``; the
object is then released with zero velocity and falls under physics. Objects marked two-handed
(sim/two_hand.py) attach only to both closed hands holding them from opposite sides, follow the
palms' mid-pose, and detach when either hand opens or the palms separate.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from egohumanoid.sim.config import GraspConfig
from egohumanoid.sim.robot_model import HAND_CURL, JointMap
from egohumanoid.sim.two_hand import GripBox, mid_frame, palms_grip


@dataclass
class _Held:
    body: int
    qpos_adr: int
    dof_adr: int
    rel_pos: np.ndarray  # object position in the palm frame [m]
    rel_mat: np.ndarray  # object rotation in the palm frame
    both: bool = False  # a two-hand hold: the relative pose is in the palms' mid frame
    sep0_m: float = 0.0  # palm-to-palm distance at the attach (two-hand holds) [m]


class Grasp:
    """Attach/detach objects to the two palm sites. One thread."""

    def __init__(
        self,
        model: mujoco.MjModel,
        joints: JointMap,
        cfg: GraspConfig,
        sites: tuple[int, int],
        objects: dict[str, int],
        two_handed: dict[str, GripBox] | None = None,
    ):
        self.cfg = cfg
        self.two_handed = dict(two_handed or {})
        unknown = set(self.two_handed) - set(objects)
        if unknown:
            raise ValueError(f"two-handed object(s) {', '.join(sorted(unknown))} are not graspable objects")
        self.sites = sites
        self.objects = {}
        for name, body in objects.items():
            j = model.body_jntadr[body]
            if j < 0 or model.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE:
                raise ValueError(f"graspable object '{name}' needs a free joint")
            self.objects[name] = (body, int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j]))
        lim = np.max(np.abs(joints.hand_range), axis=1)
        self._curl_idx = [np.array(HAND_CURL) + 7 * h for h in range(2)]
        self._curl_lim = [lim[self._curl_idx[h]] for h in range(2)]
        self._curl_den = [np.maximum(c, 1e-6) for c in self._curl_lim]
        self.held: list[_Held | None] = [None, None]
        self.closure = np.zeros(2)
        self.events: list[tuple[float, str, str, str]] = []  # (time, hand, event, object)

    def update(self, data: mujoco.MjData, hand_q_cmd: np.ndarray) -> None:
        """Decide attach/detach from the commanded hand posture (14,) and the current poses."""
        for h in range(2):
            curl = np.abs(hand_q_cmd[self._curl_idx[h]]) / self._curl_den[h]
            c = np.minimum(np.maximum(curl, 0.0), 1.0)  # np.clip(curl, 0, 1)
            self.closure[h] = float(np.add.reduce(c)) / c.size  # its mean()
        self._update_two_hand(data)
        for h in range(2):
            hand = ("left", "right")[h]
            if self.held[h] is None and self.closure[h] >= self.cfg.close_threshold:
                site = self.sites[h]
                p, r = data.site_xpos[site], data.site_xmat[site].reshape(3, 3)
                taken = {x.body for x in self.held if x is not None}
                for name, (body, qadr, dadr) in self.objects.items():
                    if body in taken or name in self.two_handed:
                        continue
                    if np.linalg.norm(data.xpos[body] - p) <= self.cfg.zone_radius_m:
                        rel_p = r.T @ (data.xpos[body] - p)
                        rel_m = r.T @ data.xmat[body].reshape(3, 3)
                        self.held[h] = _Held(body, qadr, dadr, rel_p, rel_m)
                        self.events.append((float(data.time), hand, "attach", name))
                        break
            elif self.held[h] is not None and not self.held[h].both and self.closure[h] < self.cfg.open_threshold:
                self._release(data, h, hand)

    def _release(self, data: mujoco.MjData, h: int, hand: str) -> None:
        held = self.held[h]
        self.events.append((float(data.time), hand, "detach", self._name(held.body)))
        data.qvel[held.dof_adr : held.dof_adr + 6] = 0.0
        for k in range(2):
            if self.held[k] is held:
                self.held[k] = None

    def _palms(self, data: mujoco.MjData):
        (sl, sr) = self.sites
        return (
            data.site_xpos[sl].copy(),
            data.site_xmat[sl].reshape(3, 3).copy(),
            data.site_xpos[sr].copy(),
            data.site_xmat[sr].reshape(3, 3).copy(),
        )

    def _update_two_hand(self, data: mujoco.MjData) -> None:
        """Release a two-hand hold when a hand opens or the palms separate; attach a two-handed object
        when both hands are closed and free and hold it from opposite sides."""
        held = self.held[0]
        if not self.two_handed and (held is None or not held.both):  # nothing two-handed to decide
            return
        pl, rl, pr, rr = self._palms(data)
        sep = float(np.linalg.norm(pl - pr))
        if held is not None and held.both:
            if min(self.closure) < self.cfg.open_threshold or sep > held.sep0_m + self.cfg.two_hand_release_m:
                self._release(data, 0, "both")
            return
        if not self.two_handed or min(self.closure) < self.cfg.close_threshold or any(x is not None for x in self.held):
            return
        for name, box in self.two_handed.items():
            body, qadr, dadr = self.objects[name]
            pos, mat = data.xpos[body], data.xmat[body].reshape(3, 3)
            if palms_grip(self.cfg, box, pos, mat, pl, pr):
                p, r = mid_frame(pl, rl, pr, rr)
                both = _Held(body, qadr, dadr, r.T @ (pos - p), r.T @ mat, both=True, sep0_m=sep)
                self.held = [both, both]
                self.events.append((float(data.time), "both", "attach", name))
                return

    def apply(self, data: mujoco.MjData) -> None:
        """Move held objects with their palms (call with current site poses)."""
        for h, held in enumerate(self.held):
            if held is None or (held.both and h == 1):
                continue
            if held.both:
                pl, rl, pr, rr = self._palms(data)
                p, r = mid_frame(pl, rl, pr, rr)
            else:
                site = self.sites[h]
                p, r = data.site_xpos[site], data.site_xmat[site].reshape(3, 3)
            data.qpos[held.qpos_adr : held.qpos_adr + 3] = p + r @ held.rel_pos
            q = np.empty(4)
            mujoco.mju_mat2Quat(q, (r @ held.rel_mat).reshape(-1))
            data.qpos[held.qpos_adr + 3 : held.qpos_adr + 7] = q
            data.qvel[held.dof_adr : held.dof_adr + 6] = 0.0

    def holding(self, hand: int) -> str | None:
        return None if self.held[hand] is None else self._name(self.held[hand].body)

    def _name(self, body: int) -> str:
        return next(n for n, (b, _, _) in self.objects.items() if b == body)
