"""The kinematic human acting in a task scene: the scene file's props (furniture, objects, under
MuJoCo physics) plus the human's forearms, palms and fingers as mocap capsules posed per frame.

Objects move with the hands while held (kinematic carry, as the fake robot's grasp does: an object
is taken when a hand's curl passes ``close_curl`` with the palm inside the object's grip box grown
by the predicates' ``palm_margin_m``, and released with the hand's velocity when the curl drops
below ``open_curl``); released objects fall, slide and settle under physics. Objects named in the
scene's ``held_at_start`` start in those hands. A scene's handle bar (metadata ``handle``: the cart's)
is held physically instead, as the robot holds it (sim/handle.py ``HandleCoupling``, the same code):
each palm has an invisible mocap body that follows it, coupled to the handle's body by a MuJoCo
``connect`` equality while that hand is closed on the bar, so the cart moves only by the constraint's
forces (its casters' friction, inertia and tipping still act), never posed kinematically. Success is
scored by the task's own stage detectors (tasks/tracker.py) on a ``TaskState`` read from this scene
(tasks/state.py ``SceneReader``) with the human's pelvis, palms and finger curl in the robot's place.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from egohumanoid.demos.human_body import BodyShape, skeleton
from egohumanoid.demos.human_motion import Motion
from egohumanoid.formats.human_hdf5 import BODY, FINGERS, HAND
from egohumanoid.formats.synthetic import hand_joints_in_ee
from egohumanoid.geometry.so3 import make_poses, rot_z
from egohumanoid.sim.config import GraspConfig, HandleConfig
from egohumanoid.tasks.config import default_config
from egohumanoid.tasks.state import SceneReader, TaskState

SKIN_RGBA = (0.80, 0.62, 0.50, 1.0)
FOREARM_RADIUS = 0.032 / 1.7  # per m of body height
PALM_RADIUS = 0.018 / 1.7
FINGER_RADIUS = 0.009 / 1.7
FOREARM_DRAWN = 0.6  # share of the forearm drawn from the wrist (the rest is out of view)
CAMERA = "human_view"
HANDS = ("left", "right")


def grip_site(side: str) -> str:
    """The site on the mocap body that follows a palm and holds a handle bar (``HandleCoupling``)."""
    return f"human_{side}_grip"


def hand_segments() -> list[tuple[int, int, str]]:
    """(joint a, joint b, kind) per capsule of one hand: palm outline and finger bones."""
    segs = [
        (HAND[a], HAND[b], "palm")
        for a, b in (
            ("wrist", "index_metacarpal"),
            ("wrist", "little_metacarpal"),
            ("index_proximal", "little_proximal"),
            ("wrist", "thumb_metacarpal"),
            ("wrist", "middle_proximal"),
        )
    ]
    for idx in FINGERS.values():
        segs += [(a, b, "finger") for a, b in zip(idx[:-1], idx[1:])]
    return segs


def _z_to(d: np.ndarray) -> np.ndarray:
    """(N, 3) unit directions -> (N, 4) w x y z quaternions rotating +z onto them."""
    w = 1.0 + d[:, 2]
    q = np.stack([w, -d[:, 1], d[:, 0], np.zeros(len(d))], axis=1)
    q[w < 1e-8] = (0.0, 1.0, 0.0, 0.0)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def read_scene_meta(path: str | Path) -> dict:
    props = mujoco.MjSpec.from_file(str(path))
    text = next((t for t in props.texts if t.name == "ego_scene"), None)
    if text is None:
        raise ValueError(
            f"{path}: not a task scene file (no ego_scene metadata); write one with egohumanoid tasks scene"
        )
    return json.loads(text.data)


@dataclass
class Grip:
    hands: tuple[int, ...]
    rel: np.ndarray  # object pose in the grip frame (4x4)


@dataclass
class SimRecord:
    """What the simulation produced: the detectors' verdict and the states to render."""

    result: object  # tasks.tracker.TrialResult
    frame_t: np.ndarray  # (F,) frame times [s]
    frame_qpos: np.ndarray  # (F, nq) scene state at each frame
    events: list = field(default_factory=list)  # (t, event, hand(s), object)
    object_paths: dict = field(default_factory=dict)  # object -> (F, 3) positions at the frames


