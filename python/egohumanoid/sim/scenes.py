"""Scenes for the fake G1: the project's robot MJCF plus a floor and, per scene, props.

The robot's floating base becomes a mocap body: the base follower (sim/base.py) sets the pelvis
pose every step (the stand-in for the learned whole-body controller), the legs are posed
kinematically by the gait (sim/gait.py), and the waist, arms and hands are simulated under PD
control. The robot's own actuators are removed: the fake applies the commanded PD torques itself,
clipped to the actuators' force ranges.

Scenes: ``empty`` (floor only) and ``table`` (a table in front of the robot with a bottle-sized
box that the left hand can grasp). ``get_scene(name)`` suggests the closest name on a typo.
``file:PATH`` loads a scene file (a task scene written by ``egohumanoid tasks scene``): see
``build_from_file``.
"""

from __future__ import annotations

import difflib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from egohumanoid.sim.config import SimConfig
from egohumanoid.sim.robot_model import (
    ARM_IDX,
    BODY_JOINTS,
    HAND_JOINTS,
    LEG_IDX,
    NUM_BODY,
    NUM_HAND,
    WAIST_IDX,
    JointMap,
    default_standing_pose,
    resolve_path,
)

#: Where the table scene puts the box relative to the left palm site in the standing pose,
#: in the base frame [m] (scripted:grasp reaches by this offset).
TABLE_OBJECT_OFFSET_M = np.array([0.12, 0.0, 0.0])
#: Half sizes of the graspable bottle-like box [m]: tall enough that the fingers clear the table.
TABLE_OBJECT_HALF_M = np.array([0.03, 0.03, 0.09])


@dataclass
class Scene:
    """A compiled scene and what the fake robot needs to drive it."""

    name: str
    model: mujoco.MjModel
    joints: JointMap
    root_body: int  # the pelvis (a mocap body)
    mocap_id: int
    standing_q: np.ndarray  # (29,) [rad]
    standing_hand_q: np.ndarray  # (14,) [rad]
    standing_height_m: float
    default_kp: np.ndarray  # (29,) PD gains until the first joint command [N m / rad]
    default_kd: np.ndarray  # (29,) [N m s / rad]
    default_hand_kp: np.ndarray  # (14,)
    default_hand_kd: np.ndarray
    objects: dict[str, int] = field(default_factory=dict)  # graspable object name -> body id
    held_at_start: dict[str, str] = field(default_factory=dict)  # "left"/"right" -> object held at t = 0
    meta: dict = field(default_factory=dict)  # a scene file's metadata (ego_scene text), else empty


@dataclass(frozen=True)
class RobotFacts:
    """What the fake takes from the robot MJCF before turning it into a fake: per joint name the
    torque limit [N m] and the default PD gains of its actuator, and the standing keyframe."""

    force: dict[str, float]
    kp: dict[str, float]
    kd: dict[str, float]
    stand_q: dict[str, float]  # joint name -> standing position [rad] (keyframe `stand`)
    stand_height_m: float | None  # pelvis height in the keyframe [m]
    root_name: str


def _load_robot_spec(cfg: SimConfig) -> tuple[mujoco.MjSpec, RobotFacts]:
    path = resolve_path(cfg.model.robot_mjcf)
    if not path.exists():
        raise FileNotFoundError(
            f"robot model {path} not found: generate it (egohumanoid model generate) "
            "or set model.robot_mjcf in config/sim.yaml"
        )
    spec = mujoco.MjSpec.from_file(str(path))
    original = spec.compile()
    force: dict[str, float] = {}
    kp: dict[str, float] = {}
    kd: dict[str, float] = {}
    for a in range(original.nu):
        if original.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
            continue
        j = original.actuator_trnid[a, 0]
        name = original.joint(j).name
        lim = float(np.max(np.abs(original.actuator_forcerange[a]))) if original.actuator_forcelimited[a] else 0.0
        if lim == 0.0 and original.jnt_actfrclimited[j]:
            lim = float(np.max(np.abs(original.jnt_actfrcrange[j])))
        if lim > 0:
            force[name] = lim * cfg.pd.torque_limit_scale
        if original.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_AFFINE:  # position actuator
            kp[name] = float(original.actuator_gainprm[a, 0])
            kd[name] = float(-original.actuator_biasprm[a, 2])
    stand_q: dict[str, float] = {}
    stand_height = None
    key = mujoco.mj_name2id(original, mujoco.mjtObj.mjOBJ_KEY, "stand")
    if key >= 0:
        qpos = original.key_qpos[key]
        for j in range(original.njnt):
            adr = original.jnt_qposadr[j]
            if original.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
                stand_q[original.joint(j).name] = float(qpos[adr])
            elif original.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE and original.jnt_bodyid[j] > 0:
                stand_height = float(qpos[adr + 2])
    for k in list(spec.keys):
        spec.delete(k)
    for act in list(spec.actuators):
        spec.delete(act)
    root = None
    for body in spec.worldbody.bodies:
        free = [j for j in body.joints if j.type == mujoco.mjtJoint.mjJNT_FREE]
        if free:
            root = body
            for j in free:
                spec.delete(j)
            break
    if root is None:
        raise ValueError(f"{path}: no floating-base body (a child of the world with a free joint)")
    root.mocap = True
    # Gravity compensation on the simulated (upper) body, as the robot's arm controller adds it as
    # feed-forward torque: without it a PD arm sags by several centimetres.
    for body in spec.bodies:
        if body.name and body.name != "world":
            body.gravcomp = 1.0
    return spec, RobotFacts(force, kp, kd, stand_q, stand_height, root.name)


