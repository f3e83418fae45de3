"""What the stage predicates see: a snapshot of the simulated state, never the grasp's own flag.

``TaskState`` holds the robot (pelvis pose and velocity, palm positions and velocities, each hand's
*measured* finger closure), the movable objects (centre of mass, orientation, velocities, the box
around their grip geometry), the target regions and reference faces as placed in the world, and
which object touches which surface group (from MuJoCo's contacts). ``read_state`` builds it from a
``FakeRobot`` in a task scene; tests construct it directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from egohumanoid.sim.robot_model import HAND_CURL


@dataclass(frozen=True)
class Box:
    """An oriented box: centre [m], rotation (columns: box axes in the world), half extents [m]."""

    center: np.ndarray
    rot: np.ndarray
    half: np.ndarray

    def local(self, p) -> np.ndarray:
        return self.rot.T @ (np.asarray(p, float) - self.center)

    def contains(self, p, margin: float = 0.0) -> bool:
        return bool(np.all(np.abs(self.local(p)) <= self.half + margin))

    def contains_xy(self, p, margin: float = 0.0) -> bool:
        """Inside the box's footprint (its own x and y axes; for upright boxes)."""
        return bool(np.all(np.abs(self.local(p)[:2]) <= self.half[:2] + margin))

    def distance(self, p) -> float:
        """Distance from ``p`` to the box (0 inside) [m]."""
        return float(np.linalg.norm(np.maximum(np.abs(self.local(p)) - self.half, 0.0)))


@dataclass(frozen=True)
class ObjectState:
    pos: np.ndarray  # centre of mass, world [m]
    rot: np.ndarray  # (3, 3) body orientation
    vel: np.ndarray  # COM linear velocity [m/s]
    ang_vel: np.ndarray  # [rad/s]
    box: Box  # box around the grip geometry (the palms' reference), world


@dataclass(frozen=True)
class Face:
    pos: np.ndarray  # a point on the furniture's face, world [m]
    normal: np.ndarray  # outward horizontal unit normal (towards where the robot stands)


@dataclass(frozen=True)
class TaskState:
    t: float  # simulated time [s]
    base_pos: np.ndarray  # pelvis, world [m]
    base_yaw: float  # [rad]
    base_vel: np.ndarray  # pelvis linear velocity, world [m/s]
    base_yaw_rate: float  # [rad/s]
    palms: np.ndarray  # (2, 3) left, right palm sites, world [m]
    palm_vel: np.ndarray  # (2, 3) [m/s]
    closure: np.ndarray  # (2,) measured curl closure of each hand in [0, 1]
    objects: dict[str, ObjectState]
    regions: dict[str, Box] = field(default_factory=dict)
    faces: dict[str, Face] = field(default_factory=dict)
    contacts: frozenset = frozenset()  # {(object, surface group)}

    def touching(self, obj: str, group: str) -> bool:
        return (obj, group) in self.contacts


def measured_closure(hand_q: np.ndarray, hand_range: np.ndarray) -> np.ndarray:
    """(2,) mean over each hand's curl joints of |q| / |range limit| (as the grasp measures the
    command), from the measured finger positions."""
    lim = np.max(np.abs(hand_range), axis=1)
    out = np.zeros(2)
    for h in range(2):
        idx = np.array(HAND_CURL) + 7 * h
        out[h] = float(np.clip(np.abs(hand_q[idx]) / np.maximum(lim[idx], 1e-6), 0, 1).mean())
    return out


