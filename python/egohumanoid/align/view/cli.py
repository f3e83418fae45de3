"""``egohumanoid align view INPUT --out DIR``: human frames to the robot viewpoint.

INPUT is one episode: a folder of images (png/jpg, sorted by name), an mp4 file, or
``sim:SEEDS`` (ground-truth MuJoCo scenes, e.g. ``sim:0-3`` or ``sim:0,2``; depth and the true
robot view come from the simulator, and each pair's true robot offset is used).

Writes ``DIR/frames/<key>.png`` (224x224 RGB, for the LeRobot exporter), with ``--preview``
``DIR/previews/<key>.png`` (human | depth | reprojected with holes | inpainted | true robot view),
and ``DIR/manifest.json`` (config, per-frame camera drop and hole fraction). Every file is
written atomically (temporary name, then rename), so an interrupted run is resumed by running
the same command again: finished frames are skipped.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import os
import re
import sys
import zlib
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from egohumanoid.config import override

log = logging.getLogger(__name__)

IMAGE_EXTS = (".png", ".jpg", ".jpeg", ".bmp")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", help="folder of images, an .mp4 file, or sim:SEEDS (e.g. sim:0-3)")
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument(
        "--depth",
        default=None,
        help="file:DIR (recorded metric depth, <key>.npy or 16-bit png in mm), sim, or "
        "moge[:WEIGHTS] (default: config depth.provider; sim for sim: input)",
    )
    parser.add_argument("--config", default=None, help="view config (default config/view.yaml)")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config value, e.g. --set target.drop_m=0.3 (repeatable)",
    )
    parser.add_argument("--inpaint", choices=("opencv", "sd2"), default=None, help="override inpaint.provider")
    parser.add_argument(
        "--training", action="store_true", help="apply the paper's +-noise to the camera drop (seeded by --seed)"
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seed of the training-time draw (combined with the episode's name, so episodes differ)",
    )
    parser.add_argument("--batch-size", type=int, default=None, help="frames per batch (default: config)")
    parser.add_argument("--views", type=int, default=3, help="sim input: view pairs per scene (default 3)")
    parser.add_argument("--preview", action="store_true", help="write a PNG grid per sample")
    parser.add_argument("--preview-every", type=int, default=1, help="preview every N-th frame (default 1)")
    parser.add_argument("--limit", type=int, default=None, help="process at most N frames")


# ---------------------------------------------------------------------------------------------
# Inputs


@dataclasses.dataclass
class _Item:
    key: str
    rgb: np.ndarray | None = None  # sim only; folders and videos are read while processing
    path: Path | None = None
    depth: np.ndarray | None = None  # sim only
    robot: np.ndarray | None = None  # sim only
    T: np.ndarray | None = None  # sim only: true human -> robot transform
    K: np.ndarray | None = None  # sim only
    drop_m: float = float("nan")


def _episode_name(spec: str) -> str:
    """Name of the episode an INPUT holds: the folder's or video's name (path-independent)."""
    return spec if spec.startswith("sim:") else Path(spec).resolve().name


def _parse_seeds(spec: str) -> list[int]:
    seeds: list[int] = []
    for part in spec.split(","):
        m = re.fullmatch(r"\s*(\d+)\s*(?:-\s*(\d+)\s*)?", part)
        if not m:
            raise ValueError(f"bad seed list '{spec}': use e.g. sim:0-3 or sim:0,2,5")
        a, b = int(m.group(1)), int(m.group(2) or m.group(1))
        seeds.extend(range(a, b + 1))
    return seeds


def _sim_items(spec: str, views: int) -> list[_Item]:
    from egohumanoid.align.view.scenes import GroundTruthScene

    items = []
    for seed in tqdm(_parse_seeds(spec), desc="render scenes", leave=False):
        with GroundTruthScene(seed) as scene:
            for v, p in enumerate(scene.view_pairs(views)):
                h, r = scene.render(p.T_world_human), scene.render(p.T_world_robot)
                items.append(
                    _Item(
                        f"s{seed:03d}_v{v:02d}",
                        h.rgb,
                        depth=h.depth,
                        robot=r.rgb,
                        T=p.T_human_to_robot,
                        K=scene.K,
                        drop_m=p.drop_m,
                    )
                )
    return items


def _folder_items(folder: Path) -> list[_Item]:
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_EXTS)
    if not files:
        raise FileNotFoundError(f"no images ({', '.join(IMAGE_EXTS)}) in {folder}")
    return [_Item(p.stem, path=p) for p in files]


class _Frames:
    """RGB of item i: in memory (sim), read from its file (folder), or decoded in order (video)."""

    def __init__(self, items: list[_Item], video: Path | None = None):
        self.items = items
        self._video = _video_frames(video) if video is not None else None
        self._next = 0

    def get(self, i: int) -> np.ndarray:
        it = self.items[i]
        if it.rgb is not None:
            return it.rgb
        if self._video is None:
            return _read_rgb(it.path)
        if i < self._next:
            raise RuntimeError("video frames must be requested in increasing order")
        for _ in range(i - self._next):
            next(self._video)
        try:
            frame = next(self._video)
        except StopIteration:
            raise ValueError(f"{it.path} ended before frame {i}") from None
        self._next = i + 1
        return frame


def _read_rgb(path: Path) -> np.ndarray:
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError(f"cannot read image {path}")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def _video_frames(path: Path):
    """Decoded RGB frames of a video, one at a time (an episode need not fit in memory)."""
    import av

    with av.open(str(path)) as container:
        for frame in container.decode(video=0):
            yield frame.to_ndarray(format="rgb24")


def _video_items(path: Path) -> list[_Item]:
    """One item per frame (keys 000000, ...), without pixels: they are decoded while processing."""
    import av

    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        n = stream.frames or sum(1 for _ in container.demux(stream) if _.size)
    if not n:
        raise ValueError(f"{path} has no video frames")
    return [_Item(f"{i:06d}", path=path) for i in range(n)]


# ---------------------------------------------------------------------------------------------
# Atomic writes


def _write_png(path: Path, rgb: np.ndarray) -> None:
    tmp = path.with_name(f".{path.stem}.tmp.png")
    if not cv2.imwrite(str(tmp), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
        raise OSError(f"could not write {tmp}")
    os.replace(tmp, path)


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(data, indent=2))
    os.replace(tmp, path)


# ---------------------------------------------------------------------------------------------


def _load_config(args):
    from egohumanoid.align.view.config import load_view_config

    cfg = load_view_config(args.config)
    for assignment in args.set:
        cfg = override(cfg, assignment)
    if args.inpaint:
        cfg = dataclasses.replace(cfg, inpaint=dataclasses.replace(cfg.inpaint, provider=args.inpaint))
    if args.batch_size:
        cfg = dataclasses.replace(cfg, batch_size=args.batch_size)
    return cfg.validate()


def main(args: argparse.Namespace) -> int:
    from egohumanoid.align.view.depth import ProviderUnavailable, SimDepth
    from egohumanoid.align.view.inpaint import TemporalConsistency
    from egohumanoid.align.view.pipeline import (
        align_view,
        make_depth_provider,
        make_inpainter_from_config,
        resize_to,
        sample_drops,
    )
    from egohumanoid.align.view.preview import preview_grid

    cfg = _load_config(args)
    out = Path(args.out)
    frames_dir, prev_dir = out / "frames", out / "previews"
    frames_dir.mkdir(parents=True, exist_ok=True)
    if args.preview:
        prev_dir.mkdir(exist_ok=True)
    for stale in list(frames_dir.glob(".*.tmp.png")) + (list(prev_dir.glob(".*.tmp.png")) if args.preview else []):
        stale.unlink()

    sim = args.input.startswith("sim:")
    src = Path(args.input)
    try:
        if sim:
            if args.depth not in (None, "sim"):
                raise ValueError("sim: input brings its own depth; drop --depth or use --depth sim")
            items = _sim_items(args.input[4:], args.views)
        elif args.depth == "sim":
            raise ValueError("--depth sim needs INPUT sim:SEEDS (simulated frames come with their depth)")
        elif src.is_dir():
            items = _folder_items(src)
        elif src.is_file() and src.suffix.lower() in (".mp4", ".mov", ".mkv", ".avi"):
            items = _video_items(src)
        else:
            raise FileNotFoundError(f"INPUT {args.input} is neither a folder of images, a video, nor sim:SEEDS")
    except (ValueError, FileNotFoundError) as e:
        print(f"egohumanoid align view: {e}", file=sys.stderr)
        return 2
    if args.limit is not None:
        items = items[: args.limit]
    frames = _Frames(items, src if (not sim and src.is_file()) else None)

    try:
        inpainter = make_inpainter_from_config(cfg)
        if sim:
            provider = SimDepth({it.key: it.depth for it in items})
        else:
            first = (
                items[0].rgb
                if items[0].rgb is not None
                else (next(_video_frames(src)) if src.is_file() else _read_rgb(items[0].path))
            )
            provider = make_depth_provider(cfg, args.depth, cfg.camera.K_for(first.shape[:2]))
    except (ProviderUnavailable, ValueError, FileNotFoundError) as e:
        print(f"egohumanoid align view: {e}", file=sys.stderr)
        return 2

    # One draw for the whole episode (or per frame), independent of batching and of resuming.
    # The draw is keyed by (--seed, episode name): episodes processed with the same --seed still
    # get different offsets (the augmentation), and one episode always gets the same (resume).
    episode_id = zlib.crc32(_episode_name(args.input).encode())
    drops = (
        np.array([it.drop_m for it in items])
        if sim
        else sample_drops(cfg, len(items), args.training, (args.seed, episode_id))
    )
    manifest_path = out / "manifest.json"
    depth_spec = args.depth or ("sim" if sim else cfg.depth.provider)
    if depth_spec.startswith("file:"):
        depth_spec = f"file:{Path(depth_spec[5:]).resolve()}"
    settings = {
        "input": args.input if sim else str(src.resolve()),
        "depth": depth_spec,
        "inpaint": cfg.inpaint.provider,
        "training": args.training,
        "seed": args.seed,
        "episode_id": episode_id,
        "out_hw": list(cfg.out_hw),
        "config": json.loads(json.dumps(dataclasses.asdict(cfg))),
    }
    manifest = json.loads(manifest_path.read_text()) if manifest_path.exists() else {}
    if manifest:

        def output_affecting(d):  # batching changes no frame (tested), so a resume may use another
            return {**d, "config": {k: v for k, v in d.get("config", {}).items() if k != "batch_size"}}

        old = output_affecting(manifest)
        changed = sorted(k for k, v in output_affecting(settings).items() if k in old and old[k] != v)
        if changed:
            print(
                f"egohumanoid align view: {out} holds a run with different settings ({', '.join(changed)}); "
                "resuming would mix them: use another --out or delete it",
                file=sys.stderr,
            )
            return 2
    frames_meta = manifest.get("frames", {})

    def done(i: int) -> bool:
        # a frame counts as done only once the manifest has it: a run killed inside a batch has
        # written some PNGs whose metadata never reached the manifest, and those are redone
        it = items[i]
        return (
            it.key in frames_meta
            and (frames_dir / f"{it.key}.png").exists()
            and not (args.preview and i % args.preview_every == 0 and not (prev_dir / f"{it.key}.png").exists())
        )

    todo = [i for i in range(len(items)) if not done(i)]
    temporal = TemporalConsistency(cfg.inpaint.temporal_alpha) if cfg.inpaint.temporal and not sim else None
    if temporal is not None and todo:
        # Each frame's hole content depends on the previous output: redo everything after the first
        # missing frame, starting from the previous frame's written output and its hole mask, so a
        # resumed episode is identical to an uninterrupted one.
        todo = list(range(todo[0], len(items)))
        if todo[0] > 0:
            k = todo[0] - 1
            prev = _read_rgb(frames_dir / f"{items[k].key}.png")
            res = align_view(
                [frames.get(k)],
                provider,
                cfg,
                keys=[items[k].key],
                drops_m=drops[k : k + 1],
                inpainter=inpainter,
                details=True,
            )
            temporal.seed(prev, ~res.valid[0])
    skipped = len(items) - len(todo)
    if skipped:
        log.info("resuming: %d of %d frames already done", skipped, len(items))

    bar = tqdm(total=len(items), initial=skipped, desc="align view", unit="frame")
    try:
        for start in range(0, len(todo), cfg.batch_size):
            idxs = todo[start : start + cfg.batch_size]
            batch = [items[i] for i in idxs]
            rgbs = [frames.get(i) for i in idxs]
            if sim:
                results = [
                    align_view(
                        [r],
                        provider,
                        cfg,
                        keys=[it.key],
                        K_src=it.K,
                        T_src_to_dst=it.T,
                        inpainter=inpainter,
                        details=True,
                    )
                    for r, it in zip(rgbs, batch)
                ]
                per = [(res.images[0], res.reprojected[0], res.valid[0], res.depth[0]) for res in results]
            else:
                res = align_view(
                    rgbs,
                    provider,
                    cfg,
                    keys=[it.key for it in batch],
                    drops_m=drops[idxs],
                    inpainter=inpainter,
                    temporal=temporal,
                    details=True,
                )
                per = [(res.images[j], res.reprojected[j], res.valid[j], res.depth[j]) for j in range(len(batch))]
            for j, (it, (img, warped, valid, depth)) in enumerate(zip(batch, per)):
                idx = idxs[j]
                _write_png(frames_dir / f"{it.key}.png", img)
                if args.preview and idx % args.preview_every == 0:
                    robot = resize_to(it.robot, cfg.out_hw) if it.robot is not None else None
                    grid = preview_grid(
                        rgbs[j], depth, warped, valid, img, robot, title=f"{it.key}  drop {drops[idx]:.3f} m"
                    )
                    _write_png(prev_dir / f"{it.key}.png", grid)
                frames_meta[it.key] = {
                    "drop_m": None if np.isnan(drops[idx]) else float(drops[idx]),
                    "hole_fraction": float((~valid).mean()),
                }
            bar.update(len(batch))
            _write_json(manifest_path, {**settings, "frames": frames_meta})
    except (ValueError, FileNotFoundError, ProviderUnavailable) as e:
        bar.close()
        print(f"egohumanoid align view: {e} (finished frames are kept; rerun to resume)", file=sys.stderr)
        return 2
    bar.close()
    if not manifest_path.exists():
        _write_json(manifest_path, {**settings, "frames": frames_meta})
    print(f"{len(items)} frames in {frames_dir} ({skipped} were already done)", file=sys.stderr)
    return 0
