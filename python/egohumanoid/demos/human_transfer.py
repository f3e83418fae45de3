"""Does a human episode mean what it claims? Two checks, and a report over many episodes.

- **Action transfer** (``action_transfer``): the aligned actions of a human episode, replayed
  open-loop on the robot through the real stack (``egohumanoid run --lockstep --scene file:PATH
  --policy replay:ACTIONS``) in the same scene from the same start, reproduce its base path and its
  wrist paths: the robot's run is aligned by the robot-log aligner and compared step by step with
  the human's aligned base poses (moved into the robot's start frame) and wrist poses (each wrist's
  displacement from its first pose, in the base frame). The referee scores the replay's stages.
- **View transfer** (``view_transfer``): for human frames, the view-aligned image against the
  camera the alignment aims at, rendered in the same scene state without the human (the camera
  ``config/view.yaml`` ``target`` puts below the human's, along gravity with the frame's pitch,
  resized to 224x224 as robot frames are):
  PSNR on the pixels the warp filled, aligned vs the unaligned human frame on the same pixels.

Where the replay's base path goes wrong, ``path_sources`` tells apart: the human's true (sway-free)
path from the generator's timeline, the aligned base path (tracking noise and filters), the aligned
bins integrated at the robot's bin speeds (the discretisation), and the replayed robot (execution:
the base's lag and acceleration limits).

``python -m egohumanoid.demos.human_transfer --task trash_disposal,pillow_placement --episodes 5 --out DIR``
runs both on episodes with trial seeds 0..N-1 (styles in turn) and prints a JSON report per task.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from egohumanoid import spec
from egohumanoid.formats.video import open_video
from egohumanoid.tasks.config import TASKS, ConfigError, check_task, default_config


#: Tolerances the action transfer is held to (tests/python/demos/test_demos_human.py), with their reasons.
@dataclass(frozen=True)
class TransferTolerances:
    base_rms_m: float = 0.15  # base path rms error: bins execute 0.2 m/s vs the human's ~0.21 m/s, plus the
    # base's lag at each start and stop (~0.05 m each)
    base_final_m: float = 0.25  # where the replay ends vs where the human ended [m]
    yaw_rms_rad: float = 0.12  # 0.3 rad/s bins vs the human's 0.27-0.32 rad/s turns
    wrist_carry_rms_m: float = 0.03  # wrist displacement while carrying (stage 1): arms held still by both


def _yaw(T: np.ndarray) -> np.ndarray:
    return np.arctan2(T[..., 1, 0], T[..., 0, 0])


def to_start_frame(T_world: np.ndarray, start) -> np.ndarray:
    """Poses in the task frame -> in the frame of the robot's start (x, y, yaw) (the sim's world)."""
    x, y, yaw = (float(v) for v in start)
    c, s = math.cos(yaw), math.sin(yaw)
    S_inv = np.eye(4)
    S_inv[:3, :3] = [[c, s, 0], [-s, c, 0], [0, 0, 1]]
    S_inv[:3, 3] = S_inv[:3, :3] @ [-x, -y, 0.0]
    return S_inv @ T_world


def compare_paths(human, robot, start, until_s: float | None = None) -> dict:
    """Base and wrist paths of a human aligned episode and of the robot's replay (both AlignedEpisode)."""
    th = human.timestamps_s - human.timestamps_s[0]
    tr = robot.timestamps_s - robot.timestamps_s[0]
    hb = to_start_frame(human.base_poses, start)
    rb = robot.base_poses
    n = len(th)
    rx = np.stack([np.interp(th, tr, rb[:, 0, 3]), np.interp(th, tr, rb[:, 1, 3])], axis=1)
    ryaw = np.interp(th, tr, np.unwrap(_yaw(rb)))
    err = np.linalg.norm(hb[:, :2, 3] - rx, axis=1)
    yerr = np.abs((np.unwrap(_yaw(hb)) - ryaw + np.pi) % (2 * np.pi) - np.pi)
    hw = human.wrist_poses[:, :, :3, 3] - human.wrist_poses[:1, :, :3, 3]
    rw = robot.wrist_poses[:, :, :3, 3] - robot.wrist_poses[:1, :, :3, 3]
    rwi = np.stack([[np.interp(th, tr, rw[:, k, c]) for c in range(3)] for k in range(2)], axis=0).transpose(2, 0, 1)
    werr = np.linalg.norm(hw - rwi, axis=2)  # (T, 2)
    m = th <= (until_s if until_s is not None else th[-1])
    return {
        "steps": int(n),
        "base_rms_m": float(np.sqrt(np.mean(err**2))),
        "base_max_m": float(err.max()),
        "base_final_m": float(err[-1]),
        "yaw_rms_rad": float(np.sqrt(np.mean(yerr**2))),
        "human_path_m": float(np.sum(np.linalg.norm(np.diff(hb[:, :2, 3], axis=0), axis=1))),
        "wrist_rms_m": float(np.sqrt(np.mean(werr**2))),
        "wrist_carry_rms_m": float(np.sqrt(np.mean(werr[m] ** 2))),
        "carry_until_s": float(th[m][-1]),
    }