class SceneReader:
    """The scene part of ``TaskState`` (objects, regions, faces, contacts) from any MuJoCo model
    built from a task scene file (``meta`` = its metadata), whoever acts in it: the fake robot
    (``StateReader``) or the kinematic human (demos/human_scene.py)."""

    def __init__(self, m: mujoco.MjModel, meta: dict, scene_name: str = ""):
        if "objects" not in meta:
            raise ValueError(f"scene '{scene_name}' is not a task scene (no objects in its metadata)")

        def bid(name: str) -> int:
            i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
            if i < 0:
                raise ValueError(f"task scene '{scene_name}': no body '{name}'")
            return i

        boxes = dict(meta["objects"])
        if "handle" in meta:
            boxes[meta["handle"]["body"]] = meta["handle"]
        self.objects = {
            n: (bid(n), np.array(b["box_center"], float), np.array(b["box_half"], float)) for n, b in boxes.items()
        }
        self.sites = {}
        for role, name in {
            **meta.get("regions", {}),
            **{f"face:{k}": v for k, v in meta.get("faces", {}).items()},
        }.items():
            i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)
            if i < 0:
                raise ValueError(f"task scene '{scene_name}': no site '{name}'")
            self.sites[role] = i
        self.geom_group = {}
        for group, names in meta.get("surfaces", {}).items():
            for n in names:
                g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n)
                if g >= 0:  # optional parts (a headboard, a back panel) may be absent in a style
                    self.geom_group[g] = group
        self.body_object = {b: n for n, (b, _, _) in self.objects.items()}
        self._prev: dict | None = None
        self._prev_t = 0.0

    def read(self, m: mujoco.MjModel, d: mujoco.MjData, t: float) -> tuple[dict, dict, dict, frozenset, float]:
        """Objects, regions, faces, contacts at time ``t`` [s] (kinematics must be current), and the
        time since the previous read (0 at the first: velocities are finite differences between reads,
        since a kinematically carried object's qvel is zero)."""
        dt = t - self._prev_t if self._prev is not None else 0.0
        objects = {}
        for name, (b, c, h) in self.objects.items():
            rot = d.xmat[b].reshape(3, 3).copy()
            com = d.xipos[b].copy()
            vel, ang = np.zeros(3), np.zeros(3)
            if dt > 0:
                pcom, prot = self._prev[name]
                vel = (com - pcom) / dt
                ang = _rotvec(prot.T @ rot) / dt
            objects[name] = ObjectState(com, rot, vel, prot @ ang if dt > 0 else ang, Box(d.xpos[b] + rot @ c, rot, h))
        regions, faces = {}, {}
        for role, s in self.sites.items():
            rot = d.site_xmat[s].reshape(3, 3).copy()
            if role.startswith("face:"):
                n = rot[:, 0].copy()
                n[2] = 0.0
                faces[role[5:]] = Face(d.site_xpos[s].copy(), n / max(np.linalg.norm(n), 1e-9))
            else:
                regions[role] = Box(d.site_xpos[s].copy(), rot, m.site_size[s].copy())
        contacts = set()
        for i in range(d.ncon):
            g1, g2 = d.contact[i].geom1, d.contact[i].geom2
            for a, b in ((g1, g2), (g2, g1)):
                obj = self.body_object.get(int(m.geom_bodyid[a]))
                if obj is None:
                    continue
                other = self.body_object.get(int(m.geom_bodyid[b]))
                group = self.geom_group.get(int(b)) or (f"object:{other}" if other else "other")
                contacts.add((obj, group))
        self._prev_t = t
        self._prev = {n: (o.pos, o.rot) for n, o in objects.items()}
        return objects, regions, faces, frozenset(contacts), dt


class StateReader:
    """Reads ``TaskState`` from a ``FakeRobot`` whose scene came from a task scene file."""

    def __init__(self, robot):
        self.robot = robot
        self.scene = SceneReader(robot.model, robot.scene.meta, robot.scene.name)
        sc = self.scene  # the lookups as before, for callers that used them
        self.objects, self.sites, self.geom_group, self.body_object = (
            sc.objects,
            sc.sites,
            sc.geom_group,
            sc.body_object,
        )
        self._prev_palms: np.ndarray | None = None

    def read(self) -> TaskState:
        r = self.robot
        d = r.data
        r.forward_kinematics()
        # Velocities by finite differences between reads: the fake zeroes a held object's qvel (it
        # moves it kinematically) and its base is a mocap body, so MuJoCo's velocities would miss
        # both motions. The first read reports zero velocity.
        t = r.time_s
        objects, regions, faces, contacts, dt = self.scene.read(r.model, d, t)
        palms = np.array([d.site_xpos[s] for s in r.ee_sites])
        palm_vel = (palms - self._prev_palms) / dt if dt > 0 else np.zeros((2, 3))
        self._prev_palms = palms
        st = r.state()
        return TaskState(
            t=t,
            base_pos=st["base_pos"],
            base_yaw=float(r.base.yaw),
            base_vel=np.asarray(st["base_lin_vel"]),
            base_yaw_rate=float(r.base.yaw_rate),
            palms=palms,
            palm_vel=palm_vel,
            closure=measured_closure(st["hand_q"], r.j.hand_range),
            objects=objects,
            regions=regions,
            faces=faces,
            contacts=contacts,
        )


def _rotvec(r: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle) of a rotation matrix [rad]."""
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(r).reshape(-1))
    v = np.empty(3)
    mujoco.mju_quat2Vel(v, q, 1.0)
    return v


def tilt_rad(rot: np.ndarray) -> float:
    """Angle between a body's z axis and the world's vertical [rad]."""
    return float(math.acos(float(np.clip(rot[2, 2], -1.0, 1.0))))
