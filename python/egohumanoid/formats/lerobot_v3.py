"""LeRobot v3.0 dataset writer (the format LeRobot 0.4.x reads), next to formats/lerobot.py's v2.1.

Layout written (v3.0 packs many episodes per file; the metadata says where each one lies)::

    meta/info.json                                   codebase_version v3.0, path templates, features
    meta/stats.json  meta/tasks.parquet              tasks: index = the task text, column task_index
    meta/episodes/chunk-000/file-000.parquet         one row per episode: length, tasks, data and video
                                                     offsets, stats/action/*, the episode's tags
    data/chunk-000/file-000.parquet                  the frames of all episodes, in order
    videos/observation.images.ego/chunk-000/file-000.mp4   the episodes' frames back to back
    norm_stats.json                                  openpi norm stats (as v2.1)

Per frame the columns of ``lerobot_core``, as v2.1 (``action``, ``timestamp`` (within its episode),
``frame_index``, ``episode_index``, ``index``, ``task_index``, ``source``). A video file holds at
most ``EPISODES_PER_VIDEO_FILE`` episodes (LeRobot rolls over at a size; any split reads the same),
a data file at most ``FRAMES_PER_DATA_FILE`` frames. Atomic like v2.1: written to a temporary
sibling, verified (``verify_lerobot_v3``), then renamed into place (``lerobot_core.staged``).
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

CODEBASE_VERSION = "v3.0"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
TASKS_PATH = "meta/tasks.parquet"
EPISODES_PER_VIDEO_FILE = 100
FRAMES_PER_DATA_FILE = 200_000


def _loc(n: int) -> tuple[int, int]:
    """(chunk_index, file_index) of the n-th file."""
    return n // CHUNKS_SIZE, n % CHUNKS_SIZE


def _write_tasks(path: Path, tasks: dict[str, int]) -> None:
    """tasks.parquet as pandas writes a frame indexed by the task text (LeRobot reads it with pandas)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    names = sorted(tasks, key=tasks.get)
    table = pa.table(
        {"task_index": pa.array([tasks[n] for n in names], pa.int64()), "task": pa.array(names, pa.string())}
    )
    pandas_meta = {
        "index_columns": ["task"],
        "column_indexes": [],
        "columns": [
            {
                "name": "task_index",
                "field_name": "task_index",
                "pandas_type": "int64",
                "numpy_type": "int64",
                "metadata": None,
            },
            {"name": "task", "field_name": "task", "pandas_type": "unicode", "numpy_type": "object", "metadata": None},
        ],
        "creator": {"library": "pyarrow", "version": pa.__version__},
        "pandas_version": "2.2.0",
    }
    pq.write_table(table.replace_schema_metadata({b"pandas": json.dumps(pandas_meta).encode()}), path)


def write_lerobot_v3(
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
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(out)
    with staged(out, items, force) as tmp:
        tasks: dict[str, int] = {}
        rows: list[dict] = []
        all_stats: list[dict] = []
        tables, data_file, data_frames, total = [], 0, 0, 0

        def flush_data() -> None:
            nonlocal tables, data_file, data_frames
            if tables:
                c, f = _loc(data_file)
                p = tmp / DATA_PATH.format(chunk_index=c, file_index=f)
                p.parent.mkdir(parents=True, exist_ok=True)
                write_frames(p, pa.concat_tables(tables))
                tables, data_file, data_frames = [], data_file + 1, 0

        for g0 in range(0, len(items), EPISODES_PER_VIDEO_FILE):
            group = list(range(g0, min(g0 + EPISODES_PER_VIDEO_FILE, len(items))))
            vfile = g0 // EPISODES_PER_VIDEO_FILE
            vc, vf = _loc(vfile)
            vpath = tmp / VIDEO_PATH.format(video_key=IMAGE_KEY, chunk_index=vc, file_index=vf)
            vpath.parent.mkdir(parents=True, exist_ok=True)
            counts: dict[int, int] = {}
            samples: dict[int, list] = {}

            def frames(group=group, samples=samples, counts=counts):  # bound now: consumed in this iteration
                for e in group:
                    item = items[e]
                    samples[e], counts[e] = [], 0
                    for f in sampled_frames(item, resize, samples[e]):
                        counts[e] += 1
                        yield f
                    if counts[e] != len(item.actions):
                        raise ExportError(
                            f"episode {item.name or e}: {counts[e]} frames for {len(item.actions)} actions"
                        )

            write_mp4(vpath, frames(), fps, codec=codec)
            v_start = 0
            for e in group:
                item = items[e]
                actions = checked_actions(item, e)
                t = len(actions)
                ti = tasks.setdefault(item.task, len(tasks))
                if data_frames and data_frames + t > FRAMES_PER_DATA_FILE:
                    flush_data()
                dc, df = _loc(data_file)
                tables.append(frames_table(actions, e, total, ti, item.source, fps, perturbed_flags(item)))
                data_frames += t
                st = episode_stats(actions, e, total, ti, fps, samples[e], perturbed_flags(item))
                all_stats.append(st)
                row = {
                    "episode_index": e,
                    "tasks": [item.task],
                    "length": t,
                    "data/chunk_index": dc,
                    "data/file_index": df,
                    "dataset_from_index": total,
                    "dataset_to_index": total + t,
                    f"videos/{IMAGE_KEY}/chunk_index": vc,
                    f"videos/{IMAGE_KEY}/file_index": vf,
                    f"videos/{IMAGE_KEY}/from_timestamp": v_start / fps,
                    f"videos/{IMAGE_KEY}/to_timestamp": (v_start + t) / fps,
                    "meta/episodes/chunk_index": 0,
                    "meta/episodes/file_index": 0,
                    "source": item.source,
                }
                row.update({f"stats/action/{k}": v for k, v in st["action"].items()})
                row.update(episode_tags(item))
                rows.append(row)
                v_start += t
                total += t
                if progress is not None:
                    progress(e)
        flush_data()
        all_keys = sorted(set().union(*rows))
        for r in rows:  # every row holds every tag column (None where an episode lacks it)
            for k in all_keys:
                r.setdefault(k, None)
        ep_path = tmp / EPISODES_PATH.format(chunk_index=0, file_index=0)
        ep_path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(pa.Table.from_pylist(rows), ep_path)
        _write_tasks(tmp / TASKS_PATH, tasks)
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
            chunks_size=CHUNKS_SIZE,
            data_files_size_in_mb=100,
            video_files_size_in_mb=200,
        )
        (tmp / "meta" / "info.json").write_text(json.dumps(info, indent=4))
        write_stats(tmp, all_stats, items)
        verify_lerobot_v3(tmp)
    return out