def _planar(T: np.ndarray) -> np.ndarray:
    return np.stack([T[:, 0, 3], T[:, 1, 3], np.unwrap(_yaw(T))], axis=1)


def path_sources(human, robot, truth_world: np.ndarray, start) -> dict:
    """Base-path errors [m] by source, all in the robot's start frame, at the human's aligned steps:
    ``truth_world`` (T, 3) is the human's true sway-free (x, y, yaw) in the task frame at those steps.
    aligned: the aligned base poses vs the truth; bins: the aligned bins integrated at the action
    space's bin speeds from the start vs the truth (the discretisation's error); replay_vs_bins: the
    replayed robot vs those integrated bins (the execution's error); replay: the robot vs the truth."""
    from egohumanoid.align.loco_bins import integrate_bins

    T_truth = np.repeat(np.eye(4)[None], len(truth_world), axis=0)
    c, s = np.cos(truth_world[:, 2]), np.sin(truth_world[:, 2])
    T_truth[:, 0, 0], T_truth[:, 0, 1], T_truth[:, 1, 0], T_truth[:, 1, 1] = c, -s, s, c
    T_truth[:, :2, 3] = truth_world[:, :2]
    truth = _planar(to_start_frame(T_truth, start))
    n = min(len(truth), len(human))
    truth = truth[:n]
    aligned = _planar(to_start_frame(human.base_poses[:n], start))
    bins = integrate_bins(
        human.actions[:n, spec.LOCOMOTION], spec.LocomotionVelocity(), spec.STEP_PERIOD_S, tuple(truth[0])
    )[:n]
    th = human.timestamps_s[:n] - human.timestamps_s[0]
    tr = robot.timestamps_s - robot.timestamps_s[0]
    rb = _planar(robot.base_poses)
    replay = np.stack([np.interp(th, tr, rb[:, i]) for i in range(3)], axis=1)

    def errs(a, b, name):
        e = np.linalg.norm(a[:, :2] - b[:, :2], axis=1)
        return {f"{name}_rms_m": float(np.sqrt(np.mean(e**2))), f"{name}_final_m": float(e[-1])}

    return {
        **errs(aligned, truth, "aligned"),
        **errs(bins, truth, "bins"),
        **errs(replay, bins, "replay_vs_bins"),
        **errs(replay, truth, "replay"),
    }


def replay_on_robot(actions: np.ndarray, scene_path: Path, run_dir: Path, timeout_s: float = 900.0) -> Path:
    """Replay (T, 18) actions open-loop through controller + fake robot in lock-step; the run's folder."""
    run_dir.mkdir(parents=True, exist_ok=True)
    npy = run_dir / "actions.npy"
    np.save(npy, np.asarray(actions, np.float32))
    rec = run_dir / "run"
    duration = len(actions) * 0.05 + 0.5
    cmd = [
        sys.executable,
        "-m",
        "egohumanoid.cli",
        "run",
        "--lockstep",
        "--scene",
        f"file:{scene_path}",
        "--policy",
        f"replay:{npy}",
        "--record",
        str(rec),
        "--duration",
        f"{duration:.2f}",
        "--no-plot",
        "--json",
    ]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, env=os.environ.copy())
    if p.returncode != 0:
        raise RuntimeError(f"the replay run failed ({p.returncode}): {p.stderr[-2000:]}")
    return rec


