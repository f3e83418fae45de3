"""Reading and validating ``config/robot/g1.yaml``: :func:`load_robot_spec`, the only reader of it.

Every section is checked (unknown keys, ranges, units, tree order, the joint groups' sizes, hand
postures within the joints' ranges) and a problem is a :class:`~egohumanoid.config.ConfigError`
naming the file, the key and what to fix.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from pathlib import Path

import yaml

from egohumanoid.config import ConfigError, load_dataclass
from egohumanoid.model.canonical import canonical_inertial, norm, unit_quat
from egohumanoid.model.schema import (
    GEOM_COLORS,
    GEOM_ROLES,
    GEOM_TYPES,
    HAND_POSTURES,
    JOINT_GROUPS,
    Body,
    Camera,
    Contact,
    Frame,
    Geom,
    Inertial,
    Joint,
    Motor,
    Quat,
    RobotSpec,
)
from egohumanoid.paths import CONFIG_DIR

#: Default location of the spec.
DEFAULT_SPEC_PATH = CONFIG_DIR / "robot" / "g1.yaml"


def _normalized_quat(q, where: str) -> Quat:
    """The canonical unit quaternion (:func:`~egohumanoid.model.canonical.unit_quat`) of a spec entry."""
    if not isinstance(q, (list, tuple)) or len(q) != 4 or not all(math.isfinite(float(c)) for c in q):
        raise ConfigError(f"{where}: quat must be 4 finite numbers (w x y z), not all zero; got {q!r}")
    try:
        return unit_quat(q)
    except ValueError:
        raise ConfigError(f"{where}: quat must be 4 finite numbers (w x y z), not all zero; got {q!r}") from None


def _vec(v, n: int, where: str) -> tuple[float, ...]:
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise ConfigError(f"{where}: expected a list of {n} numbers, got {v!r}")
    out = tuple(float(x) for x in v)
    if not all(math.isfinite(x) for x in out):
        raise ConfigError(f"{where}: values must be finite, got {v!r}")
    return out


def _parse_geom(d, where: str) -> Geom:
    g = load_dataclass(Geom, d, where)
    if g.type not in GEOM_TYPES:
        raise ConfigError(f"{where}: geom type must be one of {GEOM_TYPES}, got '{g.type}'")
    if g.role not in GEOM_ROLES:
        raise ConfigError(f"{where}: geom role must be one of {GEOM_ROLES}, got '{g.role}'")
    if g.color not in GEOM_COLORS:
        raise ConfigError(f"{where}: geom color must be one of {GEOM_COLORS}, got '{g.color}'")
    need = {
        "capsule": ("fromto", "radius"),
        "cylinder": ("fromto", "radius"),
        "box": ("pos", "half_size"),
        "sphere": ("pos", "radius"),
    }[g.type]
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
        axis = _vec(joint.axis, 3, f"{where}.joint.axis")
        if abs(norm(axis) - 1.0) > 1e-9:
            raise ConfigError(f"{where}.joint.axis must be a unit vector, got {list(axis)}")
        lo, hi = _vec(joint.range, 2, f"{where}.joint.range")
        if not lo < hi:
            raise ConfigError(f"{where}.joint.range must be [lower, upper] with lower < upper, got {[lo, hi]}")
        if joint.motor not in motors:
            raise ConfigError(f"{where}.joint.motor '{joint.motor}' is not a motor group ({', '.join(motors)})")
        joint = dataclasses.replace(joint, axis=axis, range=(lo, hi))
    if "inertial" not in d:
        raise ConfigError(f"{where}: every body needs an 'inertial'")
    inertial = load_dataclass(Inertial, d["inertial"], f"{where}.inertial")
    moments = _vec(inertial.diaginertia, 3, f"{where}.inertial.diaginertia")
    if inertial.mass <= 0 or min(moments) <= 0:
        raise ConfigError(f"{where}.inertial: mass and diaginertia must be positive")
    # one representation of the tensor: moments ascending, a canonical principal frame
    moments, frame = canonical_inertial(moments, _normalized_quat(inertial.quat, f"{where}.inertial"))
    inertial = dataclasses.replace(
        inertial, pos=_vec(inertial.pos, 3, f"{where}.inertial.pos"), diaginertia=moments, quat=frame
    )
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


def _parse_groups(d, order: tuple[str, ...], where: str) -> dict[str, tuple[int, int]]:
    if not isinstance(d, dict) or list(d) != list(JOINT_GROUPS):
        raise ConfigError(
            f"{where}: joint_groups must list exactly {', '.join(JOINT_GROUPS)} in that order, "
            f"got {list(d) if isinstance(d, dict) else d!r}"
        )
    out: dict[str, tuple[int, int]] = {}
    at = 0
    for name, size in JOINT_GROUPS.items():
        a, b = (int(x) for x in _vec(d[name], 2, f"{where}:joint_groups.{name}"))
        if a != at or b - a != size:
            raise ConfigError(
                f"{where}: joint_groups.{name} must be [{at}, {at + size}) ({size} joints right after "
                f"the previous group), got [{a}, {b})"
            )
        out[name] = (a, b)
        at = b
    if at != len(order):
        raise ConfigError(f"{where}: joint_groups cover {at} joints but sdk_joint_order has {len(order)}")
    return out


def _parse_postures(d, hands: tuple[str, ...], joints: Mapping[str, Joint], where: str) -> dict[str, tuple[float, ...]]:
    if not isinstance(d, dict) or sorted(d) != sorted(HAND_POSTURES):
        raise ConfigError(
            f"{where}: hand_postures must give exactly {', '.join(HAND_POSTURES)}, got "
            f"{sorted(d) if isinstance(d, dict) else d!r}"
        )
    out = {}
    for name in HAND_POSTURES:
        angles = d[name] or {}
        for j in angles:
            if j not in hands:
                raise ConfigError(f"{where}: hand_postures.{name} names '{j}', which is not a Dex3 hand joint")
        q = []
        for j in hands:
            v = float(angles.get(j, 0.0))
            lo, hi = joints[j].range
            if not (math.isfinite(v) and lo <= v <= hi):
                raise ConfigError(f"{where}: hand_postures.{name}.{j} = {v} is outside its range [{lo}, {hi}]")
            q.append(v)
        out[name] = tuple(q)
    return out


def load_robot_spec(path: str | Path | None = None) -> RobotSpec:
    """Load and validate the G1 model spec (default ``config/robot/g1.yaml``)."""
    path = Path(path) if path is not None else DEFAULT_SPEC_PATH
    if not path.exists():
        raise ConfigError(f"robot spec {path} does not exist")
    with open(path) as f:  # libyaml's parser where PyYAML has it: the same data, ~7x less CPU on this file
        data = yaml.load(f, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader)) or {}
    where = path.name
    known = {
        "name",
        "motors",
        "sdk_joint_order",
        "joint_groups",
        "default_pose",
        "hand_postures",
        "frames",
        "camera",
        "contact",
        "bodies",
    }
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
    groups = _parse_groups(data["joint_groups"], order, where)
    pose = {}
    joints = {b.joint.name: b.joint for b in bodies if b.joint is not None}
    hands = order[groups["left_hand"][0] : groups["right_hand"][1]]
    postures = _parse_postures(data["hand_postures"], hands, joints, where)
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
        frames[n] = dataclasses.replace(
            fr, pos=_vec(fr.pos, 3, f"{where}:frames.{n}.pos"), quat=_normalized_quat(fr.quat, f"{where}:frames.{n}")
        )
    cam = load_dataclass(Camera, data["camera"], f"{where}:camera")
    if cam.parent not in seen:
        raise ConfigError(f"{where}: camera parent '{cam.parent}' is not a body")
    if not (cam.width_px > 0 and cam.height_px > 0):
        raise ConfigError(
            f"{where}: camera width_px and height_px must be positive, got {cam.width_px}x{cam.height_px}"
        )
    cam = dataclasses.replace(cam, pos=_vec(cam.pos, 3, f"{where}:camera.pos"))
    contact = load_dataclass(Contact, data["contact"], f"{where}:contact")
    contact = dataclasses.replace(
        contact,
        hand_friction=_vec(contact.hand_friction, 3, "contact.hand_friction"),
        foot_friction=_vec(contact.foot_friction, 3, "contact.foot_friction"),
    )
    return RobotSpec(
        name=str(data["name"]),
        motors=motors,
        sdk_joint_order=order,
        joint_groups=groups,
        default_pose=pose,
        hand_postures=postures,
        frames=frames,
        camera=cam,
        contact=contact,
        bodies=tuple(bodies),
        source=path,
    )


@functools.lru_cache(maxsize=1)
def head_camera_size() -> tuple[int, int]:
    """(width, height) [px] the head camera renders at: the default spec's ``camera.width_px/height_px``."""
    c = load_robot_spec().camera
    return c.width_px, c.height_px
