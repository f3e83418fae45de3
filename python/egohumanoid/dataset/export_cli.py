"""``egohumanoid export lerobot INPUT... --out DIR --task TEXT``: a LeRobot v2.1 dataset.

INPUT: aligned episodes (``.npz`` from ``egohumanoid align actions``) or raw ones (human HDF5,
robot LCM log / run dir), aligned on the fly. Frames: the episode's own ego video (human: the
video recorded in the aligned episode's meta or ``<stem>.mp4`` / ``<stem>/`` next to the HDF5;
robot: the camera frames of its log, raw or compact; a ``dataset build`` episode's aligned file: of
the run beside it), resized to 224x224; or, with ``--aligned-frames DIR``,
the view-aligned frames of each episode: ``DIR/<stem>/frames/`` (what ``egohumanoid align view
EGO_VIDEO --out DIR/<stem>`` writes), ``DIR/<stem>.mp4`` or an image folder ``DIR/<stem>/``; one
frame per step, or one per source-video frame (then indexed like the source video).
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import numpy as np

from egohumanoid.formats.lerobot import ExportItem, write_lerobot
from egohumanoid.formats.robot_lcm import read_robot_log
from egohumanoid.formats.video import CODECS, LOSSLESS, VideoFrames, find_video

log = logging.getLogger(__name__)


def add_arguments(p) -> None:
    p.add_argument("inputs", nargs="+", help="aligned .npz episodes, or raw HDF5 / LCM logs")
    p.add_argument("--out", required=True, help="dataset folder to create")
    p.add_argument("--task", required=True, help="task instruction stored for every frame")
    p.add_argument("--force", action="store_true", help="replace an existing dataset")
    p.add_argument("--aligned-frames", default=None, help="folder of view-aligned frames per episode")
    p.add_argument(
        "--resize",
        choices=("stretch", "pad", "crop"),
        default="stretch",
        help="how frames become 224x224 (stretch, as the paper)",
    )
    p.add_argument(
        "--codec",
        default=LOSSLESS,
        choices=CODECS,
        help=f"video codec: {LOSSLESS} (default: H.264 RGB at quantiser 0, the frames exactly as rendered, "
        "what training needs) or a lossy encoder (libx264 yuv420p, libsvtav1) for a smaller copy",
    )
    p.add_argument("--config", default=None, help="alignment YAML for raw inputs")
    p.add_argument(
        "--episode-tags",
        action="store_true",
        help="tag each episode with the task, scene style and trial seed its aligned meta records "
        "(task_name, scene_style, trial_seed, as `dataset build` tags them: episode subsets and seed checks use them)",
    )


#: Aligned-episode meta key -> the episode tag `dataset build` writes (dataset/build.py export).
META_TAGS = {"task": "task_name", "style": "scene_style", "trial_seed": "trial_seed"}


def episode_tags(meta: dict) -> dict:
    """The tags of an episode from its aligned meta (those it has)."""
    return {tag: meta[k] for k, tag in META_TAGS.items() if meta.get(k) is not None}


def _load(path: Path, config):
    from egohumanoid.align.actions import align_human_episode, align_robot_episode
    from egohumanoid.align.episode import AlignedEpisode

    if path.suffix == ".npz":
        return AlignedEpisode.load(path)
    if path.suffix.lower() in (".hdf5", ".h5"):
        from egohumanoid.formats.robot_hdf5 import is_official_robot_hdf5

        if is_official_robot_hdf5(path):  # the official release's robot layout
            from egohumanoid.align.actions import align_robot_hdf5_episode

            return align_robot_hdf5_episode(path, video=find_video(path), config=config)
        return align_human_episode(path, video=find_video(path), config=config)
    return align_robot_episode(path, config=config)


def _robot_log(ep, source: Path | None) -> str:
    """The run log of a robot episode: its aligner's ``meta["path"]``, or, for an aligned file of a
    ``dataset build`` episode (whose meta ``path`` names how it was run: inproc, lcm), the run beside it
    (``run/``, raw or compact)."""
    log = str(ep.meta.get("path", ""))
    if (log and Path(log).exists()) or (log and Path(log + ".xz").exists()):
        return log
    if source is not None and source.suffix == ".npz" and (source.parent / "run").is_dir():
        return str(source.parent / "run")
    return log


def frame_provider(ep, name: str, aligned_dir: str | None, source: Path | None = None):
    """A callable yielding one frame per step of ``ep`` (``source``: the file it was loaded from)."""
    if aligned_dir is not None:
        root = Path(aligned_dir)
        cands = [root / f"{name}.mp4", root / name / "frames", root / name]
        src = next((c for c in cands if c.exists()), None)
        if src is None:
            raise FileNotFoundError(
                f"no aligned frames for '{name}' in {aligned_dir} (expected {name}/frames/, {name}.mp4 or {name}/)"
            )
        v = VideoFrames(src, recording_t0_ns=0, fps=20.0)
        if len(v) == len(ep):
            idx = np.arange(len(ep))
        elif len(v) > int(ep.frame_index.max()) and ep.frame_index.min() >= 0:
            idx = ep.frame_index
        else:
            raise ValueError(f"{src}: {len(v)} aligned frames match neither the {len(ep)} steps nor the source video")
        return lambda: v.frames(idx)
    if ep.frame_index.min() < 0:
        raise ValueError(
            f"episode '{name}' has no video frames (align it with its ego video, or pass --aligned-frames)"
        )
    if ep.meta.get("format") == "official_robot_hdf5" and ep.meta.get("image_rows") is not None:
        from egohumanoid.formats.robot_hdf5 import read_robot_hdf5_frames

        rows = np.asarray(ep.meta["image_rows"])[ep.frame_index]
        return lambda: iter(read_robot_hdf5_frames(ep.meta["path"], rows))
    if ep.source == "robot" and ep.meta.get("format") != "official_robot_hdf5":
        rec = read_robot_log(_robot_log(ep, source))
        return lambda: rec.camera_frames(ep.frame_index)
    video = ep.meta.get("video")
    if not video or not Path(video).exists():
        raise FileNotFoundError(f"episode '{name}': its video {video} is not there")
    v = VideoFrames(video, recording_t0_ns=0)
    return lambda: v.frames(ep.frame_index)


def main(args) -> int:
    from tqdm import tqdm

    if Path(args.out).exists() and not args.force:  # before minutes of loading, not after
        print(f"export lerobot: {args.out} exists; pass --force to replace it", file=sys.stderr)
        return 2
    items, failures = [], []
    inputs = []
    for s in args.inputs:  # a folder of aligned episodes (the output of `align actions`) means its .npz files
        p = Path(s)
        npz = sorted(p.glob("*.npz")) if p.is_dir() else []
        inputs += [str(f) for f in npz] if npz else [s]
    for s in tqdm(inputs, desc="load episodes", unit="episode", file=sys.stderr):
        p = Path(s)
        try:
            ep = _load(p, args.config)
            items.append(
                ExportItem(
                    actions=ep.actions,
                    task=args.task,
                    source=ep.source,
                    frames=frame_provider(ep, p.stem, args.aligned_frames, p),
                    name=p.stem,
                    tags=episode_tags(ep.meta) if args.episode_tags else {},
                )
            )
        except Exception as e:  # reported by name; the others go on
            failures.append((s, f"{type(e).__name__}: {e}"))
    for s, err in failures:
        print(f"FAILED {s}: {err}", file=sys.stderr)
    if not items:
        print("export lerobot: no episode could be loaded", file=sys.stderr)
        return 2
    bar = tqdm(total=len(items), desc="write episodes", unit="episode", file=sys.stderr)
    try:
        out = write_lerobot(
            items, args.out, force=args.force, resize=args.resize, codec=args.codec, progress=lambda e: bar.update()
        )
    except FileExistsError as e:
        print(f"export lerobot: {e}", file=sys.stderr)
        return 2
    finally:
        bar.close()
    frames = sum(len(i.actions) for i in items)
    print(f"wrote {out}: {len(items)} episodes, {frames} frames, verified; {len(failures)} input(s) failed")
    return 0 if not failures else 1
