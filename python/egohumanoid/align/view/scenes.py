"""Ground-truth scenes for view alignment: procedurally generated MuJoCo rooms.

Each seed gives a closed room (floor, four walls, ceiling) with furniture of several heights
(tables, cabinets, shelves, stools) carrying small objects, all with textures generated here in
numpy (wood planks, tiles, plaster, printed patterns). Materials are matte (no specular, no
reflection) and lights are directional with the headlight's diffuse part off, so a surface's
colour does not depend on where the camera is: what remains between a human-height and a
robot-height render is geometry, which is what view alignment must reproduce.

Rendering uses the fast CPU settings from FIELD_NOTES (shadows, reflections and multisampling
off); set ``MUJOCO_GL=egl`` before importing mujoco (done here if unset).

    scene = GroundTruthScene(seed=0)
    pair = scene.view_pairs(4)[0]
    human = scene.render(pair.T_world_human)      # Frame(rgb, depth)
    robot = scene.render(pair.T_world_robot)
"""

from __future__ import annotations

import dataclasses
import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import cv2  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

import egohumanoid.align.view.camera as cam  # noqa: E402

ROOM_HALF_M = 3.5
ROOM_HEIGHT_M = 2.7
TEX_SIZE = 256


@dataclasses.dataclass(frozen=True)
class Frame:
    """One render: ``rgb`` uint8 (H, W, 3) and ``depth`` float32 (H, W) z-depth [m] (0 = none)."""

    rgb: np.ndarray
    depth: np.ndarray


@dataclasses.dataclass(frozen=True)
class ViewPair:
    """A human camera and the robot camera ``drop_m`` below it (same orientation), world poses."""

    T_world_human: np.ndarray
    T_world_robot: np.ndarray
    drop_m: float
    pitch_down_rad: float

    @property
    def T_human_to_robot(self) -> np.ndarray:
        return cam.relative_transform(self.T_world_human, self.T_world_robot)


# ---------------------------------------------------------------------------------------------
# Textures (numpy, seeded)


def _value_noise(rng: np.random.Generator, size: int, octaves: tuple[int, ...]) -> np.ndarray:
    out = np.zeros((size, size), np.float32)
    amp, total = 1.0, 0.0
    for cells in octaves:
        grid = rng.random((cells + 1, cells + 1)).astype(np.float32)
        out += amp * cv2.resize(grid, (size, size), interpolation=cv2.INTER_CUBIC)
        total += amp
        amp *= 0.55
    out /= total
    return (out - out.min()) / max(float(np.ptp(out)), 1e-6)


def _colorize(t: np.ndarray, c0, c1) -> np.ndarray:
    c0, c1 = np.asarray(c0, np.float32), np.asarray(c1, np.float32)
    return (c0 + t[..., None] * (c1 - c0)).clip(0, 255).astype(np.uint8)


def _texture(kind: str, rng: np.random.Generator) -> np.ndarray:
    """A seamless-enough (S, S, 3) uint8 texture of the given kind."""
    n = TEX_SIZE
    y, x = np.mgrid[0:n, 0:n].astype(np.float32) / n
    base = rng.uniform(60, 200, 3)
    if kind == "planks":
        plank = np.floor(x * 6)
        grain = 0.5 + 0.5 * np.sin(2 * np.pi * (y * 3 + 0.4 * _value_noise(rng, n, (4, 16)) * 3 + plank * 0.37))
        t = 0.55 * grain + 0.25 * ((plank * 0.618) % 1.0) + 0.2 * _value_noise(rng, n, (32, 64))
        t[(x * 6 % 1.0) < 0.03] = 0.0
        return _colorize(t, base * 0.45, base * 1.2)
    if kind == "tiles":
        k = int(rng.integers(4, 9))
        cx, cy = np.floor(x * k), np.floor(y * k)
        t = 0.35 + 0.4 * ((cx + cy) % 2) + 0.25 * _value_noise(rng, n, (16, 48))
        grout = ((x * k % 1.0) < 0.05) | ((y * k % 1.0) < 0.05)
        t[grout] = 0.05
        return _colorize(t, base * 0.4, base * 1.25)
    if kind == "plaster":
        t = 0.6 * _value_noise(rng, n, (6, 20, 64)) + 0.4 * (
            0.5 + 0.5 * np.sin(2 * np.pi * x * int(rng.integers(6, 16)))
        )
        return _colorize(t, base * 0.6, base * 1.15)
    if kind == "print":  # bold packaging-like pattern for objects
        c2 = rng.uniform(20, 235, 3)
        t = ((np.floor(x * 8) + np.floor(y * 8)) % 2).astype(np.float32)
        t = np.maximum(t, (np.hypot(x % 0.25 - 0.125, y % 0.25 - 0.125) < 0.06).astype(np.float32))
        return _colorize(0.8 * t + 0.2 * _value_noise(rng, n, (32,)), base, c2)
    raise ValueError(f"unknown texture kind '{kind}'")


