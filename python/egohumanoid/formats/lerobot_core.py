"""What the two LeRobot writers share (``lerobot.py``: v2.1, one file per episode; ``lerobot_v3.py``:
v3.0, many episodes per file): the episode to export, its checks, the frame columns and features,
the statistics, the openpi norm stats, and the atomic staging folder.

Per frame: ``action`` (18 float32, names from egohumanoid.spec), ``timestamp`` (within its episode),
``frame_index``, ``episode_index``, ``index``, ``task_index`` and ``source`` ("robot" or "human"; a
string column, which LeRobot skips in its stats). The ego camera is ``observation.images.ego``,
224x224, lossless H.264 in RGB (formats/video.py ``LOSSLESS``; ``--codec`` picks a lossy one).

Norm stats, the rule for discrete dimensions: the locomotion bins and grippers take their
spec value range, not the data's: q01 / q99 = the smallest / largest allowed value, mean = the
midpoint, std = half the range. Both openpi normalisations then map them exactly onto [-1, 1]
(bins stay -1/0/+1, grippers 0/1 -> -1/+1), whatever the data holds, so none has a near-zero
spread (a dataset where nobody strafes would otherwise give vy std 0). Continuous dimensions use
the data, with floors: std >= MIN_STD and q99 - q01 >= MIN_QUANTILE_RANGE (widened about the
median).

Writing is atomic (``staged``): everything goes to a temporary sibling directory, is read back and
verified, and only then renamed into place; an existing dataset is replaced only with ``force``.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from egohumanoid import spec
from egohumanoid.formats.video import codec_info
from egohumanoid.policy_input import IMAGE_SIZE_PX

IMAGE_KEY = "observation.images.ego"
IMAGE_SIZE = IMAGE_SIZE_PX  # config/policy.yaml input.image_size_px (policy_input.py)
CHUNKS_SIZE = 1000
MIN_STD = 1e-4
MIN_QUANTILE_RANGE = 4e-4
_DISCRETE_RANGE = {
    **{d: (-1.0, 1.0) for d in range(spec.LOCOMOTION.start, spec.LOCOMOTION.stop)},
    **{d: (0.0, 1.0) for d in range(spec.GRIPPER.start, spec.GRIPPER.stop)},
}


class ExportError(ValueError):
    """The export cannot proceed or its result failed verification; the message says why."""


@dataclass
class ExportItem:
    """One episode to export: its actions, task, source and a frame provider (one frame per step)."""

    actions: np.ndarray  # (T, 18)
    task: str
    source: str  # "robot" or "human"
    frames: Callable[[], Iterable[np.ndarray]]  # yields T RGB uint8 frames (any size)
    name: str = ""
    tags: dict = field(default_factory=dict)  # per-episode tags (scene style, operator tier ...),
    # stored in the episode's metadata row
    perturbed: np.ndarray | None = None  # (T,) bool: the step executed an operator's mistake (the
    # ``perturbed`` column; training masks it); None: no step was


def episode_tags(item: ExportItem) -> dict:
    """The tags of an episode's metadata row (never overriding LeRobot's own keys)."""
    own = {"episode_index", "tasks", "length", "source"}
    bad = sorted(k for k in item.tags if k in own or not isinstance(k, str))
    if bad:
        raise ExportError(f"episode {item.name}: tag names {bad} clash with LeRobot's episode keys")
    return dict(item.tags)


def perturbed_flags(item: ExportItem) -> np.ndarray:
    """(T,) bool ``perturbed`` column of an item (all False when it has none)."""
    t = len(item.actions)
    if item.perturbed is None:
        return np.zeros(t, bool)
    p = np.asarray(item.perturbed)
    if p.shape != (t,):
        raise ExportError(f"episode {item.name}: perturbed has shape {p.shape}, expected ({t},)")
    return p.astype(bool)


def checked_actions(item: ExportItem, e: int) -> np.ndarray:
    """Episode ``e``'s validated actions; ExportError when its source or task cannot be exported."""
    actions = spec.validate_actions(item.actions)
    if item.source not in ("robot", "human"):
        raise ExportError(f"episode {item.name or e}: source must be robot or human, got '{item.source}'")
    if not item.task:
        raise ExportError(f"episode {item.name or e}: empty task string")
    return actions


