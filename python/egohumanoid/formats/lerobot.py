"""LeRobot v2.1 dataset writer (the version openpi reads), with openpi norm stats beside it.

Layout written::

    meta/info.json  meta/episodes.jsonl  meta/tasks.jsonl  meta/episodes_stats.jsonl  meta/stats.json
    data/chunk-000/episode_000000.parquet
    videos/chunk-000/observation.images.ego/episode_000000.mp4     (224x224, h264 rgb24 lossless)
    norm_stats.json                                                 (openpi: mean, std, q01, q99)

Per frame the columns of ``lerobot_core`` (``action``, ``timestamp``, ``frame_index``,
``episode_index``, ``index``, ``task_index``, ``source``). The task string per frame is
``tasks[task_index]``. The norm stats rule and the atomic write: ``lerobot_core``, shared with the
v3.0 writer (``lerobot_v3.py``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from egohumanoid import spec
from egohumanoid.formats.lerobot_core import (
    CHUNKS_SIZE,
    IMAGE_KEY,
    ExportError,
    ExportItem,
    check_norm_stats,
    checked_actions,
    episode_stats,
    episode_tags,
    frames_table,
    info_json,
    perturbed_flags,
    read_info,
    sampled_frames,
    staged,
    video_frame_count,
    write_frames,
    write_stats,
)
from egohumanoid.formats.video import LOSSLESS, write_mp4

CODEBASE_VERSION = "v2.1"
DATA_PATH = "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet"
VIDEO_PATH = "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4"


def write_lerobot(
    items: list[ExportItem],
    out: str | Path,
    fps: float = spec.RATE_HZ,
    force: bool = False,
    resize: str = "stretch",
    codec: str = LOSSLESS,
    robot_type: str = "unitree_g1_dex3",
    progress=None,
) -> Path:
    """Write the dataset atomically to ``out``; returns ``out``. Raises ExportError / FileExistsError."""
    out = Path(out)
    with staged(out, items, force) as tmp:
        tasks: dict[str, int] = {}
        episodes, ep_stats = [], []
        total = 0
        for e, item in enumerate(items):
            actions = checked_actions(item, e)
            ti = tasks.setdefault(item.task, len(tasks))
            chunk = e // CHUNKS_SIZE
            ppath = tmp / DATA_PATH.format(episode_chunk=chunk, episode_index=e)
            vpath = tmp / VIDEO_PATH.format(episode_chunk=chunk, video_key=IMAGE_KEY, episode_index=e)
            ppath.parent.mkdir(parents=True, exist_ok=True)
            vpath.parent.mkdir(parents=True, exist_ok=True)
            write_frames(ppath, frames_table(actions, e, total, ti, item.source, fps, perturbed_flags(item)))
            samples: list[np.ndarray] = []
            n = write_mp4(vpath, sampled_frames(item, resize, samples), fps, codec=codec)
            if n != len(actions):
                raise ExportError(f"episode {item.name or e}: {n} frames for {len(actions)} actions")
            t = len(actions)
            ep_stats.append(
                {"episode_index": e, "stats": episode_stats(actions, e, total, ti, fps, samples, perturbed_flags(item))}
            )
            episodes.append(
                {"episode_index": e, "tasks": [item.task], "length": t, "source": item.source, **episode_tags(item)}
            )
            total += t
            if progress is not None:
                progress(e)
        info = info_json(
            CODEBASE_VERSION,
            robot_type,
            len(items),
            total,
            len(tasks),
            fps,
            DATA_PATH,
            VIDEO_PATH,
            codec,
            total_videos=len(items),
            total_chunks=(len(items) - 1) // CHUNKS_SIZE + 1,
            chunks_size=CHUNKS_SIZE,
        )
        (tmp / "meta" / "info.json").write_text(json.dumps(info, indent=4))
        _jsonl(tmp / "meta" / "episodes.jsonl", episodes)
        _jsonl(tmp / "meta" / "tasks.jsonl", [{"task_index": i, "task": t} for t, i in tasks.items()])
        _jsonl(tmp / "meta" / "episodes_stats.jsonl", ep_stats)
        write_stats(tmp, [s["stats"] for s in ep_stats], items)
        verify_lerobot(tmp)
    return out


def _jsonl(path: Path, rows: list[dict]) -> None:
    with open(path, "w") as f:
        for r in rows:
            f.write(json.dumps(r) + "\n")


def _read_jsonl(path: Path) -> list[dict]:
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def verify_lerobot(root: str | Path) -> dict:
    """Read a written dataset back and check it against its own metadata. Returns info.json."""
    import pyarrow.parquet as pq

    root = Path(root)
    info = read_info(root, CODEBASE_VERSION)
    episodes = _read_jsonl(root / "meta" / "episodes.jsonl")
    tasks = _read_jsonl(root / "meta" / "tasks.jsonl")
    stats = _read_jsonl(root / "meta" / "episodes_stats.jsonl")
    if not (len(episodes) == len(stats) == info["total_episodes"]):
        raise ExportError(
            f"{root}: {len(episodes)} episodes, {len(stats)} stats rows, info says {info['total_episodes']}"
        )
    if len(tasks) != info["total_tasks"]:
        raise ExportError(f"{root}: {len(tasks)} tasks, info says {info['total_tasks']}")
    index = 0
    for ep in episodes:
        e = ep["episode_index"]
        chunk = e // info["chunks_size"]
        table = pq.read_table(root / info["data_path"].format(episode_chunk=chunk, episode_index=e))
        t = ep["length"]
        if table.num_rows != t:
            raise ExportError(f"{root}: episode {e} parquet has {table.num_rows} rows, episodes.jsonl says {t}")
        for k in info["features"]:
            if info["features"][k]["dtype"] != "video" and k not in table.column_names:
                raise ExportError(f"{root}: episode {e} parquet lacks column '{k}'")
        actions = np.asarray(table.column("action").to_pylist(), dtype=np.float32)
        if actions.shape != (t, spec.ACTION_DIM):
            raise ExportError(f"{root}: episode {e} action shape {actions.shape}")
        spec.validate_actions(actions)
        idx = np.asarray(table.column("index"))
        if not np.array_equal(idx, np.arange(index, index + t)):
            raise ExportError(f"{root}: episode {e} global index is not contiguous")
        if not np.array_equal(np.asarray(table.column("frame_index")), np.arange(t)):
            raise ExportError(f"{root}: episode {e} frame_index is not 0..T-1")
        index += t
        vpath = root / info["video_path"].format(episode_chunk=chunk, video_key=IMAGE_KEY, episode_index=e)
        n = video_frame_count(vpath)
        if n != t:
            raise ExportError(f"{vpath}: {n} frames, expected {t}")
    if index != info["total_frames"]:
        raise ExportError(f"{root}: {index} frames, info says {info['total_frames']}")
    check_norm_stats(root)
    return info
