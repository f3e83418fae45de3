"""Training samples from LeRobot v2.1 datasets (what ``egohumanoid export lerobot`` writes).

- ``LeRobotSource(root, image_size)``: the dataset's actions, episodes, tasks and per-frame source
  ("robot" / "human"), and its frames **decoded once** into a memory-mapped uint8 cache at the
  training resolution (``<cache_dir>/<key>.u8``, key = hash of the dataset's metadata and the
  size; built under a file lock, so parallel training processes build it once). Training then
  reads frames by index and never decodes video.
- Action windows as openpi asks LeRobot for them: ``delta_timestamps = {"action": [k / fps for
  k in range(50)]}``: the window of frame i holds actions i .. i + 49 of its episode; past the
  episode's end the last action is repeated and ``action_is_pad`` is true (the loss skips those).
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import logging
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from egohumanoid import spec
from egohumanoid.learn import text
from egohumanoid.learn.idle import IdleFilter, sample_mask
from egohumanoid.learn.subset import EpisodeSubset, SubsetError, borrowed_actions, choose_episodes

log = logging.getLogger(__name__)

IMAGE_KEY = "observation.images.ego"


class DatasetError(ValueError):
    """A dataset cannot be used for training; the message says why and what to do."""


def delta_timestamps(chunk_length: int, fps: float) -> dict[str, list[float]]:
    """LeRobot's ``delta_timestamps`` for a chunk of actions starting at the frame."""
    return {"action": [k / fps for k in range(chunk_length)]}


def _read_jsonl(path: Path) -> list[dict]:
    if not path.exists():
        raise DatasetError(f"{path} missing: not a LeRobot v2.1 dataset (write one with `egohumanoid export lerobot`)")
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