# ---------------------------------------------------------------------------------------------
# Scene generation


def _box(name, pos, half, material, euler_z=0.0) -> str:
    p = " ".join(f"{v:.4f}" for v in pos)
    s = " ".join(f"{v:.4f}" for v in half)
    return f'<geom name="{name}" type="box" pos="{p}" size="{s}" euler="0 0 {euler_z:.4f}" material="{material}"/>'


class _Builder:
    def __init__(self, rng: np.random.Generator):
        self.rng = rng
        self.geoms: list[str] = []
        self.surfaces: list[tuple[float, float, float, float, float]] = []  # cx, cy, hx, hy, top z
        self.footprints: list[tuple[float, float, float]] = []  # cx, cy, radius
        self.n = 0

    def name(self, prefix: str) -> str:
        self.n += 1
        return f"{prefix}{self.n}"

    def table(self, cx, cy, top, hx, hy, mat):
        t = 0.025
        self.geoms.append(_box(self.name("table"), (cx, cy, top - t), (hx, hy, t), mat))
        leg = 0.025
        for sx in (-1, 1):
            for sy in (-1, 1):
                z = (top - 2 * t) / 2
                self.geoms.append(
                    _box(self.name("leg"), (cx + sx * (hx - leg * 2), cy + sy * (hy - leg * 2), z), (leg, leg, z), mat)
                )
        self.surfaces.append((cx, cy, hx, hy, top))

    def cabinet(self, cx, cy, top, hx, hy, mat):
        self.geoms.append(_box(self.name("cabinet"), (cx, cy, top / 2), (hx, hy, top / 2), mat))
        self.surfaces.append((cx, cy, hx, hy, top))

    def shelf(self, cx, cy, top, hx, hy, mat):
        board = 0.015
        levels = np.linspace(0.25, top, int(self.rng.integers(2, 4)))
        for z in levels:
            self.geoms.append(_box(self.name("board"), (cx, cy, z - board), (hx, hy, board), mat))
            self.surfaces.append((cx, cy, hx * 0.9, hy * 0.8, float(z)))
        for sx in (-1, 1):
            self.geoms.append(_box(self.name("side"), (cx + sx * hx, cy, top / 2), (board, hy, top / 2), mat))

    def objects_on(self, surface, count, mats):
        cx, cy, hx, hy, top = surface
        for _ in range(count):
            x = cx + self.rng.uniform(-0.8, 0.8) * hx
            y = cy + self.rng.uniform(-0.8, 0.8) * hy
            mat = mats[int(self.rng.integers(len(mats)))]
            kind = self.rng.choice(["box", "cylinder", "sphere"])
            if kind == "box":
                half = self.rng.uniform([0.03, 0.03, 0.03], [0.09, 0.09, 0.12])
                self.geoms.append(
                    _box(self.name("obj"), (x, y, top + half[2]), half, mat, float(self.rng.uniform(0, math.pi)))
                )
            elif kind == "cylinder":
                r, hh = self.rng.uniform(0.025, 0.06), self.rng.uniform(0.04, 0.13)
                self.geoms.append(
                    f'<geom name="{self.name("obj")}" type="cylinder" pos="{x:.4f} {y:.4f} '
                    f'{top + hh:.4f}" size="{r:.4f} {hh:.4f}" material="{mat}"/>'
                )
            else:
                r = self.rng.uniform(0.03, 0.07)
                self.geoms.append(
                    f'<geom name="{self.name("obj")}" type="sphere" pos="{x:.4f} {y:.4f} '
                    f'{top + r:.4f}" size="{r:.4f}" material="{mat}"/>'
                )


