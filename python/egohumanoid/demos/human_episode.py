"""One human egocentric episode in a task scene, as the headset and head camera record it.

``python -m egohumanoid.demos.human_episode --task pillow_placement --style bedroom_oak --trial-seed 3 --out DIR``
writes the trial's scene file, then the human (height 1.60-1.80 m, drawn from the seed) performs
the task in it under MuJoCo physics, scored by the task's stage detectors; the episode is written
as ``DIR/<name>.hdf5`` (official format) with its head-camera video ``DIR/<name>.mp4`` (ZED-like
640x360 at 30 fps, at eye height, pitched down 30 deg; the human's forearms and hands in view) and
``DIR/<name>.json`` (stages, events, what was simulated). Held-out styles are refused.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from egohumanoid.demos.human_body import BodyShape
from egohumanoid.demos.human_cart import plan_cart_stowing
from egohumanoid.demos.human_motion import GaitConfig, Motion
from egohumanoid.demos.human_record import (
    TrackerNoise,
    frame_timestamps_ns,
    sample_times,
    write_episode_hdf5,
    write_video,
)
from egohumanoid.demos.human_scene import HumanScene
from egohumanoid.demos.human_tasks import SceneInfo, plan_pillow_placement, plan_toy_transfer, plan_trash_disposal
from egohumanoid.tasks.config import default_config

T0_NS = 1_700_000_000_000_000_000


#: The human's plan of each task (human_tasks.py, human_cart.py).
PLANS = {
    "pillow_placement": plan_pillow_placement,
    "trash_disposal": plan_trash_disposal,
    "toy_transfer": plan_toy_transfer,
    "cart_stowing": plan_cart_stowing,
}


@dataclass(frozen=True)
class HumanEpisodeConfig:
    height_range_m: tuple[float, float] = (1.60, 1.80)  # the demonstrator's body height [m]
    fps: float = 30.0  # head camera (ZED X Mini at 640x360) [Hz]
    width_px: int = 640
    height_px: int = 360
    fovy_deg: float = 60.0  # config/view.yaml camera.fovy_deg
    pitch_down_deg: float = 30.0  # config/view.yaml camera.pitch_down_deg
    gait: GaitConfig = field(default_factory=GaitConfig)
    noise: TrackerNoise = field(default_factory=TrackerNoise)
    video: bool = True
    # which frames the video holds: "all" (every frame at fps, as the headset records) or "steps"
    # (only the frames the action aligner gives its 20 Hz steps, align.actions.human_step_frames, with
    # their own timestamps: the rest are never rendered; the aligner picks the same frames from it)
    frames: str = "all"
    # also keep each video frame's z-depth, read back from the colour pass (a temporary file in the
    # output folder, gone at close()): the view alignment's depth then costs no second render
    keep_depth: bool = False
    # also keep each video frame's RGB as written (a temporary file, gone at close()): the view
    # alignment then reads it instead of decoding the video (the same pixels: the video is lossless)
    keep_frames: bool = False

    def __post_init__(self):
        if self.frames not in ("all", "steps"):
            raise ValueError(f"HumanEpisodeConfig.frames must be 'all' or 'steps', got {self.frames!r}")
        if self.width_px < 16 or self.height_px < 16 or self.fps <= 0:
            raise ValueError(
                f"head camera {self.width_px}x{self.height_px} at {self.fps} fps: need at least 16x16 px and fps > 0"
            )


def check_style(task: str, style: str) -> str:
    """The scene family of ``style`` for ``task`` (lab or generalized); held-out styles raise: they are
    for evaluation only and never appear in demonstrations."""
    fam = default_config().family(task)
    if style in fam.held_out:
        raise ValueError(
            f"style '{style}' of {task} is held out (evaluation only): human demonstrations never use "
            f"it; use one of {', '.join(fam.styles('generalized'))} or the lab style {fam.lab}"
        )
    if style == fam.lab:
        return "lab"
    if style in fam.generalized:
        return "generalized"
    raise ValueError(f"unknown style '{style}' for {task} (lab: {fam.lab}; generalized: {', '.join(fam.generalized)})")


def scene_info(scene: HumanScene) -> SceneInfo:
    import mujoco

    d = mujoco.MjData(scene.model)
    mujoco.mj_kinematics(scene.model, d)
    sites = {
        scene.model.site(i).name: (d.site_xpos[i].copy(), d.site_xmat[i].reshape(3, 3).copy())
        for i in range(scene.model.nsite)
    }
    for name, (b, _, _) in scene.free.items():  # the movable objects' start poses, as "body:NAME"
        sites[f"body:{name}"] = (d.xpos[b].copy(), d.xmat[b].reshape(3, 3).copy())
    sizes = {scene.model.site(i).name: scene.model.site_size[i].copy() for i in range(scene.model.nsite)}
    return SceneInfo(scene.meta, sites, sizes)


@dataclass
class HumanEpisode:
    """A recorded episode and what the simulation knows about it (for the transfer checks)."""

    name: str
    hdf5: Path
    video: Path | None
    scene_path: Path
    ok: bool
    reason: str | None
    trial: dict  # the detectors' TrialResult as a dict
    info: dict  # what was simulated (height, noise, events, timings)
    scene: HumanScene  # kept open for rendering (close() when done)
    motion: Motion
    record: object  # SimRecord
    cam_T: np.ndarray  # (F, 4, 4) head-camera poses at the frames (world = task frame)
    start: np.ndarray  # the human's start (x, y, yaw) in the task frame
    depth_cache: np.ndarray | None = None  # (F, H, W) z-depth of every video frame (keep_depth)
    frame_cache: np.ndarray | None = None  # (F, H, W, 3) RGB of every video frame as written (keep_frames)

    def close(self) -> None:
        self.depth_cache = self.frame_cache = None  # their temporary files go with the last reference
        self.scene.close()

    def pitch_down_rad(self, frame_ids) -> np.ndarray:
        """The head camera's pitch below the horizon at those frames [rad] (what the headset's IMU
        reports): the mount's 30 deg plus the head's tilt, which changes while manipulating."""
        fwd = self.cam_T[np.asarray(frame_ids, int)][:, :3, 2]  # OpenCV z: the viewing direction
        return np.arcsin(np.clip(-fwd[:, 2], -1.0, 1.0))

    def target_transforms(self, frame_ids, view_cfg) -> np.ndarray:
        """(K, 4, 4) ``T_src_to_dst`` of the view alignment at those frames: the configured drop along
        gravity with each frame's own pitch (the config's fixed pitch when ``along_gravity`` is off
        or a calibrated matrix is set; ViewConfig.target_transforms)."""
        return view_cfg.target_transforms(self.pitch_down_rad(frame_ids))

    def depth_frames(self, frame_ids) -> np.ndarray:
        """z-depth (K, H, W) [m] of video frames ``frame_ids`` from the head camera, the human's
        forearms and hands included: what ``render_frames(ids, depth=True)[1]`` gives. Read from the
        depth kept during the video's render (``keep_depth``), else rendered alone (the colour comes
        from the episode's video)."""
        ids = np.asarray(frame_ids, int)
        if self.depth_cache is not None:
            return np.array(self.depth_cache[ids])
        hw = tuple(self.info["video_hw"])
        fb, fh, _ = self.scene.joints_at(self.motion, self.record.frame_t[ids])
        dep = np.zeros((len(ids), *hw), np.float32)
        for j, i in enumerate(ids):
            self.scene.pose_avatar(fb[j], fh[j])
            dep[j] = self.scene.render_depth(self.record.frame_qpos[i], self.cam_T[i], self.info["fovy_deg"], hw)
        return dep

    def render_frames(
        self,
        frame_ids,
        depth: bool = False,
        human: bool = True,
        T_world_cam: np.ndarray | None = None,
        hw: tuple[int, int] | None = None,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """RGB (K, H, W, 3) and, with ``depth``, z-depth (K, H, W) [m] of video frames ``frame_ids``:
        the scene as it was at those frames, from the head camera (or ``T_world_cam`` (K, 4, 4)),
        with the human's forearms and hands (``human``) or without them."""
        ids = np.asarray(frame_ids, int)
        hw = tuple(hw or self.info["video_hw"])
        fb, fh, _ = self.scene.joints_at(self.motion, self.record.frame_t[ids])
        rgb = np.zeros((len(ids), *hw, 3), np.uint8)
        dep = np.zeros((len(ids), *hw), np.float32) if depth else None
        for j, i in enumerate(ids):
            self.scene.pose_avatar(fb[j] if human else None, fh[j] if human else None)
            T = self.cam_T[i] if T_world_cam is None else T_world_cam[j]
            out = self.scene.render(self.record.frame_qpos[i], T, self.info["fovy_deg"], hw, depth=depth)
            if depth:
                rgb[j], dep[j] = out
            else:
                rgb[j] = out
        return rgb, dep


def generate_human_episode(
    task: str,
    style: str,
    trial_seed: int,
    out_dir: str | Path,
    cfg: HumanEpisodeConfig = HumanEpisodeConfig(),
    seed: int | None = None,
    plan=None,
) -> HumanEpisode:
    """Write the scene and the episode under ``out_dir``; ``seed`` (default: the trial seed) draws the
    human (height, pace, timings, noise); ``plan(info, shape, rng) -> Timeline`` replaces the task's
    plan (PLANS)."""
    from egohumanoid.tasks.scene import write_task_scene

    if plan is None and task not in PLANS:
        raise ValueError(f"no human plan for task '{task}' yet (plans: {', '.join(PLANS)})")
    family = check_style(task, style)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scene_path = write_task_scene(out / "scenes", task, family, trial_seed, style)
    rng = np.random.default_rng([int(trial_seed if seed is None else seed), 0x48554D])
    shape = BodyShape(float(rng.uniform(*cfg.height_range_m)))
    scene = HumanScene(scene_path, shape)
    motion = (plan or PLANS[task])(scene_info(scene), shape, rng).build(cfg.gait, shape, rng)
    rec = scene.simulate(motion, task, cfg.fps)
    res = rec.result
    name = scene_path.stem
    # tracker streams at ~100 Hz (jittered), from the noise-free joints
    t = sample_times(motion.duration_s, cfg.noise, rng)
    body, hands, post = scene.joints_at(motion, t)
    t0 = T0_NS + int(rng.integers(0, 10**12))
    h5 = out / f"{name}.hdf5"
    noise_info = write_episode_hdf5(h5, t, t0, body, hands, post.heading, post.ee_world, cfg.noise, rng)
    simulated_frames = len(rec.frame_t)
    if cfg.video and cfg.frames == "steps":
        from egohumanoid.align.actions import human_step_frames

        pick = human_step_frames(h5, frame_timestamps_ns(t0, rec.frame_t))
        rec = _frames_of(rec, np.unique(pick[pick >= 0]))
    fb, fh, fpost = scene.joints_at(motion, rec.frame_t)
    cam_T = motion.head_camera(rec.frame_t, fb, fpost.heading, fpost.lean, math.radians(cfg.pitch_down_deg))
    video = depth = rgb_cache = None
    if cfg.video:
        hw = (cfg.height_px, cfg.width_px)
        if cfg.keep_depth:
            depth = _scratch(out, f".{name}.depth.", np.float32, (len(rec.frame_t), *hw))
        if cfg.keep_frames:
            rgb_cache = _scratch(out, f".{name}.rgb.", np.uint8, (len(rec.frame_t), *hw, 3))

        def frames():
            for i in range(len(rec.frame_t)):
                scene.pose_avatar(fb[i], fh[i])
                if depth is None:
                    rgb = scene.render(rec.frame_qpos[i], cam_T[i], cfg.fovy_deg, hw)
                else:
                    rgb, depth[i] = scene.render(rec.frame_qpos[i], cam_T[i], cfg.fovy_deg, hw, depth=True)
                if rgb_cache is not None:
                    rgb_cache[i] = rgb
                yield rgb

        video = out / f"{name}.mp4"
        write_video(video, frames(), cfg.fps, t0, rec.frame_t)
    ok = bool(res.success)
    reason = None if ok else (res.failure or {}).get("reason") or res.ended or "the stages did not finish"
    info = {
        "task": task,
        "style": style,
        "family": family,
        "trial_seed": int(trial_seed),
        "height_m": shape.height_m,
        "duration_s": motion.duration_s,
        "eye_height_m": float(cam_T[0, 2, 3]),
        "fovy_deg": cfg.fovy_deg,
        "video_hw": [cfg.height_px, cfg.width_px],
        "fps": cfg.fps,
        "clock_t0_ns": int(t0),  # the HDF5's (and the video timestamps') clock at simulation time 0
        "video_frames": cfg.frames if cfg.video else None,  # all, or only the aligned steps' frames
        "frames_simulated": int(simulated_frames),
        "frames_recorded": int(len(rec.frame_t)) if cfg.video else 0,
        "marks": motion.marks,
        "events": [[e[0], e[1], list(e[2]), e[3]] for e in rec.events],
        "tracker": noise_info,
        "gait": asdict(cfg.gait),
        "ok": ok,
        "reason": reason,
        "trial": res.as_dict(),
    }
    (out / f"{name}.json").write_text(json.dumps(info, indent=1, default=float))
    return HumanEpisode(
        name,
        h5,
        video,
        scene_path,
        ok,
        reason,
        res.as_dict(),
        info,
        scene,
        motion,
        rec,
        cam_T,
        np.asarray(scene.meta["robot_start"], float),
        depth,
        rgb_cache,
    )


def _frames_of(rec, keep: np.ndarray):
    """``rec`` (a SimRecord) with only the frames ``keep`` (its per-frame arrays indexed by them)."""
    if len(keep) == 0:
        raise ValueError("the aligner found no video frame near any 20 Hz step of the episode")
    return replace(
        rec,
        frame_t=rec.frame_t[keep],
        frame_qpos=rec.frame_qpos[keep],
        object_paths={k: np.asarray(v)[keep] for k, v in rec.object_paths.items()},
    )


def _scratch(folder: Path, prefix: str, dtype, shape) -> np.ndarray:
    """A temporary memory-mapped array in ``folder`` (the file is gone once the array is)."""
    return np.memmap(
        tempfile.TemporaryFile(dir=folder, prefix=prefix),  # noqa: SIM115 - lives as long as the memmap over it
        dtype,
        "w+",
        shape=shape,
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m egohumanoid.demos.human_episode",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--task", required=True, choices=sorted(PLANS))
    p.add_argument(
        "--style", default=None, help="scene style (default: the task's lab style); held-out styles are refused"
    )
    p.add_argument("--trial-seed", type=int, default=0)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--no-video", action="store_true")
    args = p.parse_args(argv)

    style = args.style or default_config().family(args.task).lab
    try:
        ep = generate_human_episode(
            args.task, style, args.trial_seed, args.out, HumanEpisodeConfig(video=not args.no_video)
        )
    except ValueError as e:
        p.error(str(e))
    ep.close()
    print(
        json.dumps(
            {
                "hdf5": str(ep.hdf5),
                "video": str(ep.video) if ep.video else None,
                "ok": ep.ok,
                "reason": ep.reason,
                "stages": ep.trial["stages"],
            }
        )
    )
    return 0 if ep.ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
