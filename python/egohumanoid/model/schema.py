"""The schema of the G1 model spec (``config/robot/g1.yaml``): frozen dataclasses and look-ups.

:func:`egohumanoid.model.load_robot_spec` (``parse.py``) is the only reader of the YAML file and
builds a :class:`RobotSpec`; everything else (the MJCF/URDF/C++ generators, the fake robot, the
aligners) asks the spec. Conventions (frames, joint order, camera) are documented in the YAML.

Usage::

    spec = load_robot_spec()
    spec.sdk_joint_order[15]            # 'left_shoulder_pitch_joint'
    spec.group("left_arm")              # the 7 left arm joint names, SDK order
    spec.limits("left_elbow_joint")     # (lower, upper) [rad]
    spec.hand_posture("closed")         # 14 Dex3 angles [rad], left 7 then right 7
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from egohumanoid.model import camera as _camera
from egohumanoid.model import kinematics as _kin

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]  # w, x, y, z

GEOM_TYPES = ("capsule", "cylinder", "box", "sphere")
GEOM_ROLES = ("visual", "collision")
GEOM_COLORS = ("dark", "light")
#: The joint groups of ``joint_groups`` in the YAML, in SDK order, and their sizes.
JOINT_GROUPS = {"legs": 12, "waist": 3, "left_arm": 7, "right_arm": 7, "left_hand": 7, "right_hand": 7}
#: Named Dex3 postures the spec must give (``hand_postures``).
HAND_POSTURES = ("open", "closed")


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
    """Mass [kg], centre of mass [m], principal axes (w x y z) and principal moments [kg m^2].

    Canonical once parsed (``canonical.canonical_inertial``): moments ascending, a right-handed frame
    with a fixed sign rule, so one tensor has one representation on every machine.
    """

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
    width_px: int  # render size of the head camera [px] (the sim renders it; the policy client expects it)
    height_px: int


@dataclasses.dataclass(frozen=True)
class Contact:
    """Contact parameters of the hands' and feet's collision geoms."""

    hand_condim: int
    hand_friction: Vec3
    foot_friction: Vec3


@dataclasses.dataclass(frozen=True)
class RobotSpec:
    """The whole model: motor groups, SDK joint order and groups, default pose, hand postures,
    bodies in tree order, frames, camera."""

    name: str
    motors: Mapping[str, Motor]
    sdk_joint_order: tuple[str, ...]
    joint_groups: Mapping[str, tuple[int, int]]  # group -> [start, stop) in sdk_joint_order
    default_pose: Mapping[str, float]
    hand_postures: Mapping[str, tuple[float, ...]]  # name -> 14 angles [rad], left 7 then right 7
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

    def motor(self, joint: str) -> Motor:
        return self.motors[self.joints[joint].motor]

    def limits(self, joint: str) -> tuple[float, float]:
        return self.joints[joint].range

    def group(self, name: str) -> tuple[str, ...]:
        """The joint names of one group of ``JOINT_GROUPS`` ('legs', 'waist', 'left_arm', ...), SDK order."""
        if name not in self.joint_groups:
            raise KeyError(f"no joint group '{name}' (groups: {', '.join(self.joint_groups)})")
        a, b = self.joint_groups[name]
        return self.sdk_joint_order[a:b]

    @property
    def body_joint_names(self) -> tuple[str, ...]:
        """The 29 body joints in SDK order (LowCmd/LowState): everything before the left hand."""
        return self.sdk_joint_order[: self.joint_groups["left_hand"][0]]

    @property
    def all_hand_joint_names(self) -> tuple[str, ...]:
        """The 14 Dex3 joints, left 7 then right 7, HandCmd order."""
        return self.group("left_hand") + self.group("right_hand")

    def hand_joint_names(self, side: str) -> tuple[str, ...]:
        """The 7 Dex3 joints of one hand ('left' or 'right') in HandCmd order."""
        if side not in ("left", "right"):
            raise ValueError(f"side must be 'left' or 'right', got {side!r}")
        return self.group(f"{side}_hand")

    def hand_posture(self, name: str) -> np.ndarray:
        """(14,) Dex3 angles [rad] of a named posture ('open', 'closed'), left 7 then right 7."""
        if name not in self.hand_postures:
            raise KeyError(f"no hand posture '{name}' (postures: {', '.join(self.hand_postures)})")
        return np.array(self.hand_postures[name])

    def default_q(self) -> dict[str, float]:
        """The default standing pose: every joint name -> angle [rad]."""
        return {j: float(self.default_pose.get(j, 0.0)) for j in self.sdk_joint_order}

    # ---- body-tree kinematics (pelvis frame; for the generator, see kinematics.py) ------------
    def body_poses(self, q: Mapping[str, float] | None = None) -> dict[str, np.ndarray]:
        """Pose (4x4) of every body frame in the root (pelvis) frame for joint angles ``q`` [rad]."""
        return _kin.body_poses(self, q)

    def frame_pose(self, name: str, q: Mapping[str, float] | None = None) -> np.ndarray:
        """Pose (4x4) of a fixed frame (e.g. 'left_ee') in the pelvis frame."""
        f = self.frames[name]
        return self.body_poses(q)[f.parent] @ _kin.transform(f.pos, _kin.quat_to_matrix(f.quat))

    def standing_pelvis_height(self) -> float:
        """Pelvis height [m] at which the lowest collision geom touches z = 0 in the default pose."""
        return _kin.standing_pelvis_height(self)

    @property
    def total_mass(self) -> float:
        return sum(b.inertial.mass for b in self.bodies)

    # ---- the head camera (conventions in camera.py) ------------------------------------------
    def camera_rotation_mujoco(self) -> np.ndarray:
        """Rotation of the MuJoCo camera frame (x right, y up, looking along -z) in its parent body."""
        return _camera.pitched_mujoco_camera(self.camera.pitch_down_deg)

    def camera_rotation_opencv(self) -> np.ndarray:
        """Rotation of the OpenCV optical frame (x right, y down, z forward) in the camera's parent body."""
        return _camera.mujoco_to_opencv_rotation(self.camera_rotation_mujoco())

    def camera_intrinsics(self, width: int, height: int) -> np.ndarray:
        """OpenCV 3x3 K of the head camera rendered at ``width`` x ``height`` [px] (camera.py's convention)."""
        return _camera.intrinsics_from_fovy(self.camera.fovy_deg, width, height)

    def camera_pose_opencv(self, q: Mapping[str, float] | None = None) -> np.ndarray:
        """Pose (4x4) of the OpenCV optical frame of the head camera in the pelvis frame."""
        c = self.camera
        return self.body_poses(q)[c.parent] @ _kin.transform(c.pos, self.camera_rotation_opencv())