def build_scene_xml(
    seed: int, extra_worldbody: str = "", extra_assets: str = ""
) -> tuple[str, dict[str, np.ndarray], list[tuple[float, float, float]]]:
    """MJCF text, the numpy textures by name, and furniture footprints (cx, cy, radius).
    ``extra_worldbody`` / ``extra_assets``: MJCF added to the world body / assets (e.g. mocap bodies
    that move through the room)."""
    rng = np.random.default_rng(seed)
    textures = {
        "floor": _texture(rng.choice(["planks", "tiles"]), rng),
        "wall": _texture("plaster", rng),
        "wood": _texture("planks", rng),
        "paint": _texture("plaster", rng),
    }
    for i in range(5):
        textures[f"obj{i}"] = _texture("print", rng)
    b = _Builder(rng)
    kinds = ["table", "cabinet", "shelf", "table", "stool", "cabinet"]
    rng.shuffle(kinds)
    for kind in kinds[: int(rng.integers(4, 7))]:
        for _ in range(50):
            cx, cy = rng.uniform(-2.2, 2.2, 2)
            hx, hy = rng.uniform(0.25, 0.6), rng.uniform(0.2, 0.45)
            r = math.hypot(hx, hy)
            if all(math.hypot(cx - fx, cy - fy) > r + fr + 0.3 for fx, fy, fr in b.footprints):
                break
        else:
            continue
        b.footprints.append((cx, cy, r))
        mat = "wood" if rng.random() < 0.6 else "paint"
        if kind == "table":
            b.table(cx, cy, rng.uniform(0.55, 0.95), hx, hy, mat)
        elif kind == "cabinet":
            b.cabinet(cx, cy, rng.uniform(0.6, 1.3), hx, hy, mat)
        elif kind == "shelf":
            b.shelf(cx, cy, rng.uniform(0.9, 1.4), hx, min(hy, 0.25), mat)
        else:
            b.cabinet(cx, cy, rng.uniform(0.3, 0.45), min(hx, 0.25), min(hy, 0.25), mat)
    obj_mats = [f"obj{i}" for i in range(5)]
    for surf in list(b.surfaces):
        b.objects_on(surf, int(rng.integers(1, 5)), obj_mats)

    h, w = ROOM_HALF_M, ROOM_HEIGHT_M
    walls = [
        _box("wall_n", (0, h + 0.05, w / 2), (h, 0.05, w / 2), "wall"),
        _box("wall_s", (0, -h - 0.05, w / 2), (h, 0.05, w / 2), "wall"),
        _box("wall_e", (h + 0.05, 0, w / 2), (0.05, h, w / 2), "wall"),
        _box("wall_w", (-h - 0.05, 0, w / 2), (0.05, h, w / 2), "wall"),
        _box("ceiling", (0, 0, w + 0.05), (h, h, 0.05), "wall"),
    ]
    assets = []
    for name in textures:
        rep = {"floor": "3 3", "wall": "2 1", "wood": "2 2"}.get(name, "8 8" if name.startswith("obj") else "1 1")
        assets.append(
            f'<texture name="t_{name}" type="2d" builtin="flat" width="{TEX_SIZE}" height="{TEX_SIZE}" rgb1="1 1 1"/>'
        )
        assets.append(
            f'<material name="{name}" texture="t_{name}" texrepeat="{rep}" texuniform="true" '
            f'specular="0" shininess="0" reflectance="0"/>'
        )
    xml = f"""<mujoco model="view_scene_{seed}">
  <statistic extent="10" center="0 0 1"/>
  <visual>
    <global offwidth="1280" offheight="1280"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0 0 0" specular="0 0 0"/>
    <map znear="0.002" zfar="3"/>
  </visual>
  <asset>
    {chr(10).join(assets)}
    {extra_assets}
  </asset>
  <worldbody>
    <light directional="true" dir="0.3 0.5 -1" diffuse="0.45 0.45 0.45" specular="0 0 0" castshadow="false"/>
    <light directional="true" dir="-0.6 -0.2 -0.5" diffuse="0.2 0.2 0.2" specular="0 0 0" castshadow="false"/>
    <geom name="floor" type="plane" size="{h} {h} 0.1" material="floor"/>
    {chr(10).join(walls)}
    {chr(10).join(b.geoms)}
    <camera name="view" pos="0 0 1.6" fovy="60"/>
    {extra_worldbody}
  </worldbody>
</mujoco>"""
    return xml, textures, b.footprints


def render_view(
    model: mujoco.MjModel, data: mujoco.MjData, renderer: mujoco.Renderer, T_world_cam: np.ndarray, camera: str = "view"
) -> Frame:
    """Render ``model`` from its world-body camera ``camera`` moved to ``T_world_cam`` (OpenCV
    axes): RGB and z-depth [m] (distance along the optical axis; 0 where nothing was hit)."""
    cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    if cid < 0:
        raise ValueError(f"model has no camera named '{camera}'")
    R_mj = cam.opencv_to_mujoco_rotation(T_world_cam[:3, :3])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, R_mj.reshape(-1))
    model.cam_pos[cid] = T_world_cam[:3, 3]
    model.cam_quat[cid] = quat
    mujoco.mj_forward(model, data)
    renderer.update_scene(data, camera=camera)
    scene = renderer.scene
    scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
    scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
    rgb = renderer.render().copy()
    renderer.enable_depth_rendering()
    try:
        depth = renderer.render().astype(np.float32)
    finally:
        renderer.disable_depth_rendering()
    zfar = float(model.vis.map.zfar * model.stat.extent)
    depth[~(depth < 0.999 * zfar)] = 0.0
    return Frame(rgb, depth)