def action_transfer(
    human, scene_path: Path, run_dir: Path, carry_until_s: float | None = None, truth_world: np.ndarray | None = None
) -> dict:
    """Replay ``human`` (an aligned human episode) on the robot in ``scene_path``; compare; score.
    With ``truth_world`` (the human's true (x, y, yaw) at the aligned steps, task frame) the base
    path's errors by source come too (``path_sources``, under "sources")."""
    from egohumanoid.align import align_robot_episode
    from egohumanoid.demos.human_scene import read_scene_meta
    from egohumanoid.tasks.referee import referee
    from egohumanoid.tasks.scene import STAGES

    meta = read_scene_meta(scene_path)
    rec = replay_on_robot(human.actions, scene_path, run_dir)
    robot = align_robot_episode(rec)
    res, _ = referee(rec)
    out = compare_paths(human, robot, meta["robot_start"], carry_until_s)
    if truth_world is not None:
        out["sources"] = path_sources(human, robot, truth_world, meta["robot_start"])
    first = STAGES[meta["task"]][0][0]
    out.update(
        {
            "replay_stages": res.as_dict()["stages"],
            "replay_stage1": bool(res.stages[0]),
            "stage1": first,
            "replay_success": bool(res.success),
            "run": str(rec),
        }
    )
    return out


def view_transfer(ep, aligned, n_frames: int = 8, view_cfg=None) -> dict:
    """PSNR [dB] of view-aligned frames vs the target camera's render, and of the unaligned frames,
    on the warp's valid pixels, for ``n_frames`` steps spread over the episode."""
    import cv2

    from egohumanoid.align.view import align_view, load_view_config, psnr

    cfg = view_cfg or load_view_config()
    steps = np.unique(np.linspace(0, len(aligned) - 1, n_frames).round().astype(int))
    ids = aligned.frame_index[steps]
    with open_video(ep.video) as v:
        frames = list(v.frames(ids))
    _, depth = ep.render_frames(ids, depth=True)
    Ts = ep.target_transforms(ids, cfg)
    parts = [align_view([f], [d], cfg, T_src_to_dst=T, details=True) for f, d, T in zip(frames, depth, Ts)]
    reprojected = np.concatenate([r.reprojected for r in parts])
    valid_px = np.concatenate([r.valid for r in parts])
    T_dst = ep.cam_T[ids] @ np.linalg.inv(Ts)
    robot, _ = ep.render_frames(ids, human=False, T_world_cam=T_dst)
    out_hw = cfg.out_hw
    aligned_db, raw_db, valid = [], [], []
    for j in range(len(ids)):
        target = cv2.resize(robot[j], (out_hw[1], out_hw[0]), interpolation=cv2.INTER_AREA)
        raw = cv2.resize(frames[j], (out_hw[1], out_hw[0]), interpolation=cv2.INTER_AREA)
        m = valid_px[j]
        aligned_db.append(psnr(reprojected[j], target, m))
        raw_db.append(psnr(raw, target, m))
        valid.append(float(m.mean()))
    return {
        "frames": int(len(ids)),
        "psnr_aligned_db": float(np.mean(aligned_db)),
        "psnr_unaligned_db": float(np.mean(raw_db)),
        "valid_share": float(np.mean(valid)),
        "per_frame_aligned_db": [float(x) for x in aligned_db],
        "per_frame_unaligned_db": [float(x) for x in raw_db],
    }


def true_base(ep, aligned) -> np.ndarray:
    """The human's true sway-free base (x, y, yaw) (T, 3) in the task frame at the aligned steps
    (the generator's timeline; the recording's clock starts at the timeline's 0)."""
    pel, yaw = ep.motion.base(aligned.timestamps_s - aligned.timestamps_s[0])
    return np.stack([pel[:, 0], pel[:, 1], yaw], axis=1)


