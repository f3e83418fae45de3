"""The G1 model spec (``config/robot/g1.yaml``) as frozen dataclasses, plus its kinematics.

The spec is the one source of truth of the project's G1 29-DoF + Dex3 model: the MJCF and the URDF
under ``models/g1/`` are generated from it (:mod:`egohumanoid.model.mjcf`,
:mod:`egohumanoid.model.urdf`). Conventions (frames, joint order, camera) are documented in the YAML
file itself.

Usage::

    spec = load_robot_spec()
    spec.sdk_joint_order[15]            # 'left_shoulder_pitch_joint'
    spec.limits("left_elbow_joint")     # (lower, upper) [rad]
    T = spec.frame_pose("left_ee", spec.default_q())   # 4x4 in the pelvis frame
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import yaml

from egohumanoid.config import ConfigError, load_dataclass
from egohumanoid.paths import CONFIG_DIR

#: Default location of the spec.
DEFAULT_SPEC_PATH = CONFIG_DIR / "robot" / "g1.yaml"

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]  # w, x, y, z


@dataclasses.dataclass(frozen=True)
class Motor:
    """Limits, default PD gains and passive dynamics shared by the joints of one motor group."""

    effort_n_m: float  # torque limit [N m]
    velocity_rad_s: float  # speed limit [rad/s]
    kp: float  # default position gain [N m/rad]
    kd: float  # default velocity gain [N m s/rad]
    armature: float  # reflected rotor inertia [kg m^2]
    damping: float  # passive joint damping [N m s/rad]
    frictionloss: float  # dry friction [N m]


@dataclasses.dataclass(frozen=True)
class Joint:
    """A hinge joint: axis in the child body's frame, range [rad], motor group name."""

    name: str
    axis: Vec3
    range: tuple[float, float]
    motor: str


@dataclasses.dataclass(frozen=True)
class Inertial:
    """Mass [kg], centre of mass [m], principal axes (w x y z) and principal moments [kg m^2]."""

    mass: float
    pos: Vec3
    diaginertia: Vec3
    quat: Quat = (1.0, 0.0, 0.0, 0.0)


@dataclasses.dataclass(frozen=True)
class Geom:
    """A primitive geom: capsule/cylinder (fromto + radius), box (pos + half_size), sphere (pos + radius)."""

    type: str
    role: str  # 'visual' (drawn, never collides) or 'collision' (drawn and collides with the world)
    color: str  # 'dark' or 'light'
    fromto: tuple[float, float, float, float, float, float] | None = None
    pos: Vec3 | None = None
    half_size: Vec3 | None = None
    radius: float | None = None


@dataclasses.dataclass(frozen=True)
class Body:
    """A link: its frame in the parent's frame, the joint that moves it (None for the root), mass, geoms."""

    name: str
    parent: str | None
    pos: Vec3
    quat: Quat
    joint: Joint | None
    inertial: Inertial
    geoms: tuple[Geom, ...]


@dataclasses.dataclass(frozen=True)
class Frame:
    """A fixed frame attached to a body (MJCF site, URDF fixed link ``<name>_link``)."""

    parent: str
    pos: Vec3
    quat: Quat = (1.0, 0.0, 0.0, 0.0)


@dataclasses.dataclass(frozen=True)
class Camera:
    """The head camera: position in the parent body, looking along the parent's +x pitched down."""

    name: str
    parent: str
    pos: Vec3
    pitch_down_deg: float  # rotation of the viewing direction below the parent's x-y plane [deg]
    fovy_deg: float  # vertical field of view [deg]


@dataclasses.dataclass(frozen=True)
class Contact:
    """Contact parameters of the hands' and feet's collision geoms."""

    hand_condim: int
    hand_friction: Vec3
    foot_friction: Vec3


