"""The head camera's video of a synthetic human episode: a generated room seen from the human's
eyes, with the human's own forearms and hands in view (skin-coloured capsules posed from the
noise-free tracker joints), as a head-mounted camera records it.

The human's path is placed in the room (a rigid move in the floor plane) so that it keeps clear
of the furniture; the HDF5 keeps its own headset world, which is arbitrary anyway. The camera sits
at the head joint, looks along the pelvis heading (gait sway included) and is pitched down like a
head-mounted camera (``config/view.yaml`` ``camera.pitch_down_deg``); its intrinsics are the
view-alignment source camera's (``camera.fovy_deg`` at ``width_px`` x ``height_px``).

    truth = generate(h5_path, cfg)
    info = write_ego_video(truth, h5_path.with_suffix(".mp4"), t0_ns=cfg.t0_ns)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from egohumanoid.formats.human_hdf5 import BODY, FINGERS, HAND
from egohumanoid.formats.synthetic import SyntheticTruth
from egohumanoid.formats.video import write_mp4

SKIN_RGBA = "0.80 0.62 0.50 1"
FOREARM_LENGTH_M = 0.24  # drawn from the wrist toward the elbow
FOREARM_RADIUS_M = 0.032
PALM_RADIUS_M = 0.018
FINGER_RADIUS_M = 0.009


@dataclass(frozen=True)
class EgoVideoConfig:
    fps: float = 30.0  # ZED X Mini records 30 fps at this size [Hz]
    width_px: int = 640
    height_px: int = 360
    fovy_deg: float = 60.0  # config/view.yaml camera.fovy_deg
    pitch_down_deg: float = 30.0  # config/view.yaml camera.pitch_down_deg
    room_seed: int = 0  # egohumanoid.align.view.scenes room
    clearance_m: float = 0.45  # the pelvis path keeps this far from furniture footprints [m]
    draw_human: bool = True  # the human's forearms and hands in view


def _segments() -> list[tuple[tuple[str, int], tuple[str, int], float]]:
    """(joint a, joint b, radius) per capsule of one hand; ("hand", i) or ("body", i)."""
    segs = []
    for a, b in (
        ("wrist", "index_metacarpal"),
        ("wrist", "little_metacarpal"),
        ("index_metacarpal", "little_metacarpal"),
        ("wrist", "thumb_metacarpal"),
    ):
        segs.append((("hand", HAND[a]), ("hand", HAND[b]), PALM_RADIUS_M))
    for idx in FINGERS.values():
        for a, b in zip(idx[:-1], idx[1:]):
            segs.append((("hand", a), ("hand", b), FINGER_RADIUS_M))
    return segs


def avatar_mjcf(segment_lengths: np.ndarray) -> str:
    """Mocap bodies: per hand a forearm and the palm/finger capsules (half-lengths from the
    truth's segment lengths, which are rigid)."""
    parts = []
    for side in ("left", "right"):
        parts.append(
            f'<body name="{side}_forearm" mocap="true"><geom type="capsule" size="{FOREARM_RADIUS_M} '
            f'{FOREARM_LENGTH_M / 2:.4f}" rgba="{SKIN_RGBA}" contype="0" conaffinity="0"/></body>'
        )
        for j, (_, _, r) in enumerate(_segments()):
            half = max(float(segment_lengths[j]) / 2, 1e-3)
            parts.append(
                f'<body name="{side}_seg{j}" mocap="true"><geom type="capsule" size="{r} {half:.4f}" '
                f'rgba="{SKIN_RGBA}" contype="0" conaffinity="0"/></body>'
            )
    return "\n".join(parts)


def _z_to(d: np.ndarray) -> np.ndarray:
    """(N, 3) unit directions -> (N, 4) w x y z quaternions rotating +z onto them."""
    w = 1.0 + d[:, 2]
    q = np.stack([w, -d[:, 1], d[:, 0], np.zeros(len(d))], axis=1)
    flip = w < 1e-8  # d = -z: half turn about x
    q[flip] = (0.0, 1.0, 0.0, 0.0)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _place_in_room(
    pelvis_xy: np.ndarray, footprints, half_room: float, clearance: float, rng: np.random.Generator
) -> tuple[float, np.ndarray]:
    """A yaw and an offset that keep the whole path inside the room and clear of furniture, the
    path's centre as near the middle of the room as that allows (the furniture is then in view)."""
    centred = pelvis_xy - pelvis_xy.mean(axis=0)
    best = None
    for _ in range(2000):
        yaw = rng.uniform(-math.pi, math.pi)
        off = rng.uniform(-half_room, half_room, 2)
        c, s = math.cos(yaw), math.sin(yaw)
        p = centred @ np.array([[c, s], [-s, c]]) + off
        if np.abs(p).max() > half_room - 0.5:
            continue
        clear = all(np.hypot(p[:, 0] - fx, p[:, 1] - fy).min() > fr + clearance for fx, fy, fr in footprints)
        if clear and (best is None or np.linalg.norm(off) < np.linalg.norm(best[1])):
            best = (yaw, off, np.array([[c, -s], [s, c]]))
    if best is not None:
        yaw, off, R = best
        return yaw, off - R @ pelvis_xy.mean(axis=0)
    raise RuntimeError(
        "the episode's path does not fit in the room clear of the furniture: try another room seed or a shorter script"
    )


def write_ego_video(truth: SyntheticTruth, out: str | Path, t0_ns: int, cfg: EgoVideoConfig = EgoVideoConfig()) -> dict:
    """Render the episode's head-camera video to ``out`` (mp4) with its frame timestamps in the
    HDF5's clock beside it (``out.timestamps.txt``, ns). Returns a summary."""
    from scipy.spatial.transform import Rotation

    from egohumanoid.align.view import camera as cam
    from egohumanoid.align.view.scenes import ROOM_HALF_M, GroundTruthScene, build_scene_xml

    if truth.body_world is None or truth.hands_world is None:
        raise ValueError("the truth has no noise-free tracker samples (generate() from this version fills them)")
    out = Path(out)
    t = truth.sample_t_s
    frame_t = np.arange(0.0, t[-1] + 1e-9, 1.0 / cfg.fps)

    def at(a: np.ndarray) -> np.ndarray:
        flat = a.reshape(len(t), -1)
        return np.stack([np.interp(frame_t, t, flat[:, k]) for k in range(flat.shape[1])], axis=1).reshape(
            (len(frame_t),) + a.shape[1:]
        )

    body, hands, heading = at(truth.body_world), at(truth.hands_world), at(truth.heading_world[:, None])[:, 0]
    segs = _segments()
    seg_len = np.array(
        [np.linalg.norm(truth.hands_world[0, 0, b[1]] - truth.hands_world[0, 0, a[1]]) for a, b, _ in segs]
    )

    _, _, footprints = build_scene_xml(cfg.room_seed)
    yaw, off = _place_in_room(
        body[:, BODY["pelvis"], :2], footprints, ROOM_HALF_M, cfg.clearance_m, np.random.default_rng(cfg.room_seed)
    )
    R = Rotation.from_euler("z", yaw).as_matrix()
    move = lambda p: p @ R.T + np.array([off[0], off[1], 0.0])  # noqa: E731
    body, hands, heading = move(body), move(hands), heading + yaw

    scene = GroundTruthScene(
        cfg.room_seed,
        cfg.width_px,
        cfg.height_px,
        cfg.fovy_deg,
        extra_worldbody=avatar_mjcf(seg_len) if cfg.draw_human else "",
    )
    m, d = scene.model, scene.data
    ids = (
        {
            name: m.body(name).mocapid[0]
            for name in [f"{s}_forearm" for s in ("left", "right")]
            + [f"{s}_seg{j}" for s in ("left", "right") for j in range(len(segs))]
        }
        if cfg.draw_human
        else {}
    )
    pitch = math.radians(cfg.pitch_down_deg)

    def frames():
        for i in range(len(frame_t)):
            for k, side in enumerate(("left", "right") if cfg.draw_human else ()):
                h = hands[i, k]
                wrist, elbow = h[HAND["wrist"]], body[i, BODY[f"{side}_elbow"]]
                u = (elbow - wrist) / max(np.linalg.norm(elbow - wrist), 1e-6)
                d.mocap_pos[ids[f"{side}_forearm"]] = wrist + u * FOREARM_LENGTH_M / 2
                d.mocap_quat[ids[f"{side}_forearm"]] = _z_to(u[None])[0]
                a = np.array([h[j[1]] for j, _, _ in segs])
                b = np.array([h[j[1]] for _, j, _ in segs])
                v = b - a
                n = np.linalg.norm(v, axis=1, keepdims=True)
                q = _z_to(v / np.maximum(n, 1e-9))
                for j in range(len(segs)):
                    d.mocap_pos[ids[f"{side}_seg{j}"]] = (a[j] + b[j]) / 2
                    d.mocap_quat[ids[f"{side}_seg{j}"]] = q[j]
            T = cam.pose(cam.look_rotation(float(heading[i]), pitch), body[i, BODY["head"]])
            yield scene.render(T).rgb

    try:
        n = write_mp4(out, frames(), cfg.fps)
    finally:
        scene.close()
    ts = t0_ns + np.round(frame_t * 1e9).astype(np.int64)
    np.savetxt(out.with_name(out.name + ".timestamps.txt"), ts, fmt="%d")
    return {
        "video": str(out),
        "frames": int(n),
        "fps": cfg.fps,
        "room_seed": cfg.room_seed,
        "size": [cfg.width_px, cfg.height_px],
        "placement_yaw_rad": float(yaw),
    }