def dataset_picks(dataset: Path, task: str, episodes: int) -> list[tuple[str, int, Path]]:
    """``episodes`` kept human episodes of ``task`` in a ``dataset build`` output, spread evenly over
    their trial seeds: (style, trial seed, aligned .npz)."""
    root = Path(dataset) / task / "episodes" / "human"
    kept = []
    for f in sorted(root.glob("*/outcome.json")):  # the build's marker of a finished episode (dataset/jobs.py)
        try:
            o = json.loads(f.read_text())
            if o.get("ok") and o.get("kind") == "human":
                kept.append((str(o["style"]), int(o["trial_seed"]), Path(o["aligned_path"])))
        except (ValueError, KeyError, TypeError):
            continue  # a torn or foreign file: not a kept episode
    kept.sort(key=lambda k: k[1])
    if not kept:
        raise ValueError(f"{root}: no kept human episodes (build them with egohumanoid dataset build)")
    idx = np.unique(np.linspace(0, len(kept) - 1, min(episodes, len(kept))).round().astype(int))
    return [kept[i] for i in idx]


def within(action: dict, tol: TransferTolerances = TransferTolerances()) -> dict:
    """Which tolerances one replay meets (see TransferTolerances)."""
    return {
        "base_rms": action["base_rms_m"] <= tol.base_rms_m,
        "base_final": action["base_final_m"] <= tol.base_final_m,
        "yaw_rms": action["yaw_rms_rad"] <= tol.yaw_rms_rad,
        "wrist_carry_rms": action["wrist_carry_rms_m"] <= tol.wrist_carry_rms_m,
    }


def transfer_report(
    task: str,
    episodes: int,
    out: Path,
    view_frames: int = 8,
    replay: bool = True,
    align_overrides: dict | None = None,
    dataset: Path | None = None,
) -> dict:
    """Both checks on human episodes with trial seeds 0..episodes-1 (the task's non-held-out styles in
    turn, lab first), or with ``dataset`` on ``episodes`` of a built dataset's kept human episodes
    (regenerated from their task, style and seed; ``matches_dataset`` says whether the regenerated
    aligned actions equal the dataset's); failed human episodes are counted and skipped.
    ``align_overrides``: a nested dict on config/align.yaml (e.g. {"locomotion": {"discretisation":
    "threshold"}})."""
    from egohumanoid.align import align_human_episode
    from egohumanoid.align.episode import AlignedEpisode
    from egohumanoid.demos.human_episode import HumanEpisodeConfig, generate_human_episode

    if dataset is not None:
        picks = dataset_picks(dataset, task, episodes)
    else:
        fam = default_config().family(task)
        styles = (fam.lab,) + fam.styles("generalized")
        picks = [(styles[seed % len(styles)], seed, None) for seed in range(episodes)]
    rows = []
    for style, seed, built in picks:
        work = out / (f"{style}-{seed}" if built is not None else f"{seed:03d}")
        ep = generate_human_episode(task, style, seed, work, HumanEpisodeConfig())
        row = {"style": style, "trial_seed": seed, "human_ok": ep.ok, "reason": ep.reason}
        try:
            if ep.ok:
                aligned = align_human_episode(ep.hdf5, video=ep.video, config=align_overrides)
                if built is not None:
                    row["matches_dataset"] = bool(np.array_equal(aligned.actions, AlignedEpisode.load(built).actions))
                row["view"] = view_transfer(ep, aligned, view_frames)
                if replay:
                    carry = ep.trial["stage_times_s"][next(iter(ep.trial["stages"]))]
                    row["action"] = action_transfer(
                        aligned, ep.scene_path, work / "replay", carry, true_base(ep, aligned)
                    )
                    row["action"]["within"] = within(row["action"])
        finally:
            ep.close()
        rows.append(row)
    ok = [r for r in rows if r["human_ok"]]
    summary = {"task": task, "episodes": len(rows), "human_success": len(ok)}
    if ok:
        summary["psnr_aligned_db"] = float(np.mean([r["view"]["psnr_aligned_db"] for r in ok]))
        summary["psnr_unaligned_db"] = float(np.mean([r["view"]["psnr_unaligned_db"] for r in ok]))
        if replay:
            for k in ("base_rms_m", "base_final_m", "yaw_rms_rad", "wrist_carry_rms_m", "wrist_rms_m"):
                summary[k] = float(np.mean([r["action"][k] for r in ok]))
            for k in ok[0]["action"]["sources"]:
                summary[f"sources_{k}"] = float(np.mean([r["action"]["sources"][k] for r in ok]))
            summary["replay_stage1_rate"] = float(np.mean([r["action"]["replay_stage1"] for r in ok]))
            summary["replay_success_rate"] = float(np.mean([r["action"]["replay_success"] for r in ok]))
            summary["within_tolerance_rate"] = {
                k: float(np.mean([r["action"]["within"][k] for r in ok])) for k in ok[0]["action"]["within"]
            }
            summary["tolerances"] = asdict(TransferTolerances())
        if dataset is not None:
            summary["matches_dataset"] = int(sum(r.get("matches_dataset", False) for r in ok))
    return {"summary": summary, "episodes": rows}