class HumanScene:
    """One task scene with the human's hands in it; renders the head camera (RGB, z-depth)."""

    def __init__(self, scene_path: str | Path, shape: BodyShape):
        self.path = Path(scene_path)
        spec = mujoco.MjSpec.from_file(str(self.path))
        self.meta = read_scene_meta(self.path)
        self.shape = shape
        h = shape.height_m
        rest = hand_joints_in_ee(np.zeros(1), "right")[0] * shape.hand_scale
        self.segs = hand_segments()
        G = mujoco.mjtGeom
        for side in ("left", "right"):
            b = spec.worldbody.add_body(name=f"human_{side}_forearm", mocap=True)
            b.add_geom(
                type=G.mjGEOM_CAPSULE,
                size=[FOREARM_RADIUS * h, FOREARM_DRAWN * shape.forearm / 2, 0],
                rgba=list(SKIN_RGBA),
                contype=0,
                conaffinity=0,
            )
            for j, (a, c, kind) in enumerate(self.segs):
                r = (PALM_RADIUS if kind == "palm" else FINGER_RADIUS) * h
                half = max(float(np.linalg.norm(rest[c] - rest[a])) / 2, 1e-3)
                b = spec.worldbody.add_body(name=f"human_{side}_seg{j}", mocap=True)
                b.add_geom(type=G.mjGEOM_CAPSULE, size=[r, half, 0], rgba=list(SKIN_RGBA), contype=0, conaffinity=0)
        if "handle" in self.meta:  # invisible palm bodies that hold the bar by connect equalities
            from egohumanoid.sim.handle import add_handle_constraints

            for side in HANDS:
                spec.worldbody.add_body(name=grip_site(side), mocap=True).add_site(name=grip_site(side))
            add_handle_constraints(spec, str(self.meta["handle"]["body"]), tuple(grip_site(s) for s in HANDS))
        spec.worldbody.add_camera(name=CAMERA, pos=[0, 0, 1.5])
        self.model = spec.compile()
        self.model.vis.quality.offsamples = 0
        self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, 1280)
        self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, 720)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.mocap = {
            side: [int(m.body(f"human_{side}_forearm").mocapid[0])]
            + [int(m.body(f"human_{side}_seg{j}").mocapid[0]) for j in range(len(self.segs))]
            for side in ("left", "right")
        }
        self.grip_sites = (
            tuple(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, grip_site(s)) for s in HANDS)
            if "handle" in self.meta
            else None
        )
        self.grip_mocap = tuple(int(m.body(grip_site(s)).mocapid[0]) for s in HANDS) if self.grip_sites else None
        self.reader = SceneReader(m, self.meta, self.meta.get("name", self.path.stem))
        self.free = {}
        for name in self.meta.get("graspable", []):
            b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
            j = m.body_jntadr[b]
            self.free[name] = (b, int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j]))
        self._renderers: dict = {}

    # ---- simulation -------------------------------------------------------------------------
    def _grip_frame(self, hands: tuple[int, ...], ee: np.ndarray, yaw: float) -> np.ndarray:
        if len(hands) == 1:
            return ee[hands[0]]
        return make_poses(rot_z(np.array(yaw)), ee[list(hands), :3, 3].mean(axis=0))

    def _object_pose(self, name: str) -> np.ndarray:
        b = self.free[name][0]
        return make_poses(self.data.xmat[b].reshape(3, 3).copy(), self.data.xpos[b].copy())

    def _set_object(self, name: str, T: np.ndarray, vel=None) -> None:
        _, qa, da = self.free[name]
        q = np.empty(4)
        mujoco.mju_mat2Quat(q, np.ascontiguousarray(T[:3, :3]).reshape(-1))
        self.data.qpos[qa : qa + 3] = T[:3, 3]
        self.data.qpos[qa + 3 : qa + 7] = q
        self.data.qvel[da : da + 6] = 0.0
        if vel is not None:
            self.data.qvel[da : da + 3] = vel

    def _handle_coupling(self, tracker, close_curl: float, open_curl: float):
        """The palms-to-handle coupling of a scene with a handle bar (None without one): the robot's
        ``HandleCoupling`` with the human's curl thresholds and the detectors' handle margin."""
        if self.grip_sites is None:
            return None
        from egohumanoid.sim.handle import HandleCoupling

        return HandleCoupling(
            self.model,
            self.meta["handle"],
            self.grip_sites,
            GraspConfig(close_threshold=close_curl, open_threshold=open_curl),
            HandleConfig(margin_m=tracker.ctx.task.handle_margin_m),
        )

    def simulate(
        self, motion: Motion, task: str, fps: float, close_curl: float = 0.5, open_curl: float = 0.3
    ) -> SimRecord:
        from egohumanoid.tasks.tracker import TaskTracker

        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        dt = float(m.opt.timestep)
        n = int(motion.duration_s / dt) + 1
        t = np.arange(n) * dt
        post = motion.posture(t)
        ee, curl, heading = post.ee_world, post.curl, post.heading
        tracker = TaskTracker(task)
        handle = self._handle_coupling(tracker, close_curl, open_curl)
        margin = default_config().thresholds.palm_margin_m
        det_every = max(int(round(1.0 / (tracker.cfg.common.detector_rate_hz * dt))), 1)
        frame_t = np.arange(0.0, motion.duration_s + 1e-9, 1.0 / fps)
        frame_k = np.minimum(np.round(frame_t / dt).astype(int), n - 1)
        frame_qpos = np.zeros((len(frame_t), m.nq))
        grips: dict[str, Grip] = {}
        events = []
        boxes = {k: (np.array(v["box_center"]), np.array(v["box_half"])) for k, v in self.meta["objects"].items()}
        held0: dict[str, list[int]] = {}
        for hand, obj in self.meta.get("held_at_start", {}).items():
            held0.setdefault(obj, []).append(("left", "right").index(hand))
        if handle is not None:
            d.mocap_pos[list(self.grip_mocap)] = ee[0, :, :3, 3]
        mujoco.mj_forward(m, d)
        for obj, hands in held0.items():  # into the human's hands: the grip box centred on the grip
            G = self._grip_frame(tuple(sorted(hands)), ee[0], heading[0])
            R = rot_z(np.array(heading[0]))
            T_obj = make_poses(R, G[:3, 3] - R @ boxes[obj][0])
            grips[obj] = Grip(tuple(sorted(hands)), np.linalg.inv(G) @ T_obj)
            events.append((0.0, "held_at_start", grips[obj].hands, obj))
        prev_G: dict[str, np.ndarray] = {}
        fi = 0
        prev = None
        for k in range(n):
            closed, opened = curl[k] >= close_curl, curl[k] < open_curl
            for obj in list(grips):
                g = grips[obj]
                keep = tuple(h for h in g.hands if not opened[h])
                if keep == g.hands:
                    continue
                T_obj = self._grip_frame(g.hands, ee[k], heading[k]) @ g.rel
                if keep:
                    grips[obj] = Grip(keep, np.linalg.inv(self._grip_frame(keep, ee[k], heading[k])) @ T_obj)
                else:
                    vel = (T_obj[:3, 3] - prev_G[obj][:3, 3]) / dt if obj in prev_G else None
                    del grips[obj]
                    self._set_object(obj, T_obj, vel)
                    events.append((float(t[k]), "release", g.hands, obj))
            taken = {h for g in grips.values() for h in g.hands}
            if handle is not None:
                # the kinematics of the last step are of one instant (palm and bar): anchor there
                handle.update(d, curl[k], busy=[h in taken for h in (0, 1)])
                taken |= {h for h in (0, 1) if handle.holding[h]}
                d.mocap_pos[list(self.grip_mocap)] = ee[k, :, :3, 3]
            for h in (0, 1):
                if not closed[h] or h in taken:
                    continue
                for obj, (c, half) in boxes.items():
                    if obj not in self.free:
                        continue
                    T = (
                        self._object_pose(obj)
                        if obj not in grips
                        else (self._grip_frame(grips[obj].hands, ee[k], heading[k]) @ grips[obj].rel)
                    )
                    local = T[:3, :3].T @ (ee[k, h, :3, 3] - T[:3, 3]) - c
                    if np.all(np.abs(local) <= half + margin):  # a second hand joins a one-hand grip
                        hands_now = tuple(sorted((grips[obj].hands if obj in grips else ()) + (h,)))
                        G = self._grip_frame(hands_now, ee[k], heading[k])
                        grips[obj] = Grip(hands_now, np.linalg.inv(G) @ T)
                        events.append((float(t[k]), "grasp", (h,), obj))
                        break
            for obj, g in grips.items():
                T_obj = self._grip_frame(g.hands, ee[k], heading[k]) @ g.rel
                prev_G[obj] = T_obj
                self._set_object(obj, T_obj)
            if k % det_every == 0 or (fi < len(frame_k) and frame_k[fi] == k):
                mujoco.mj_forward(m, d)
            if k % det_every == 0 and not tracker.done:
                s = self._task_state(float(t[k]), post, k, prev)
                prev = (float(t[k]), post.pelvis[k].copy(), float(heading[k]), ee[k, :, :3, 3].copy())
                tracker.update(s)
            while fi < len(frame_k) and frame_k[fi] == k:
                frame_qpos[fi] = d.qpos
                fi += 1
            mujoco.mj_step(m, d)
        if handle is not None:
            events += [
                (t_ev, "grasp" if ev == "hold" else "release", (HANDS.index(hand),), body)
                for t_ev, hand, ev, body in handle.events
            ]
            events.sort(key=lambda e: e[0])
        paths = {}
        for obj, (_, qa, _) in self.free.items():
            paths[obj] = frame_qpos[:, qa : qa + 3].copy()
        return SimRecord(tracker.result, frame_t, frame_qpos, events, paths)

    def _task_state(self, t: float, post, k: int, prev) -> TaskState:
        objects, regions, faces, contacts, _ = self.reader.read(self.model, self.data, t)
        palms = post.ee_world[k, :, :3, 3].copy()
        pel, yaw = post.pelvis[k].copy(), float(post.heading[k])
        if prev is None:
            vel, yaw_rate, palm_vel = np.zeros(3), 0.0, np.zeros((2, 3))
        else:
            dt = t - prev[0]
            vel = (pel - prev[1]) / dt
            yaw_rate = ((yaw - prev[2] + np.pi) % (2 * np.pi) - np.pi) / dt
            palm_vel = (palms - prev[3]) / dt
        return TaskState(
            t=t,
            base_pos=pel,
            base_yaw=yaw,
            base_vel=vel,
            base_yaw_rate=yaw_rate,
            palms=palms,
            palm_vel=palm_vel,
            closure=np.clip(post.curl[k], 0, 1),
            objects=objects,
            regions=regions,
            faces=faces,
            contacts=contacts,
        )

    # ---- rendering --------------------------------------------------------------------------
    def pose_avatar(self, body: np.ndarray | None, hands: np.ndarray | None) -> None:
        """Pose the forearm and hand capsules from one sample's joints (None: out of sight)."""
        d = self.data
        for k, side in enumerate(("left", "right")):
            ids = self.mocap[side]
            if body is None:
                for i in ids:
                    d.mocap_pos[i] = (0.0, 0.0, -10.0)
                continue
            h = hands[k]
            wrist, elbow = h[HAND["wrist"]], body[BODY[f"{side}_elbow"]]
            u = (elbow - wrist) / max(np.linalg.norm(elbow - wrist), 1e-6)
            d.mocap_pos[ids[0]] = wrist + u * FOREARM_DRAWN * self.shape.forearm / 2
            d.mocap_quat[ids[0]] = _z_to(u[None])[0]
            a = np.array([h[s[0]] for s in self.segs])
            b = np.array([h[s[1]] for s in self.segs])
            v = b - a
            q = _z_to(v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-9))
            for j in range(len(self.segs)):
                d.mocap_pos[ids[1 + j]] = (a[j] + b[j]) / 2
                d.mocap_quat[ids[1 + j]] = q[j]

    def render(
        self, qpos: np.ndarray, T_world_cam: np.ndarray, fovy_deg: float, hw: tuple[int, int], depth: bool = False
    ):
        """RGB (H, W, 3) uint8, and z-depth [m] (0 = nothing) with ``depth``, from a camera at
        ``T_world_cam`` (OpenCV axes) with the scene in state ``qpos`` (the avatar as posed)."""
        r = self._prepare(qpos, T_world_cam, fovy_deg, hw)
        rgb = r.render().copy()
        if not depth:
            return rgb
        return rgb, self._depth_of_last_render(r)

    def render_depth(
        self, qpos: np.ndarray, T_world_cam: np.ndarray, fovy_deg: float, hw: tuple[int, int]
    ) -> np.ndarray:
        """The z-depth alone (what ``render(..., depth=True)`` returns beside the RGB): one pass
        instead of two where the colour comes from elsewhere (the episode's video)."""
        return self._depth(self._prepare(qpos, T_world_cam, fovy_deg, hw))

    def _prepare(self, qpos, T_world_cam, fovy_deg, hw) -> mujoco.Renderer:
        from egohumanoid.align.view import camera as cam

        key = tuple(hw)
        if key not in self._renderers:
            self._renderers[key] = mujoco.Renderer(self.model, hw[0], hw[1])
        r, m, d = self._renderers[key], self.model, self.data
        d.qpos[:] = qpos
        cid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, CAMERA)
        m.cam_fovy[cid] = fovy_deg
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, cam.opencv_to_mujoco_rotation(T_world_cam[:3, :3]).reshape(-1))
        m.cam_pos[cid], m.cam_quat[cid] = T_world_cam[:3, 3], q
        mujoco.mj_forward(m, d)
        # mjv_updateScene places the lights from the camera of its previous call (the headlight
        # lags one call): update twice so a render never depends on the one before it
        for _ in range(2):
            r.update_scene(d, camera=CAMERA)
        r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        r.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        return r

    def _depth(self, r: mujoco.Renderer) -> np.ndarray:
        r.enable_depth_rendering()
        try:
            z = r.render().astype(np.float32)
        finally:
            r.disable_depth_rendering()
        return self._far_is_nothing(z)

    def _depth_of_last_render(self, r: mujoco.Renderer) -> np.ndarray:
        """The z-depth [m] of the pass ``r.render()`` just drew (its depth buffer, read back and made
        metric as ``Renderer`` does in depth mode): bit for bit ``_depth``'s second pass, at the cost
        of a read-back instead of a render (tests/python/demos/test_demos_human.py compares the two)."""
        m = self.model
        raw = np.empty((r.height, r.width), np.float32)
        mujoco.mjr_readPixels(None, raw, r._rect, r._mjr_context)  # reversed z (mjDEPTH_ZEROFAR), bottom row first
        near = np.float32(m.vis.map.znear * m.stat.extent)
        far = np.float32(m.vis.map.zfar * m.stat.extent)
        c = np.float32(-0.5) * (-(far + near) / (far - near)) - np.float32(0.5)
        d = np.float32(-0.5) * (-(np.float32(2) * far * near) / (far - near))
        return self._far_is_nothing((d / (raw[::-1].astype(np.float64) + c)).astype(np.float32))

    def _far_is_nothing(self, z: np.ndarray) -> np.ndarray:
        """Depth at the far plane (no geometry: the sky) becomes 0, the views' "no depth"."""
        m = self.model
        z[~(z < 0.999 * float(m.vis.map.zfar * m.stat.extent))] = 0.0
        return z

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()

    def joints_at(self, motion: Motion, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, object]:
        post = motion.posture(t)
        body, hands = skeleton(self.shape, post)
        return body, hands, post