def _add_floor(spec: mujoco.MjSpec) -> None:
    has_plane = any(g.type == mujoco.mjtGeom.mjGEOM_PLANE for g in spec.worldbody.geoms)
    if not has_plane:
        spec.add_texture(
            name="ego_floor_tex",
            type=mujoco.mjtTexture.mjTEXTURE_2D,
            builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
            rgb1=[0.55, 0.6, 0.65],
            rgb2=[0.35, 0.4, 0.45],
            width=256,
            height=256,
        )
        spec.add_material(name="ego_floor_mat", textures=["", "ego_floor_tex"], texrepeat=[4, 4], texuniform=True)
        spec.worldbody.add_geom(
            name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], material="ego_floor_mat"
        )
    if not any(True for _ in spec.worldbody.lights):
        spec.worldbody.add_light(name="ego_sun", pos=[0, 0, 3], dir=[0, 0, -1], castshadow=False)


def _standing_site(
    model: mujoco.MjModel, joints: JointMap, root: int, q: np.ndarray, hand_q: np.ndarray, height: float, site: str
) -> np.ndarray:
    data = mujoco.MjData(model)
    data.qpos[joints.body_qpos] = q
    data.qpos[joints.hand_qpos] = hand_q
    data.mocap_pos[model.body_mocapid[root]] = (0.0, 0.0, height)
    mujoco.mj_kinematics(model, data)
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    if sid < 0:
        raise ValueError(
            f"the robot model has no site '{site}' (model.left_ee_site / right_ee_site in config/sim.yaml)"
        )
    return data.site_xpos[sid].copy()


def _default_gains(cfg: SimConfig, facts: RobotFacts) -> tuple[np.ndarray, ...]:
    """(29,) kp, kd and (14,) hand kp, kd: the model's actuator gains (config/robot), else sim.yaml."""
    pd = cfg.pd
    kp = np.zeros(NUM_BODY)
    kd = np.zeros(NUM_BODY)
    kp[WAIST_IDX], kd[WAIST_IDX] = pd.waist_kp, pd.waist_kd
    kp[ARM_IDX], kd[ARM_IDX] = pd.arm_kp, pd.arm_kd
    for w in (19, 20, 21, 26, 27, 28):
        kp[w], kd[w] = pd.wrist_kp, pd.wrist_kd
    hkp = np.full(NUM_HAND, pd.hand_kp)
    hkd = np.full(NUM_HAND, pd.hand_kd)
    for names, gp, gd in ((BODY_JOINTS, kp, kd), (HAND_JOINTS, hkp, hkd)):
        for i, n in enumerate(names):
            if n in facts.kp:
                gp[i], gd[i] = facts.kp[n], facts.kd[n]
    kp[LEG_IDX] = 0.0  # legs are posed kinematically by the gait
    kd[LEG_IDX] = 0.0
    return kp, kd, hkp, hkd