class LeRobotSource:
    """One LeRobot v2.1 dataset, held in memory (actions) and a memory map (frames)."""

    def __init__(self, root: str | Path, image_size: int, cache_dir: str | Path | None = None):
        import pyarrow.parquet as pq

        self.root = Path(root).expanduser().resolve()
        info_path = self.root / "meta" / "info.json"
        if not info_path.exists():
            raise DatasetError(
                f"{self.root}: no meta/info.json; give a LeRobot v2.1 dataset folder "
                "(`egohumanoid export lerobot ... --out DIR`)"
            )
        self.info = json.loads(info_path.read_text())
        if self.info.get("codebase_version") != "v2.1":
            raise DatasetError(f"{self.root}: codebase_version {self.info.get('codebase_version')}, need v2.1")
        self.fps = float(self.info["fps"])
        if abs(self.fps - spec.RATE_HZ) > 1e-6:
            raise DatasetError(f"{self.root}: fps {self.fps}, the action space is {spec.RATE_HZ} Hz")
        self.episodes = sorted(_read_jsonl(self.root / "meta" / "episodes.jsonl"), key=lambda e: e["episode_index"])
        self.tasks = {t["task_index"]: t["task"] for t in _read_jsonl(self.root / "meta" / "tasks.jsonl")}
        acts, src, task, starts, lens, pert = [], [], [], [], [], []
        n = 0
        for ep in self.episodes:
            e = ep["episode_index"]
            chunk = e // self.info["chunks_size"]
            path = self.root / self.info["data_path"].format(episode_chunk=chunk, episode_index=e)
            cols = ["action", "task_index", "source"]
            has_pert = "perturbed" in pq.read_schema(path).names  # datasets before the column have none
            table = pq.read_table(path, columns=cols + (["perturbed"] if has_pert else []))
            a = np.asarray(table.column("action").to_pylist(), dtype=np.float32)
            spec.validate_actions(a)
            acts.append(a)
            pert.append(
                np.asarray(table.column("perturbed").to_pylist(), dtype=bool) if has_pert else np.zeros(len(a), bool)
            )
            src += table.column("source").to_pylist()
            task.append(np.asarray(table.column("task_index"), dtype=np.int64))
            starts.append(n)
            lens.append(len(a))
            n += len(a)
        if n == 0:
            raise DatasetError(f"{self.root}: no frames")
        self.actions = np.concatenate(acts)
        #: (N,) the step executed an operator's mistake (the ``perturbed`` column): never a sample, and
        #: masked out of every window that holds it, as padding is
        self.perturbed = np.concatenate(pert)
        self.source = np.asarray(src)
        bad = set(np.unique(self.source)) - {"robot", "human"}
        if bad:
            raise DatasetError(f"{self.root}: source column holds {sorted(bad)}; expected robot or human")
        self.task_index = np.concatenate(task)
        self.ep_start = np.asarray(starts, dtype=np.int64)
        self.ep_len = np.asarray(lens, dtype=np.int64)
        self.frame_ep = np.repeat(np.arange(len(lens)), lens)
        #: (E,) / (N,) the episodes and frames a subset chose (learn/subset.py; all until ``choose``)
        self.chosen_episodes = list(range(len(lens)))
        self.episode_chosen = np.ones(len(lens), dtype=bool)
        self.frame_chosen = np.ones(n, dtype=bool)
        self.image_size = int(image_size)
        self.frames = FrameCache(self, cache_dir).open()

    def __len__(self) -> int:
        return len(self.actions)

    def choose(self, subset: EpisodeSubset) -> None:
        """Train on ``subset``'s episodes only (the others stay in the frame cache, never samples); with
        ``actions_from="other"`` the chosen episodes swap actions (learn/subset.py)."""
        try:
            chosen = choose_episodes(self.episodes, subset, str(self.root))
            if subset.actions_from == "other":
                self.actions, self.perturbed = borrowed_actions(
                    self.actions, self.perturbed, self.ep_start, self.ep_len, chosen
                )
        except SubsetError as e:
            raise DatasetError(str(e)) from None
        self.chosen_episodes = chosen
        self.episode_chosen = np.zeros(len(self.episodes), dtype=bool)
        self.episode_chosen[chosen] = True
        self.frame_chosen = self.episode_chosen[self.frame_ep]

    def video_path(self, ep: dict) -> Path:
        e = ep["episode_index"]
        return self.root / self.info["video_path"].format(
            episode_chunk=e // self.info["chunks_size"], video_key=IMAGE_KEY, episode_index=e
        )

    def compress(self, keep: np.ndarray) -> None:
        """Windows from now on run over the frames ``keep`` (N,) marks only: a window skips the others, as
        if the demonstration had not spent those steps (learn/idle.py: the dropped idle frames, during
        which nothing moves). A frame not kept still has a window (from the next kept frame on)."""
        keep = np.asarray(keep, dtype=bool)
        if keep.shape != (len(self),):
            raise ValueError(f"compress: {keep.shape} flags for {len(self)} frames")
        self._timeline = []  # per episode: the global frame indices its windows step through
        self._pos = np.zeros(len(self), dtype=np.int64)  # frame -> position of the next kept frame
        for e in range(len(self.ep_len)):
            s, n = int(self.ep_start[e]), int(self.ep_len[e])
            k = keep[s : s + n].copy()
            k[-1] = True  # the episode's last frame stays: windows past it repeat it as padding
            idx = s + np.flatnonzero(k)
            self._timeline.append(idx)
            self._pos[s : s + n] = np.searchsorted(idx, np.arange(s, s + n))

    def window(self, i: int, chunk_length: int) -> tuple[np.ndarray, np.ndarray]:
        """Actions of frame i's window (chunk_length, 18) and its mask flags (True = not learned: padding
        past the episode's end, or a perturbed step)."""
        e = self.frame_ep[i]
        start, length = self.ep_start[e], self.ep_len[e]
        offs = np.round(np.asarray(delta_timestamps(chunk_length, self.fps)["action"]) * self.fps).astype(np.int64)
        tl = getattr(self, "_timeline", None)
        if tl is not None:
            idx = tl[e]
            f = self._pos[i] + offs
            if idx[self._pos[i]] != i:  # a frame left out: its window starts with its own action
                f = np.concatenate([[-1], f[:-1] + 0])
            pad = f >= len(idx)
            rows = np.where(f < 0, i, idx[np.minimum(f, len(idx) - 1)])
        else:
            f = i - start + offs
            pad = f >= length
            rows = start + np.minimum(f, length - 1)
        return self.actions[rows], pad | self.perturbed[rows]