def resize_frame(img: np.ndarray, size: int = IMAGE_SIZE, mode: str = "stretch") -> np.ndarray:
    """RGB uint8 -> (size, size, 3): 'stretch' (as the paper), 'pad' (letterbox) or 'crop' (centre)."""
    import cv2

    h, w = img.shape[:2]
    if (h, w) == (size, size):
        return np.ascontiguousarray(img)
    if mode == "stretch":
        return cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA)
    if mode == "crop":
        s = min(h, w)
        y, x = (h - s) // 2, (w - s) // 2
        return cv2.resize(img[y : y + s, x : x + s], (size, size), interpolation=cv2.INTER_AREA)
    if mode == "pad":
        scale = size / max(h, w)
        nh, nw = max(1, round(h * scale)), max(1, round(w * scale))
        small = cv2.resize(img, (nw, nh), interpolation=cv2.INTER_AREA)
        out = np.zeros((size, size, 3), dtype=np.uint8)
        y, x = (size - nh) // 2, (size - nw) // 2
        out[y : y + nh, x : x + nw] = small
        return out
    raise ValueError(f"resize mode must be stretch, pad or crop, got '{mode}'")


def sampled_frames(item: ExportItem, resize: str, samples: list[np.ndarray]) -> Iterator[np.ndarray]:
    """The episode's frames at IMAGE_SIZE; about 100 of them are also appended to ``samples`` (for
    the image stats)."""
    every = max(1, len(item.actions) // 100)
    for k, img in enumerate(item.frames()):
        f = resize_frame(np.asarray(img, dtype=np.uint8), IMAGE_SIZE, resize)
        if k % every == 0:
            samples.append(f)
        yield f


def _features(fps: float, codec: str, pix_fmt: str) -> dict:
    scalar = lambda dt: {"dtype": dt, "shape": [1], "names": None}  # noqa: E731
    return {
        IMAGE_KEY: {
            "dtype": "video",
            "shape": [IMAGE_SIZE, IMAGE_SIZE, 3],
            "names": ["height", "width", "channels"],
            "info": {
                "video.height": IMAGE_SIZE,
                "video.width": IMAGE_SIZE,
                "video.codec": codec,
                "video.pix_fmt": pix_fmt,
                "video.is_depth_map": False,
                "video.fps": float(fps),
                "video.channels": 3,
                "has_audio": False,
            },
        },
        "action": {"dtype": "float32", "shape": [spec.ACTION_DIM], "names": list(spec.ACTION_NAMES)},
        "timestamp": scalar("float32"),
        "frame_index": scalar("int64"),
        "episode_index": scalar("int64"),
        "index": scalar("int64"),
        "task_index": scalar("int64"),
        "source": scalar("string"),
        "perturbed": scalar("bool"),
    }


def _hf_features() -> dict:
    v = lambda dt: {"dtype": dt, "_type": "Value"}  # noqa: E731
    return {
        "action": {"feature": v("float32"), "length": spec.ACTION_DIM, "_type": "Sequence"},
        "timestamp": v("float32"),
        "frame_index": v("int64"),
        "episode_index": v("int64"),
        "index": v("int64"),
        "task_index": v("int64"),
        "source": v("string"),
        "perturbed": v("bool"),
    }


def info_json(
    version: str,
    robot_type: str,
    n_episodes: int,
    total_frames: int,
    n_tasks: int,
    fps: float,
    data_path: str,
    video_path: str,
    codec: str,
    **layout,
) -> dict:
    """meta/info.json; ``layout``: the version's own counts and sizes, placed after total_tasks."""
    codec_name, pix_fmt = codec_info(codec)
    return {
        "codebase_version": version,
        "robot_type": robot_type,
        "total_episodes": n_episodes,
        "total_frames": total_frames,
        "total_tasks": n_tasks,
        **layout,
        "fps": int(fps),
        "splits": {"train": f"0:{n_episodes}"},
        "data_path": data_path,
        "video_path": video_path,
        "features": _features(fps, codec_name, pix_fmt),
    }


def frames_table(
    actions: np.ndarray,
    ep: int,
    start: int,
    task_index: int,
    source: str,
    fps: float,
    perturbed: np.ndarray | None = None,
):
    """One episode's frame columns (a pyarrow table); ``start``: the global index of its first frame;
    ``perturbed``: (T,) bool (default all False)."""
    import pyarrow as pa

    t = len(actions)
    return pa.table(
        {
            # fixed_size_list<float>[18]: the Arrow type of datasets.Sequence(length=18), as LeRobot writes it
            "action": pa.FixedSizeListArray.from_arrays(pa.array(actions.astype(np.float32).ravel()), spec.ACTION_DIM),
            "timestamp": pa.array((np.arange(t) / fps).astype(np.float32)),
            "frame_index": pa.array(np.arange(t, dtype=np.int64)),
            "episode_index": pa.array(np.full(t, ep, dtype=np.int64)),
            "index": pa.array(np.arange(start, start + t, dtype=np.int64)),
            "task_index": pa.array(np.full(t, task_index, dtype=np.int64)),
            "source": pa.array([source] * t, type=pa.string()),
            "perturbed": pa.array(np.zeros(t, bool) if perturbed is None else np.asarray(perturbed, bool)),
        }
    )


def write_frames(path: Path, table) -> None:
    """A data parquet file, with the Hugging Face features in its schema metadata (as LeRobot writes it)."""
    import pyarrow.parquet as pq

    meta = {b"huggingface": json.dumps({"info": {"features": _hf_features()}}).encode()}
    pq.write_table(table.replace_schema_metadata(meta), path)


def _stats(x: np.ndarray) -> dict:
    x = np.asarray(x, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    return {
        "min": x.min(0).tolist(),
        "max": x.max(0).tolist(),
        "mean": x.mean(0).tolist(),
        "std": x.std(0).tolist(),
        "count": [int(len(x))],
    }


def _image_stats(samples: list[np.ndarray]) -> dict:
    a = np.stack(samples).astype(np.float64) / 255.0  # (K, H, W, 3)
    per = lambda f: [[[float(v)]] for v in f(a, axis=(0, 1, 2))]  # noqa: E731  (3, 1, 1)
    return {
        "min": per(np.min),
        "max": per(np.max),
        "mean": per(np.mean),
        "std": per(np.std),
        "count": [int(len(samples))],
    }


def episode_stats(
    actions: np.ndarray,
    ep: int,
    start: int,
    task_index: int,
    fps: float,
    samples: list[np.ndarray],
    perturbed: np.ndarray | None = None,
) -> dict:
    """LeRobot's per-episode stats of the numeric columns and the image (from ``samples``)."""
    t = len(actions)
    return {
        "perturbed": _stats(np.zeros(t) if perturbed is None else np.asarray(perturbed, float)),
        "action": _stats(actions),
        "timestamp": _stats(np.arange(t) / fps),
        "frame_index": _stats(np.arange(t)),
        "episode_index": _stats(np.full(t, ep)),
        "index": _stats(np.arange(start, start + t)),
        "task_index": _stats(np.full(t, task_index)),
        IMAGE_KEY: _image_stats(samples),
    }


def _aggregate(stats: list[dict]) -> dict:
    """LeRobot's aggregate_stats: weighted mean, pooled variance, global min/max."""
    out = {}
    for key in stats[0]:
        s = [e[key] for e in stats]
        cnt = np.array([e["count"][0] for e in s], dtype=np.float64)
        mean = np.array([e["mean"] for e in s], dtype=np.float64)
        var = np.array([e["std"] for e in s], dtype=np.float64) ** 2
        w = cnt.reshape((-1,) + (1,) * (mean.ndim - 1))
        tm = (mean * w).sum(0) / cnt.sum()
        tv = ((var + (mean - tm) ** 2) * w).sum(0) / cnt.sum()
        out[key] = {
            "min": np.min([e["min"] for e in s], axis=0).tolist(),
            "max": np.max([e["max"] for e in s], axis=0).tolist(),
            "mean": tm.tolist(),
            "std": np.sqrt(tv).tolist(),
            "count": [int(cnt.sum())],
        }
    return out


def norm_stats(actions: np.ndarray) -> dict:
    """openpi norm stats of (N, 18) actions with the discrete / floor rules of this module."""
    a = np.asarray(actions, dtype=np.float64)
    mean, std = a.mean(0), a.std(0)
    q01, q99 = np.quantile(a, 0.01, axis=0), np.quantile(a, 0.99, axis=0)
    med = np.median(a, axis=0)
    for d in range(spec.ACTION_DIM):
        if d in _DISCRETE_RANGE:
            lo, hi = _DISCRETE_RANGE[d]
            mean[d], std[d], q01[d], q99[d] = (lo + hi) / 2, (hi - lo) / 2, lo, hi
            continue
        std[d] = max(std[d], MIN_STD)
        if q99[d] - q01[d] < MIN_QUANTILE_RANGE:
            q01[d], q99[d] = med[d] - MIN_QUANTILE_RANGE / 2, med[d] + MIN_QUANTILE_RANGE / 2
    return {
        "norm_stats": {
            "actions": {"mean": mean.tolist(), "std": std.tolist(), "q01": q01.tolist(), "q99": q99.tolist()}
        }
    }


def write_stats(root: Path, per_episode: list[dict], items: list[ExportItem]) -> None:
    """meta/stats.json (the episodes' stats aggregated) and norm_stats.json (of every item's actions)."""
    (root / "meta" / "stats.json").write_text(json.dumps(_aggregate(per_episode), indent=1))
    all_actions = np.concatenate([spec.validate_actions(i.actions) for i in items])
    (root / "norm_stats.json").write_text(json.dumps(norm_stats(all_actions), indent=1))


def staging_dir(out: Path, items: list, force: bool) -> Path:
    """The checks every writer makes before it starts, and the fresh sibling folder it writes into
    (renamed onto ``out`` when complete: the export is atomic). Raises ExportError / FileExistsError."""
    if out.exists() and not force:
        raise FileExistsError(f"{out} exists; pass force=True (--force) to replace it")
    if not items:
        raise ExportError("nothing to export")
    tmp = out.parent / f".{out.name}.tmp-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    (tmp / "meta").mkdir(parents=True)
    return tmp


def publish_staging(tmp: Path, out: Path) -> None:
    """Put the complete staging folder in ``out``'s place (the old ``out``, if any, is removed after)."""
    if out.exists():
        old = out.parent / f".{out.name}.old-{os.getpid()}"
        out.rename(old)
        tmp.rename(out)
        shutil.rmtree(old)
    else:
        tmp.rename(out)


@contextmanager
def staged(out: Path, items: list, force: bool) -> Iterator[Path]:
    """The staging folder to write (and verify) the dataset in; published onto ``out`` when the block
    ends normally, removed when it raises."""
    tmp = staging_dir(out, items, force)
    try:
        yield tmp
        publish_staging(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def read_info(root: Path, version: str) -> dict:
    """meta/info.json of a written dataset; ExportError unless it is of ``version``."""
    info = json.loads((root / "meta" / "info.json").read_text())
    if info.get("codebase_version") != version:
        raise ExportError(f"{root}: codebase_version {info.get('codebase_version')}, expected {version}")
    return info


def video_frame_count(vpath: Path) -> int:
    """The frames a written video decodes to; ExportError unless they are IMAGE_SIZE square."""
    import av

    with av.open(str(vpath)) as c:
        s = c.streams.video[0]
        n = sum(1 for _ in c.decode(s))
        if (s.width, s.height) != (IMAGE_SIZE, IMAGE_SIZE):
            raise ExportError(f"{vpath}: {s.width}x{s.height}, expected {IMAGE_SIZE}x{IMAGE_SIZE}")
    return n


def check_norm_stats(root: Path) -> None:
    """norm_stats.json has 18 finite values per statistic and no near-zero spread."""
    ns = json.loads((root / "norm_stats.json").read_text())["norm_stats"]["actions"]
    for k in ("mean", "std", "q01", "q99"):
        if len(ns[k]) != spec.ACTION_DIM or not np.all(np.isfinite(ns[k])):
            raise ExportError(f"{root}: norm_stats {k} malformed")
    if min(ns["std"]) < MIN_STD or min(np.subtract(ns["q99"], ns["q01"])) < MIN_QUANTILE_RANGE * 0.999:
        raise ExportError(f"{root}: norm_stats has a near-zero spread")