class GroundTruthScene:
    """One procedurally generated room with a movable camera; renders RGB and z-depth."""

    def __init__(
        self,
        seed: int,
        width: int = 640,
        height: int = 360,
        fovy_deg: float = 60.0,
        extra_worldbody: str = "",
        extra_assets: str = "",
    ):
        self.seed = int(seed)
        self.width, self.height, self.fovy_deg = int(width), int(height), float(fovy_deg)
        xml, textures, self.footprints = build_scene_xml(self.seed, extra_worldbody, extra_assets)
        self.model = mujoco.MjModel.from_xml_string(xml)
        for name, tex in textures.items():
            tid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_TEXTURE, f"t_{name}")
            adr = self.model.tex_adr[tid]
            self.model.tex_data[adr : adr + tex.size] = tex.reshape(-1)
        self.model.cam_fovy[0] = self.fovy_deg
        self.data = mujoco.MjData(self.model)
        self.renderer = mujoco.Renderer(self.model, self.height, self.width)
        self.K = cam.intrinsics_from_fovy(self.fovy_deg, self.width, self.height)

    def close(self) -> None:
        self.renderer.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def render(self, T_world_cam: np.ndarray) -> Frame:
        """RGB and z-depth [m] from the camera at ``T_world_cam`` (OpenCV axes)."""
        return render_view(self.model, self.data, self.renderer, T_world_cam)

    def _free(self, x: float, y: float, margin: float = 0.35) -> bool:
        if max(abs(x), abs(y)) > ROOM_HALF_M - 0.4:
            return False
        return all(math.hypot(x - fx, y - fy) > fr + margin for fx, fy, fr in self.footprints)

    def view_pairs(
        self,
        count: int,
        drop_range_m: tuple[float, float] = (0.25, 0.45),
        human_height_range_m: tuple[float, float] = (1.5, 1.7),
        pitch_range_deg: tuple[float, float] = (20.0, 45.0),
        seed_offset: int = 0,
    ) -> list[ViewPair]:
        """Seeded human/robot camera pairs looking at furniture from 0.9-2 m away."""
        rng = np.random.default_rng(1000 + 7919 * self.seed + seed_offset)
        pairs: list[ViewPair] = []
        tries = 0
        while len(pairs) < count:
            tries += 1
            if tries > 1000:
                raise RuntimeError(f"scene {self.seed}: could not place {count} cameras")
            fx, fy, fr = self.footprints[int(rng.integers(len(self.footprints)))]
            az = rng.uniform(0, 2 * math.pi)
            dist = fr + rng.uniform(0.6, 1.4)
            x, y = fx + dist * math.cos(az), fy + dist * math.sin(az)
            if not self._free(x, y):
                continue
            yaw = math.atan2(fy - y, fx - x) + rng.uniform(-0.25, 0.25)
            pitch = math.radians(rng.uniform(*pitch_range_deg))
            z = rng.uniform(*human_height_range_m)
            drop = rng.uniform(*drop_range_m)
            R = cam.look_rotation(yaw, pitch)
            pairs.append(
                ViewPair(
                    cam.pose(R, np.array([x, y, z])), cam.pose(R, np.array([x, y, z - drop])), float(drop), float(pitch)
                )
            )
        return pairs

    def camera_path(
        self, pair: ViewPair, frames: int, step_m: float = 0.01, yaw_step_rad: float = 0.004
    ) -> list[ViewPair]:
        """A short smooth camera move (sideways translation and a slow turn) starting at ``pair``."""
        out = []
        R0 = pair.T_world_human[:3, :3]
        right = R0[:, 0]
        for i in range(frames):
            yaw = math.atan2(R0[1, 2], R0[0, 2]) + i * yaw_step_rad
            R = cam.look_rotation(yaw, pair.pitch_down_rad)
            ph = pair.T_world_human[:3, 3] + i * step_m * right
            pr = ph - np.array([0.0, 0.0, pair.drop_m])
            out.append(ViewPair(cam.pose(R, ph), cam.pose(R, pr), pair.drop_m, pair.pitch_down_rad))
        return out