def picture(tasks, out_png: Path, work: Path, seed: int = 1) -> Path:
    """One row per task: the ego view while carrying and while manipulating (raw, with the human's
    hands), the manipulation frame view-aligned, and the target camera's render (no human)."""
    import cv2

    from egohumanoid.align.view import align_view, load_view_config
    from egohumanoid.demos.human_episode import HumanEpisodeConfig, generate_human_episode

    cfg = load_view_config()
    rows = []
    for task in tasks:
        style = default_config().family(task).styles("generalized")[seed % 6]
        ep = generate_human_episode(task, style, seed, work / task, HumanEpisodeConfig(video=False))
        try:
            marks = list(ep.info["marks"].values())
            fps = ep.info["fps"]
            manip = [e[0] for e in ep.info["events"] if e[1] in ("release", "grasp")][-1] - 0.3
            ids = [int(marks[0] * fps * 0.6), int(manip * fps)]
            raw, depth = ep.render_frames(ids, depth=True)
            T = ep.target_transforms(ids[1:], cfg)
            al = align_view(list(raw[1:]), depth[1:], cfg, T_src_to_dst=T[0])[0]
            T_dst = ep.cam_T[ids[1:]] @ np.linalg.inv(T)
            tgt, _ = ep.render_frames(ids[1:], human=False, T_world_cam=T_dst)
            sz = (cfg.out_hw[1], cfg.out_hw[0])
            rows.append(
                np.concatenate(
                    [
                        cv2.resize(raw[0], (398, 224)),
                        cv2.resize(raw[1], (398, 224)),
                        al,
                        cv2.resize(tgt[0], sz, interpolation=cv2.INTER_AREA),
                    ],
                    axis=1,
                )
            )
        finally:
            ep.close()
    out_png.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out_png), np.concatenate(rows, axis=0)[:, :, ::-1])
    return out_png


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m egohumanoid.demos.human_transfer",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--task", required=True, help="a task, several comma-separated, or all")
    p.add_argument("--episodes", type=int, default=5)
    p.add_argument(
        "--dataset",
        type=Path,
        default=None,
        help="check --episodes of this `dataset build` output's "
        "kept human episodes (spread over their seeds) instead of generating seeds 0..N-1",
    )
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--view-frames", type=int, default=8)
    p.add_argument("--no-replay", action="store_true", help="view transfer only (no robot runs)")
    p.add_argument(
        "--discretisation",
        choices=("displacement", "threshold"),
        default=None,
        help="override config/align.yaml locomotion.discretisation (threshold: the paper's rule)",
    )
    p.add_argument(
        "--picture",
        type=Path,
        default=None,
        help="only write a PNG of ego frames (raw while carrying, "
        "raw / view-aligned / target while manipulating), one row per task in --task (comma-separated)",
    )
    args = p.parse_args(argv)
    if args.picture is not None:
        print(picture(args.task.split(","), args.picture, args.out))
        return 0
    overrides = {"locomotion": {"discretisation": args.discretisation}} if args.discretisation else None
    tasks = list(TASKS) if args.task == "all" else [t for t in args.task.split(",") if t]
    try:
        for t in tasks:
            check_task(t)
    except ConfigError as e:
        p.error(str(e))
    for task in tasks:
        out = args.out / task if len(tasks) > 1 else args.out
        try:
            rep = transfer_report(
                task, args.episodes, out, args.view_frames, not args.no_replay, overrides, dataset=args.dataset
            )
        except ValueError as e:
            print(f"human_transfer: {task}: {e}", file=sys.stderr)
            return 2
        out.mkdir(parents=True, exist_ok=True)
        (out / "transfer_report.json").write_text(json.dumps(rep, indent=1))
        print(json.dumps(rep["summary"]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
