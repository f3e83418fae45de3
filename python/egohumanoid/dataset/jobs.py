"""The per-episode jobs of ``egohumanoid dataset build`` and what each one returns.

A job is one episode: generated in a task scene, scored by the stage detectors, aligned to the
18-D action space, written under its ``out_dir``. The build runs jobs in parallel (executors.py),
so jobs and outcomes are frozen, picklable dataclasses of plain values and paths.

- ``HumanJob`` -> ``dataset/human.py`` ``build_human_episode(job) -> EpisodeOutcome``
- ``RobotJob`` -> ``dataset/robot.py`` ``build_robot_episode(job) -> EpisodeOutcome``

``EpisodeOutcome.aligned_path`` is an aligned-episode ``.npz`` (align/episode.py
``AlignedEpisode.save``), the file the exporter reads. ``video_path`` holds the frames the exporter
writes: one frame per aligned step, or one per source-video frame (then indexed by the episode's
``frame_index``; ``video_index`` says which, or None: told by the frame count); for a human episode
the view-aligned video, for a kept robot episode its run's camera video (``run/lcm.log.camera.mp4``,
every camera frame of the run, indexed; episodes made before runs were compacted: ``ego.mp4``, one
frame per step). ``ok`` False: the episode failed its
stage detectors (or could not be made) and is kept out of the dataset; ``reason`` says why.
"""

from __future__ import annotations

import json
import resource
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

KINDS = ("robot", "human")
TIERS = ("proficient", "mixed")
#: How a robot episode's run is made: ``lcm`` the multi-process stack (``egohumanoid run --lockstep``: the
#: deployment path), ``inproc`` the same sim node, C++ controller and policy in one process
#: (deploy/inproc.py). Both give the same episode (tests/integration/test_inproc_equivalence.py).
ROBOT_PATHS = ("lcm", "inproc")
#: How a generated human episode's head camera is recorded (dataset/human.py ``RECORDINGS``): ``steps``
#: (default: only the aligned steps' frames, 320x180) or ``full`` (every 30 fps frame at 640x360).
HUMAN_RECORDINGS = ("steps", "full")
OUTCOME_FILE = "outcome.json"
#: ``EpisodeOutcome.video_index``: the video has one frame per aligned step ...
VIDEO_STEPS = "steps"
#: ... or is a source video, the step k's frame at ``frame_index[k]``.
VIDEO_FRAME_INDEX = "frame_index"


@dataclass(frozen=True)
class HumanJob:
    task: str
    style: str  # a non-held-out scene style of the task (lab or generalized)
    trial_seed: int
    out_dir: Path
    depth: str = "sim"  # view alignment depth: sim (the simulator's), file or moge
    recording: str = "steps"  # how its head camera is recorded (dataset/human.py RECORDINGS): steps | full


@dataclass(frozen=True)
class RobotJob:
    task: str
    trial_seed: int
    tier: str  # operator tier: proficient | mixed
    out_dir: Path
    path: str = "lcm"  # how the run is made (ROBOT_PATHS): lcm | inproc
    referee: bool = True  # re-simulate the run to check its score (False: the run's own monitor scores it)
    compact: bool = True  # store the run compact (dataset/robot_store.py compact_episode); False: raw log + ego.mp4


@dataclass(frozen=True)
class EpisodeOutcome:
    kind: str  # robot | human
    task: str
    style: str
    trial_seed: int
    ok: bool
    reason: str | None = None
    stages: dict = field(default_factory=dict)  # stage name -> succeeded
    aligned_path: Path | None = None
    video_path: Path | None = None
    frames: int = 0  # aligned steps at 20 Hz
    seconds_per_stage: dict = field(default_factory=dict)  # pipeline stage (generate, score, align ...) -> wall s
    tier: str | None = None
    #: how ``video_path``'s frames map to the steps: VIDEO_STEPS, VIDEO_FRAME_INDEX, or None (older
    #: outcomes: one per step when the counts agree, else by ``frame_index``)
    video_index: str | None = None

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"EpisodeOutcome.kind must be one of {KINDS}, got {self.kind!r}")
        if self.video_index not in (None, VIDEO_STEPS, VIDEO_FRAME_INDEX):
            raise ValueError(f"EpisodeOutcome.video_index must be None, {VIDEO_STEPS!r} or {VIDEO_FRAME_INDEX!r}")

    def to_json(self) -> dict:
        d = asdict(self)
        for k in ("aligned_path", "video_path"):
            d[k] = None if d[k] is None else str(d[k])
        return d

    @classmethod
    def from_json(cls, d: dict) -> EpisodeOutcome:
        names = {f.name for f in fields(cls)}
        kw = {k: v for k, v in d.items() if k in names}
        for k in ("aligned_path", "video_path"):
            kw[k] = None if kw.get(k) is None else Path(kw[k])
        return cls(**kw)

    def save(self, out_dir: Path) -> Path:
        """Write ``out_dir/outcome.json`` atomically (the marker that the episode is finished)."""
        path = Path(out_dir) / OUTCOME_FILE
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(self.to_json(), indent=1))
        tmp.replace(path)
        return path


def load_outcome(out_dir: Path) -> EpisodeOutcome | None:
    """The finished episode's outcome in ``out_dir``, or None when it has not finished."""
    path = Path(out_dir) / OUTCOME_FILE
    if not path.exists():
        return None
    try:
        return EpisodeOutcome.from_json(json.loads(path.read_text()))
    except (ValueError, TypeError, KeyError):
        return None  # a torn or foreign file: the episode is redone


def step_frames(outcome: EpisodeOutcome, ep, n_video: int):
    """The frame of each of ``ep``'s steps in the outcome's video of ``n_video`` frames (an int array):
    one per step, or the episode's ``frame_index`` (``outcome.video_index``; older outcomes: one per step
    when the counts agree)."""
    import numpy as np

    steps = outcome.video_index == VIDEO_STEPS or (outcome.video_index is None and n_video == len(ep))
    if steps and n_video == len(ep):
        return np.arange(len(ep))
    if not steps and len(ep) and ep.frame_index.min() >= 0 and n_video > int(ep.frame_index.max()):
        return np.asarray(ep.frame_index)
    raise ValueError(f"{outcome.video_path}: {n_video} frames match neither the {len(ep)} steps nor the frame index")


def cpu_s() -> float:
    """CPU seconds of this process and its waited-for children (the run's processes)."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


class Stages:
    """Wall and CPU seconds per pipeline stage: ``secs[name]`` wall, ``secs[name + '_cpu']`` CPU."""

    def __init__(self):
        self.secs: dict[str, float] = {}
        self._t, self._c = time.monotonic(), cpu_s()

    def done(self, name: str) -> None:
        t, c = time.monotonic(), cpu_s()
        self.secs[name], self.secs[f"{name}_cpu"] = t - self._t, c - self._c
        self._t, self._c = t, c