def _finish(
    name: str,
    spec: mujoco.MjSpec,
    cfg: SimConfig,
    facts: RobotFacts,
    objects: tuple[str, ...] = (),
    held_at_start: dict[str, str] | None = None,
    meta: dict | None = None,
) -> Scene:
    spec.option.timestep = cfg.physics.timestep_s
    model = spec.compile()
    joints = JointMap.build(model, facts.force)
    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, facts.root_name)
    q, hand_q = default_standing_pose()
    if facts.stand_q:
        q = np.array([facts.stand_q.get(n, v) for n, v in zip(BODY_JOINTS, q)])
        hand_q = np.array([facts.stand_q.get(n, v) for n, v in zip(HAND_JOINTS, hand_q)])
    q = np.clip(q, joints.body_range[:, 0], joints.body_range[:, 1])
    hand_q = np.clip(hand_q, joints.hand_range[:, 0], joints.hand_range[:, 1])
    height = facts.stand_height_m if facts.stand_height_m is not None else cfg.base.standing_height_m
    height = float(np.clip(height, cfg.base.min_height_m, cfg.base.max_height_m))
    obj = {o: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, o) for o in objects}
    missing = [o for o, b in obj.items() if b < 0]
    if missing:
        raise ValueError(f"scene '{name}': graspable object(s) {', '.join(missing)} are not bodies of the model")
    kp, kd, hkp, hkd = _default_gains(cfg, facts)
    return Scene(
        name,
        model,
        joints,
        root,
        int(model.body_mocapid[root]),
        q,
        hand_q,
        height,
        kp,
        kd,
        hkp,
        hkd,
        obj,
        dict(held_at_start or {}),
        dict(meta or {}),
    )


def build_empty(cfg: SimConfig) -> Scene:
    spec, facts = _load_robot_spec(cfg)
    _add_floor(spec)
    return _finish("empty", spec, cfg, facts)


def build_table(cfg: SimConfig) -> Scene:
    """A table whose top is 9 cm below the left palm in the standing pose, with a box on it
    TABLE_OBJECT_OFFSET_M from the palm (base frame; the robot starts at the origin facing +x)."""
    first = build_empty(cfg)
    palm = _standing_site(
        first.model,
        first.joints,
        first.root_body,
        first.standing_q,
        first.standing_hand_q,
        first.standing_height_m,
        cfg.model.left_ee_site,
    )
    obj = palm + TABLE_OBJECT_OFFSET_M
    top = obj[2] - TABLE_OBJECT_HALF_M[2]  # 9 cm below the palm: the fingers clear it standing
    spec, facts = _load_robot_spec(cfg)
    _add_floor(spec)
    table = spec.worldbody.add_body(name="table", pos=[obj[0] + 0.12, 0.0, top / 2])
    table.add_geom(
        name="table_top", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.2, 0.45, top / 2], rgba=[0.55, 0.4, 0.25, 1]
    )
    cube = spec.worldbody.add_body(name="bottle", pos=obj.tolist())
    cube.add_freejoint(name="bottle_free")
    # contype 4 / conaffinity 5: the bottle rests on the table and floor (contype 1) but never collides
    # with the robot (contype 2, conaffinity 1), so a hand can close around it (grasp by attachment).
    cube.add_geom(
        name="bottle_geom",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=TABLE_OBJECT_HALF_M.tolist(),
        rgba=[0.85, 0.2, 0.15, 1],
        mass=0.1,
        contype=4,
        conaffinity=5,
    )
    return _finish("table", spec, cfg, facts, objects=("bottle",))


#: ``--scene file:PATH`` loads a scene file.
SCENE_FILE_PREFIX = "file:"
#: Name of the MJCF custom text element that holds a scene file's metadata (JSON).
SCENE_META_TEXT = "ego_scene"


def _attach_keeping_names(spec: mujoco.MjSpec, props: mujoco.MjSpec, frame) -> None:
    """Attach ``props`` into ``frame`` with its element names unchanged (MuJoCo warns on an empty
    prefix, so attach with a temporary one and strip it again, references included)."""
    pre = "ego_props__"
    spec.attach(props, frame=frame, prefix=pre)

    def strip(name: str) -> str:
        return name[len(pre) :] if name.startswith(pre) else name

    for elements in (
        spec.bodies,
        spec.geoms,
        spec.joints,
        spec.sites,
        spec.cameras,
        spec.lights,
        spec.materials,
        spec.textures,
        spec.texts,
        spec.frames,
    ):
        for e in elements:
            e.name = strip(e.name)
    for g in spec.geoms:
        g.material = strip(g.material)
    for m in spec.materials:
        m.textures = [strip(t) for t in m.textures]