def read_episodes_v3(root: str | Path) -> list[dict]:
    """The episode metadata rows of a v3.0 dataset, in episode order."""
    import pyarrow.parquet as pq

    rows = []
    for p in sorted(Path(root, "meta", "episodes").glob("chunk-*/file-*.parquet")):
        rows += pq.read_table(p).to_pylist()
    return sorted(rows, key=lambda r: r["episode_index"])


def verify_lerobot_v3(root: str | Path) -> dict:
    """Read a written v3.0 dataset back and check it against its own metadata. Returns info.json."""
    import pyarrow.parquet as pq

    root = Path(root)
    info = read_info(root, CODEBASE_VERSION)
    episodes = read_episodes_v3(root)
    if len(episodes) != info["total_episodes"] or [r["episode_index"] for r in episodes] != list(range(len(episodes))):
        raise ExportError(
            f"{root}: episode rows {len(episodes)} (indices not 0..N-1?), info says {info['total_episodes']}"
        )
    tasks = pq.read_table(root / TASKS_PATH).to_pylist()
    if len(tasks) != info["total_tasks"] or sorted(t["task_index"] for t in tasks) != list(range(len(tasks))):
        raise ExportError(f"{root}: {len(tasks)} tasks in {TASKS_PATH}, info says {info['total_tasks']}")
    task_of = {t["task_index"]: t["task"] for t in tasks}
    data: dict[tuple, object] = {}
    video_frames: dict[tuple, int] = {}
    expected_video: dict[tuple, float] = {}
    for ep in episodes:
        key = (ep["data/chunk_index"], ep["data/file_index"])
        if key not in data:
            data[key] = pq.read_table(root / info["data_path"].format(chunk_index=key[0], file_index=key[1]))
        table = data[key]
        idx = np.asarray(table.column("index"))
        sel = np.flatnonzero(np.asarray(table.column("episode_index")) == ep["episode_index"])
        t = ep["length"]
        if len(sel) != t or ep["dataset_to_index"] - ep["dataset_from_index"] != t:
            raise ExportError(
                f"{root}: episode {ep['episode_index']}: {len(sel)} rows, length {t}, "
                f"index range {ep['dataset_from_index']}..{ep['dataset_to_index']}"
            )
        if not np.array_equal(idx[sel], np.arange(ep["dataset_from_index"], ep["dataset_to_index"])):
            raise ExportError(f"{root}: episode {ep['episode_index']}: global index not contiguous at its range")
        if not np.array_equal(np.asarray(table.column("frame_index"))[sel], np.arange(t)):
            raise ExportError(f"{root}: episode {ep['episode_index']}: frame_index is not 0..T-1")
        actions = np.asarray(table.column("action").take(sel).to_pylist(), dtype=np.float32)
        spec.validate_actions(actions)
        tis = set(np.asarray(table.column("task_index"))[sel].tolist())
        if [task_of.get(i) for i in sorted(tis)] != list(ep["tasks"]):
            raise ExportError(f"{root}: episode {ep['episode_index']}: tasks {ep['tasks']} vs frames' task_index {tis}")
        vkey = (ep[f"videos/{IMAGE_KEY}/chunk_index"], ep[f"videos/{IMAGE_KEY}/file_index"])
        start = expected_video.get(vkey, 0.0)
        if (
            abs(ep[f"videos/{IMAGE_KEY}/from_timestamp"] - start) > 1e-6
            or abs(ep[f"videos/{IMAGE_KEY}/to_timestamp"] - start - t / info["fps"]) > 1e-6
        ):
            raise ExportError(
                f"{root}: episode {ep['episode_index']}: video window does not follow the previous episode's"
            )
        expected_video[vkey] = start + t / info["fps"]
        video_frames[vkey] = video_frames.get(vkey, 0) + t
    if sum(len(np.asarray(tb.column("index"))) for tb in data.values()) != info["total_frames"]:
        raise ExportError(f"{root}: data files hold another frame count than info's {info['total_frames']}")
    for (c, f), n_exp in video_frames.items():
        vpath = root / info["video_path"].format(video_key=IMAGE_KEY, chunk_index=c, file_index=f)
        n = video_frame_count(vpath)
        if n != n_exp:
            raise ExportError(f"{vpath}: {n} frames, its episodes need {n_exp}")
    check_norm_stats(root)
    return info