class FrameCache:
    """(N, S, S, 3) uint8 frames of a dataset at training resolution, decoded once into a file."""

    def __init__(self, src: LeRobotSource, cache_dir: str | Path | None):
        self.src = src
        meta = (src.root / "meta" / "info.json").read_bytes() + (src.root / "meta" / "episodes.jsonl").read_bytes()
        key = hashlib.sha1(meta + f"|{src.image_size}".encode()).hexdigest()[:16]
        d = Path(cache_dir).expanduser() if cache_dir else src.root / ".egohumanoid_cache"
        d.mkdir(parents=True, exist_ok=True)
        self.path = d / f"frames_{src.image_size}_{key}.u8"
        self.done = self.path.with_suffix(".json")
        self.shape = (len(src), src.image_size, src.image_size, 3)
        self.decoded_now = False  # True when this process decoded the videos

    def open(self) -> np.memmap:
        with open(self.path.with_suffix(".lock"), "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)  # one process builds; the others wait, then map it
            if not self.done.exists():
                self._build()
        return np.memmap(self.path, dtype=np.uint8, mode="r", shape=self.shape)

    def _build(self) -> None:
        import av
        import cv2

        s = self.src.image_size
        tmp = self.path.with_name(self.path.name + f".tmp{os.getpid()}")
        mm = np.memmap(tmp, dtype=np.uint8, mode="w+", shape=self.shape)
        log.info("decoding %d frames of %s into %s", len(self.src), self.src.root, self.path)
        for k, ep in enumerate(self.src.episodes):
            start, length = int(self.src.ep_start[k]), int(self.src.ep_len[k])
            n = 0
            with av.open(str(self.src.video_path(ep))) as c:
                for fr in c.decode(c.streams.video[0]):
                    if n >= length:
                        break
                    img = fr.to_ndarray(format="rgb24")
                    if img.shape[:2] != (s, s):
                        img = cv2.resize(img, (s, s), interpolation=cv2.INTER_AREA)
                    mm[start + n] = img
                    n += 1
            if n != length:
                raise DatasetError(f"{self.src.video_path(ep)}: {n} frames for {length} actions")
        mm.flush()
        del mm
        os.replace(tmp, self.path)
        self.done.write_text(json.dumps({"dataset": str(self.src.root), "frames": len(self.src), "size": s}))
        self.decoded_now = True


@dataclass
class Pool:
    """All samples of one source ("robot" or "human") across the datasets: (dataset, frame) pairs."""

    name: str
    dataset: np.ndarray  # (M,) index into TrainingData.sources
    frame: np.ndarray  # (M,) frame index in that dataset

    def __len__(self) -> int:
        return len(self.frame)


class TrainingData:
    """The datasets of a run, split into a robot and a human pool, and batch assembly.

    With ``idle`` (learn.idle), the frames where a demonstration waits are not samples;
    ``idle_dropped`` counts them per pool. With ``idle_compress`` they also leave the action windows
    (``LeRobotSource.compress``: a window skips the wait), else their actions still fill the windows
    of the frames before them.
    """

    def __init__(
        self,
        roots: list[str | Path],
        image_size: int,
        chunk_length: int,
        text_buckets: int,
        text_max_tokens: int,
        cache_dir: str | Path | None = None,
        idle: IdleFilter | None = None,
        idle_compress: bool = False,
        subsets: list[EpisodeSubset] | tuple = (),
    ):
        if not roots:
            raise DatasetError("no datasets given: set datasets=[DIR, ...] (LeRobot v2.1 folders)")
        if subsets and len(subsets) != len(roots):
            raise DatasetError(
                f"subsets: {len(subsets)} given for {len(roots)} datasets; give one per dataset ({{}}: all of it)"
            )
        self.sources = [LeRobotSource(r, image_size, cache_dir) for r in roots]
        for s, sub in zip(self.sources, subsets):
            s.choose(sub)
        self.chunk_length = chunk_length
        self.tb, self.tm = text_buckets, text_max_tokens
        self.pools = {}
        self.idle_dropped = {}
        self.perturbed_dropped: dict[str, int] = {}
        masks = [sample_mask(s.actions, s.ep_start, s.ep_len, idle) if idle is not None else None for s in self.sources]
        if idle_compress and idle is not None:
            for s, m in zip(self.sources, masks):
                s.compress(m)
        for name in ("robot", "human"):
            ds, fr, dropped = [], [], 0
            for k, s in enumerate(self.sources):
                mine = (s.source == name) & s.frame_chosen
                idle_ok = mine & (masks[k] if masks[k] is not None else True)
                ok = idle_ok & ~s.perturbed
                self.perturbed_dropped[name] = self.perturbed_dropped.get(name, 0) + int((idle_ok & s.perturbed).sum())
                dropped += int(mine.sum() - idle_ok.sum())
                fr.append(np.flatnonzero(ok))
                ds.append(np.full(len(fr[-1]), k))
            self.pools[name] = Pool(name, np.concatenate(ds).astype(np.int64), np.concatenate(fr).astype(np.int64))
            self.idle_dropped[name] = dropped
            if dropped and not len(self.pools[name]):
                raise DatasetError(
                    f"every {name} frame of {[str(s.root) for s in self.sources]} is idle (nothing "
                    f"moves: {idle}); check the recordings, or set idle_filter=false"
                )
        if any(self.idle_dropped.values()):
            log.info(
                "idle frames left out of the samples: %s (kept: robot %d, human %d)",
                self.idle_dropped,
                len(self.pools["robot"]),
                len(self.pools["human"]),
            )
        self.tasks = sorted({t for s in self.sources for t in s.tasks.values()})

    def training_starts(self) -> list[list]:
        """[task, style, trial seed] of every chosen episode of the datasets that carries them (the export's
        episode tags ``task_name``, ``scene_style``, ``trial_seed``), sorted; an episode without them
        is [task string, None, None]."""
        rows = set()
        for s in self.sources:
            for ep in (s.episodes[k] for k in s.chosen_episodes):
                task = ep.get("task_name") or (ep.get("tasks") or [""])[0]
                seed = ep.get("trial_seed")
                rows.add((task, ep.get("scene_style"), None if seed is None else int(seed)))
        return [list(r) for r in sorted(rows, key=lambda r: (r[0], str(r[1]), -1 if r[2] is None else r[2]))]

    def all_actions(self) -> np.ndarray:
        """The chosen episodes' actions (the norm statistics' input)."""
        return np.concatenate([s.actions[s.frame_chosen] for s in self.sources])

    def episodes_chosen(self) -> list[dict]:
        """Per dataset: its path, episodes and the chosen ones (the run's summary)."""
        return [
            {"dataset": str(s.root), "episodes": len(s.episodes), "chosen": len(s.chosen_episodes)}
            for s in self.sources
        ]

    def tokens(self, task: str) -> np.ndarray:
        return text.encode(task, self.tb, self.tm)

    def batch(self, picks: list[tuple[str, np.ndarray]]) -> dict[str, np.ndarray]:
        """Stack the samples ``[(pool name, indices into the pool), ...]`` in that order."""
        imgs, toks, acts, pads = [], [], [], []
        for name, idx in picks:
            pool = self.pools[name]
            for j in idx:
                s = self.sources[pool.dataset[j]]
                i = int(pool.frame[j])
                imgs.append(np.asarray(s.frames[i]))
                toks.append(self.tokens(s.tasks[int(s.task_index[i])]))
                a, pad = s.window(i, self.chunk_length)
                acts.append(a)
                pads.append(pad)
        return {
            "images": np.stack(imgs),
            "tokens": np.stack(toks),
            "actions": np.stack(acts),
            "action_is_pad": np.stack(pads),
        }