def build_from_file(path: str | Path, cfg: SimConfig) -> Scene:
    """A scene file: an MJCF of props (floor, lights, furniture, objects, cameras) with a custom text
    element ``ego_scene`` holding JSON metadata:

    - ``name``: the scene's name; ``graspable``: body names the grasp may attach (free joints);
    - ``robot_start``: [x, y, yaw] the robot's start pose in the props' frame [m, m, rad]. The fake's
      robot always starts at the world origin facing +x, so the props are attached in the frame that
      puts that pose at the origin (a perturbed start is a moved world; only relative poses matter);
    - ``held_at_start`` (optional): {"left"|"right": object} hands that start closed on an object
      (the object must lie in a named hand's grasp zone in the standing pose; one object named for
      both hands is a two-hand hold);
    - ``head_camera_jitter`` (optional): {"pos_m": [dx, dy, dz] in the camera's parent frame,
      "pitch_rad": rotation about the camera's x axis};
    - ``handle`` (optional): {"body", "box_center", "box_half"}: a handle bar held physically (a
      constraint, sim/handle.py), not attached; its body must not be attached by the grasp.
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"scene file {p} not found (write one with: egohumanoid tasks scene --out DIR)")
    props = mujoco.MjSpec.from_file(str(p))
    text = next((t for t in props.texts if t.name == SCENE_META_TEXT), None)
    if text is None:
        raise ValueError(
            f"{p}: not a scene file (no <custom><text name='{SCENE_META_TEXT}'>); "
            "write one with: egohumanoid tasks scene"
        )
    meta = json.loads(text.data)
    for k in ("graspable", "robot_start"):
        if k not in meta:
            raise ValueError(f"{p}: scene metadata lacks '{k}'")
    x, y, yaw = (float(v) for v in meta["robot_start"])
    c, s = math.cos(yaw), math.sin(yaw)
    spec, facts = _load_robot_spec(cfg)
    frame = spec.worldbody.add_frame(
        pos=[-(c * x + s * y), s * x - c * y, 0.0], quat=[math.cos(yaw / 2), 0.0, 0.0, -math.sin(yaw / 2)]
    )
    _attach_keeping_names(spec, props, frame)
    if "handle" in meta:
        from egohumanoid.sim.handle import add_handle_constraints

        add_handle_constraints(spec, str(meta["handle"]["body"]), (cfg.model.left_ee_site, cfg.model.right_ee_site))
    jitter = meta.get("head_camera_jitter")
    if jitter:
        cam = spec.camera(cfg.model.head_camera)
        if cam is None:
            raise ValueError(f"the robot model has no camera '{cfg.model.head_camera}' to jitter")
        cam.pos = np.asarray(cam.pos) + np.asarray(jitter.get("pos_m", [0, 0, 0]), dtype=float)
        a = float(jitter.get("pitch_rad", 0.0))
        out = np.empty(4)
        mujoco.mju_mulQuat(out, np.asarray(cam.quat, dtype=float), np.array([math.cos(a / 2), math.sin(a / 2), 0, 0]))
        cam.quat = out
    held = dict(meta.get("held_at_start", {}))
    bad = [h for h in held if h not in ("left", "right")]
    if bad:
        raise ValueError(f"{p}: held_at_start keys must be 'left' or 'right', got {bad}")
    return _finish(
        str(meta.get("name", p.stem)), spec, cfg, facts, objects=tuple(meta["graspable"]), held_at_start=held, meta=meta
    )


SCENES: dict[str, Callable[[SimConfig], Scene]] = {"empty": build_empty, "table": build_table}


def get_scene(name: str, cfg: SimConfig) -> Scene:
    """Build scene ``name`` (or a scene file ``file:PATH``); a typo gets the closest known name suggested."""
    if name.startswith(SCENE_FILE_PREFIX):
        return build_from_file(name[len(SCENE_FILE_PREFIX) :], cfg)
    if name not in SCENES:
        close = difflib.get_close_matches(name, list(SCENES), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ValueError(f"unknown scene '{name}'{hint}; known scenes: {', '.join(SCENES)}, or file:PATH")
    return SCENES[name](cfg)


def scene_names() -> list[str]:
    return list(SCENES)


def model_path(cfg: SimConfig) -> Path:
    return resolve_path(cfg.model.robot_mjcf)