GEOM_TYPES = ("capsule", "cylinder", "box", "sphere")
GEOM_ROLES = ("visual", "collision")
GEOM_COLORS = ("dark", "light")
HAND_JOINT_SUFFIXES = ("thumb_0", "thumb_1", "thumb_2", "index_0", "index_1", "middle_0", "middle_1")


def _normalized_quat(q, where: str) -> Quat:
    q = np.asarray(q, dtype=float)
    if q.shape != (4,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-9:
        raise ConfigError(f"{where}: quat must be 4 finite numbers (w x y z), not all zero; got {q.tolist()}")
    q = q / np.linalg.norm(q)
    return tuple(float(x) for x in q)  # type: ignore[return-value]


def _vec(v, n: int, where: str) -> tuple[float, ...]:
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise ConfigError(f"{where}: expected a list of {n} numbers, got {v!r}")
    out = tuple(float(x) for x in v)
    if not all(math.isfinite(x) for x in out):
        raise ConfigError(f"{where}: values must be finite, got {v!r}")
    return out


def quat_to_matrix(q: Quat) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def axis_angle_matrix(axis: Vec3, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` [rad] about the unit ``axis`` (Rodrigues)."""
    a = np.asarray(axis, dtype=float)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def transform(pos, rot: np.ndarray) -> np.ndarray:
    """4x4 homogeneous transform from a position and a 3x3 rotation."""
    t = np.eye(4)
    t[:3, :3] = rot
    t[:3, 3] = pos
    return t


#: OpenCV optical frame (x right, y down, z forward) expressed in a MuJoCo camera frame
#: (x right, y up, looking along -z): flip y and z.
R_MUJOCO_CAM_FROM_OPENCV = np.diag([1.0, -1.0, -1.0])


@dataclasses.dataclass(frozen=True)
class RobotSpec:
    """The whole model: motor groups, SDK joint order, default pose, bodies in tree order, frames, camera."""

    name: str
    motors: Mapping[str, Motor]
    sdk_joint_order: tuple[str, ...]
    default_pose: Mapping[str, float]
    frames: Mapping[str, Frame]
    camera: Camera
    contact: Contact
    bodies: tuple[Body, ...]
    source: Path | None = None

    # ---- look-ups --------------------------------------------------------------------------
    @property
    def root(self) -> Body:
        return self.bodies[0]

    def body(self, name: str) -> Body:
        for b in self.bodies:
            if b.name == name:
                return b
        raise KeyError(f"no body '{name}' in the G1 spec")

    def children(self, name: str) -> list[Body]:
        return [b for b in self.bodies if b.parent == name]

    @property
    def joints(self) -> dict[str, Joint]:
        """Joint name -> Joint, in tree order (MuJoCo's qpos order)."""
        return {b.joint.name: b.joint for b in self.bodies if b.joint is not None}

    @property
    def tree_joint_order(self) -> tuple[str, ...]:
        """Joint names in body-tree order: the order of MuJoCo's qpos after the free joint."""
        return tuple(self.joints)

    def joint_body(self, joint: str) -> Body:
        for b in self.bodies:
            if b.joint is not None and b.joint.name == joint:
                return b
        raise KeyError(f"no joint '{joint}' in the G1 spec")

    def motor(self, joint: str) -> Motor:
        return self.motors[self.joints[joint].motor]

    def limits(self, joint: str) -> tuple[float, float]:
        return self.joints[joint].range

    @property
    def body_joint_names(self) -> tuple[str, ...]:
        """The 29 body joints in SDK order (LowCmd/LowState)."""
        return self.sdk_joint_order[:29]

    def hand_joint_names(self, side: str) -> tuple[str, ...]:
        """The 7 Dex3 joints of one hand ('left' or 'right') in HandCmd order."""
        if side not in ("left", "right"):
            raise ValueError(f"side must be 'left' or 'right', got {side!r}")
        return tuple(f"{side}_hand_{s}_joint" for s in HAND_JOINT_SUFFIXES)

    def default_q(self) -> dict[str, float]:
        """The default standing pose: every joint name -> angle [rad]."""
        return {j: float(self.default_pose.get(j, 0.0)) for j in self.sdk_joint_order}

    # ---- kinematics (pelvis frame) -----------------------------------------------------------
    def body_poses(self, q: Mapping[str, float] | None = None) -> dict[str, np.ndarray]:
        """Pose (4x4) of every body frame in the root (pelvis) frame for joint angles ``q`` [rad]."""
        q = q or {}
        poses: dict[str, np.ndarray] = {}
        for b in self.bodies:
            local = transform(b.pos, quat_to_matrix(b.quat))
            if b.joint is not None:
                local = local @ transform((0, 0, 0), axis_angle_matrix(b.joint.axis, float(q.get(b.joint.name, 0.0))))
            poses[b.name] = local if b.parent is None else poses[b.parent] @ local
        poses[self.root.name] = np.eye(4)  # the root's own placement is the floating base's business
        return poses

    def frame_pose(self, name: str, q: Mapping[str, float] | None = None) -> np.ndarray:
        """Pose (4x4) of a fixed frame (e.g. 'left_ee') in the pelvis frame."""
        f = self.frames[name]
        return self.body_poses(q)[f.parent] @ transform(f.pos, quat_to_matrix(f.quat))

    def camera_rotation_mujoco(self) -> np.ndarray:
        """Rotation of the MuJoCo camera frame (x right, y up, looking along -z) in its parent body."""
        p = math.radians(self.camera.pitch_down_deg)
        forward = np.array([math.cos(p), 0.0, -math.sin(p)])
        right = np.array([0.0, -1.0, 0.0])
        up = np.cross(right, forward)
        return np.column_stack([right, up, -forward])

    def camera_rotation_opencv(self) -> np.ndarray:
        """Rotation of the OpenCV optical frame (x right, y down, z forward) in the camera's parent body."""
        return self.camera_rotation_mujoco() @ R_MUJOCO_CAM_FROM_OPENCV

    def camera_intrinsics(self, width: int, height: int) -> np.ndarray:
        """OpenCV 3x3 camera matrix K of the head camera rendered at ``width`` x ``height`` [px].

        MuJoCo's fovy is the vertical field of view and its pixels are square:
        fy = fx = (height / 2) / tan(fovy / 2), principal point at the image centre.
        """
        f = (height / 2.0) / math.tan(math.radians(self.camera.fovy_deg) / 2.0)
        return np.array([[f, 0.0, width / 2.0], [0.0, f, height / 2.0], [0.0, 0.0, 1.0]])

    def camera_pose_opencv(self, q: Mapping[str, float] | None = None) -> np.ndarray:
        """Pose (4x4) of the OpenCV optical frame of the head camera in the pelvis frame."""
        c = self.camera
        return self.body_poses(q)[c.parent] @ transform(c.pos, self.camera_rotation_opencv())

    def standing_pelvis_height(self) -> float:
        """Pelvis height [m] at which the lowest collision geom touches z = 0 in the default pose."""
        poses = self.body_poses(self.default_q())
        lowest = math.inf
        for b in self.bodies:
            T = poses[b.name]
            for g in b.geoms:
                if g.role != "collision":
                    continue
                lowest = min(lowest, _lowest_point(T, g))
        return -lowest

    @property
    def total_mass(self) -> float:
        return sum(b.inertial.mass for b in self.bodies)


def _lowest_point(T: np.ndarray, g: Geom) -> float:
    R, p = T[:3, :3], T[:3, 3]
    if g.type == "sphere":
        return float((R @ np.asarray(g.pos) + p)[2] - g.radius)
    if g.type in ("capsule", "cylinder"):
        a = R @ np.asarray(g.fromto[:3]) + p
        b = R @ np.asarray(g.fromto[3:]) + p
        return float(min(a[2], b[2]) - g.radius)  # exact for capsules, conservative for cylinders
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * np.asarray(g.half_size)
    return float(((R @ (corners + np.asarray(g.pos)).T).T + p)[:, 2].min())


def _parse_geom(d, where: str) -> Geom:
    g = load_dataclass(Geom, d, where)
    if g.type not in GEOM_TYPES:
        raise ConfigError(f"{where}: geom type must be one of {GEOM_TYPES}, got '{g.type}'")
    if g.role not in GEOM_ROLES:
        raise ConfigError(f"{where}: geom role must be one of {GEOM_ROLES}, got '{g.role}'")
    if g.color not in GEOM_COLORS:
        raise ConfigError(f"{where}: geom color must be one of {GEOM_COLORS}, got '{g.color}'")
    need = {"capsule": ("fromto", "radius"), "cylinder": ("fromto", "radius"), "box": ("pos", "half_size"),
            "sphere": ("pos", "radius")}[g.type]
    for k in need:
        if getattr(g, k) is None:
            raise ConfigError(f"{where}: a {g.type} geom needs '{k}'")
    return dataclasses.replace(
        g,
        fromto=_vec(g.fromto, 6, f"{where}.fromto") if g.fromto is not None else None,
        pos=_vec(g.pos, 3, f"{where}.pos") if g.pos is not None else None,
        half_size=_vec(g.half_size, 3, f"{where}.half_size") if g.half_size is not None else None,
        radius=float(g.radius) if g.radius is not None else None,
    )


def _parse_body(name: str, d: dict, motors: Mapping[str, Motor], where: str) -> Body:
    d = dict(d)
    known = {"parent", "pos", "quat", "joint", "inertial", "geoms"}
    for k in d:
        if k not in known:
            raise ConfigError(f"{where}: unknown key '{k}' (known keys: {', '.join(sorted(known))})")
    joint = None
    if d.get("joint") is not None:
        joint = load_dataclass(Joint, d["joint"], f"{where}.joint")
        axis = np.asarray(_vec(joint.axis, 3, f"{where}.joint.axis"))
        if abs(np.linalg.norm(axis) - 1.0) > 1e-9:
            raise ConfigError(f"{where}.joint.axis must be a unit vector, got {axis.tolist()}")
        lo, hi = _vec(joint.range, 2, f"{where}.joint.range")
        if not lo < hi:
            raise ConfigError(f"{where}.joint.range must be [lower, upper] with lower < upper, got {[lo, hi]}")
        if joint.motor not in motors:
            raise ConfigError(f"{where}.joint.motor '{joint.motor}' is not a motor group ({', '.join(motors)})")
        joint = dataclasses.replace(joint, axis=tuple(axis.tolist()), range=(lo, hi))
    if "inertial" not in d:
        raise ConfigError(f"{where}: every body needs an 'inertial'")
    inertial = load_dataclass(Inertial, d["inertial"], f"{where}.inertial")
    inertial = dataclasses.replace(
        inertial,
        pos=_vec(inertial.pos, 3, f"{where}.inertial.pos"),
        diaginertia=_vec(inertial.diaginertia, 3, f"{where}.inertial.diaginertia"),
        quat=_normalized_quat(inertial.quat, f"{where}.inertial"),
    )
    if inertial.mass <= 0 or min(inertial.diaginertia) <= 0:
        raise ConfigError(f"{where}.inertial: mass and diaginertia must be positive")
    geoms = tuple(_parse_geom(g, f"{where}.geoms[{i}]") for i, g in enumerate(d.get("geoms") or []))
    return Body(
        name=name,
        parent=d.get("parent"),
        pos=_vec(d.get("pos", [0, 0, 0]), 3, f"{where}.pos"),
        quat=_normalized_quat(d.get("quat", [1, 0, 0, 0]), where),
        joint=joint,
        inertial=inertial,
        geoms=geoms,
    )


def load_robot_spec(path: str | Path | None = None) -> RobotSpec:
    """Load and validate the G1 model spec (default ``config/robot/g1.yaml``)."""
    path = Path(path) if path is not None else DEFAULT_SPEC_PATH
    if not path.exists():
        raise ConfigError(f"robot spec {path} does not exist")
    with open(path) as f:
        data = yaml.safe_load(f) or {}
    where = path.name
    known = {"name", "motors", "sdk_joint_order", "default_pose", "frames", "camera", "contact", "bodies"}
    for k in data:
        if k not in known:
            raise ConfigError(f"{where}: unknown key '{k}' (known keys: {', '.join(sorted(known))})")
    for k in known:
        if k not in data:
            raise ConfigError(f"{where}: missing section '{k}'")
    motors = {n: load_dataclass(Motor, m, f"{where}:motors.{n}") for n, m in data["motors"].items()}
    bodies: list[Body] = []
    seen: set[str] = set()
    for name, bd in data["bodies"].items():
        b = _parse_body(name, bd, motors, f"{where}:bodies.{name}")
        if not bodies and b.parent is not None:
            raise ConfigError(f"{where}: the first body must be the root (parent: null), got '{name}'")
        if bodies and b.parent not in seen:
            raise ConfigError(f"{where}: body '{name}' has parent '{b.parent}', which is not listed before it")
        if bodies and b.joint is None:
            raise ConfigError(f"{where}: body '{name}' needs a joint (only the root has none)")
        seen.add(name)
        bodies.append(b)
    joint_names = [b.joint.name for b in bodies if b.joint is not None]
    if len(set(joint_names)) != len(joint_names):
        raise ConfigError(f"{where}: joint names must be unique")
    order = tuple(data["sdk_joint_order"])
    if sorted(order) != sorted(joint_names) or len(set(order)) != len(order):
        missing = sorted(set(joint_names) - set(order))
        extra = sorted(set(order) - set(joint_names))
        raise ConfigError(f"{where}: sdk_joint_order must list every joint once (missing {missing}, unknown {extra})")
    pose = {}
    joints = {b.joint.name: b.joint for b in bodies if b.joint is not None}
    for j, v in (data["default_pose"] or {}).items():
        if j not in joints:
            raise ConfigError(f"{where}: default_pose names unknown joint '{j}'")
        lo, hi = joints[j].range
        if not lo <= float(v) <= hi:
            raise ConfigError(f"{where}: default_pose {j} = {v} is outside its range [{lo}, {hi}]")
        pose[j] = float(v)
    frames = {}
    for n, fd in data["frames"].items():
        fr = load_dataclass(Frame, fd, f"{where}:frames.{n}")
        if fr.parent not in seen:
            raise ConfigError(f"{where}: frame '{n}' has unknown parent body '{fr.parent}'")
        frames[n] = dataclasses.replace(fr, pos=_vec(fr.pos, 3, f"{where}:frames.{n}.pos"),
                                        quat=_normalized_quat(fr.quat, f"{where}:frames.{n}"))
    cam = load_dataclass(Camera, data["camera"], f"{where}:camera")
    if cam.parent not in seen:
        raise ConfigError(f"{where}: camera parent '{cam.parent}' is not a body")
    cam = dataclasses.replace(cam, pos=_vec(cam.pos, 3, f"{where}:camera.pos"))
    contact = load_dataclass(Contact, data["contact"], f"{where}:contact")
    contact = dataclasses.replace(contact, hand_friction=_vec(contact.hand_friction, 3, "contact.hand_friction"),
                                  foot_friction=_vec(contact.foot_friction, 3, "contact.foot_friction"))
    return RobotSpec(
        name=str(data["name"]),
        motors=motors,
        sdk_joint_order=order,
        default_pose=pose,
        frames=frames,
        camera=cam,
        contact=contact,
        bodies=tuple(bodies),
        source=path,
    )
