"""A robot episode's labels beyond the aligner's (dataset/robot.py step 3): the cut after the last stage
(``trim``), the operator's mistakes flagged (``mark_perturbed``, from demos/teleop.py's marks file),
and the re-alignment of an episode made by an older labels version from its run's log
(``refresh_labels``; nothing re-simulated).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from egohumanoid import spec
from egohumanoid.dataset.jobs import VIDEO_FRAME_INDEX, EpisodeOutcome
from egohumanoid.dataset.robot_store import RUN_LOG, run_log_files, write_step_video
from egohumanoid.formats.robot_lcm import read_robot_log


def trim(ep, t_end_s: float):
    """The aligned episode up to ``t_end_s`` (recording clock) inclusive."""
    from egohumanoid.align.episode import AlignedEpisode, Flag

    n = max(2, int(np.searchsorted(ep.timestamps_s, t_end_s, side="right")))
    if n >= len(ep):
        return ep
    kw = {k: getattr(ep, k)[:n] for k in ("actions", "timestamps_s", "frame_index", "wrist_poses", "flags")}
    for k in ("velocities", "grasp_signal", "base_poses"):
        v = getattr(ep, k)
        kw[k] = None if v is None else v[:n]
    kw["flags"] = kw["flags"].copy()
    kw["flags"][-1] |= np.uint8(Flag.FINAL_STEP)
    return AlignedEpisode(source=ep.source, meta=dict(ep.meta), **kw)


MARKS_FILE = "teleop_marks.jsonl"


def executed_lag_s() -> float:
    """How long after a command is sent the controller executes it: a new chunk's discrete dims take
    over at the blend's midpoint (blender.hpp ``switch_to_new``: overlap step ceil((m - 1) / 2), m =
    chunk.max_overlap), one step period each."""
    from egohumanoid.native.controller_config import load_controller_config

    m = load_controller_config().chunk.max_overlap
    return math.ceil((m - 1) / 2) * spec.STEP_PERIOD_S if m >= 2 else 0.0


def mark_perturbed(ep, marks_path: Path) -> int:
    """Set ``Flag.PERTURBED`` on the steps whose executed commands came from the operator's mistakes
    (``marks_path``: demos/teleop.py ``MARKS_ENV``'s file, observation times): [t0, t1] shifted by
    ``executed_lag_s``. Returns how many steps it marked (0 without a file)."""
    from egohumanoid.align.episode import Flag

    if not Path(marks_path).exists():
        return 0
    lag = executed_lag_s()
    t = np.asarray(ep.timestamps_s, float)
    hit = np.zeros(len(t), bool)
    for line in Path(marks_path).read_text().splitlines():
        if line.strip():
            m = json.loads(line)
            hit |= (t >= m["t0_us"] * 1e-6 + lag) & (t <= m["t1_us"] * 1e-6 + lag)
    ep.flags[hit] |= np.uint8(Flag.PERTURBED)
    return int(hit.sum())


#: Version of a robot episode's labels (aligned.npz meta ``labels_version``). A kept episode aligned
#: by an older version is re-aligned from its run's LCM log when a build reuses it (nothing is
#: re-simulated). 2: the locomotion bins the controller executed (align.yaml ``robot.loco_source``);
#: 3: delta height a forward difference (step k -> k + 1), as the wrist deltas (was one step late), and
#: the operator's mistakes flagged (``Flag.PERTURBED``, ``mark_perturbed``).
ROBOT_LABELS_VERSION = 3
#: What a robot episode's aligned meta carries beside the aligner's own keys.
_EPISODE_META = (
    "task",
    "style",
    "tier",
    "trial_seed",
    "scene",
    "stages",
    "referee_max_error_m",
    "stage_times_s",
    "instruction",
)


def refresh_labels(outcome: EpisodeOutcome) -> bool:
    """Re-derive ``outcome``'s aligned actions from its run's log by today's aligner when they were made
    by an older labels version (same steps and trim point; the step video is rewritten only if the
    frames changed). True when it did; failed episodes and current ones are left as they are."""
    from egohumanoid.align.actions import align_robot_episode
    from egohumanoid.align.episode import AlignedEpisode

    if outcome.kind != "robot" or not outcome.ok or outcome.aligned_path is None:
        return False
    path = Path(outcome.aligned_path)
    old = AlignedEpisode.load(path)
    if old.meta.get("labels_version") == ROBOT_LABELS_VERSION:
        return False
    run_dir = path.parent / "run"
    if not any(p.exists() for p in run_log_files(run_dir)[:2]):
        raise FileNotFoundError(
            f"{path} has labels version {old.meta.get('labels_version', 1)} (today's: "
            f"{ROBOT_LABELS_VERSION}) and its log {run_dir / RUN_LOG} is gone: delete the episode "
            "directory to record it again"
        )
    ep = trim(align_robot_episode(run_dir), float(old.timestamps_s[-1]) + 1e-6)
    if len(ep) != len(old):
        raise ValueError(f"{path}: re-aligned to {len(ep)} steps, was {len(old)}")
    ep.meta["perturbed_steps"] = mark_perturbed(ep, path.parent / MARKS_FILE)
    ep.meta.update({k: old.meta[k] for k in _EPISODE_META if k in old.meta})
    ep.meta["labels_version"] = ROBOT_LABELS_VERSION
    ep.save(path)
    steps = outcome.video_index != VIDEO_FRAME_INDEX  # a video indexed by frame_index needs nothing new
    if steps and not np.array_equal(ep.frame_index, old.frame_index) and outcome.video_path is not None:
        write_step_video(read_robot_log(run_dir), ep, Path(outcome.video_path))
    return True
