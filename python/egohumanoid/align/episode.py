"""The result of action alignment: one episode at 20 Hz in the unified action space."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from enum import IntFlag
from pathlib import Path

import numpy as np

from egohumanoid import spec


class Flag(IntFlag):
    """Per-step quality flags (bitmask in ``AlignedEpisode.flags``)."""

    LEFT_HAND_LOST = 1  # left hand tracking lost in this step (pose interpolated, gripper held)
    RIGHT_HAND_LOST = 2
    LEFT_HAND_HELD = 4  # the loss was longer than upper_body.max_interp_gap_s: pose held, not interpolated
    RIGHT_HAND_HELD = 8
    RECORDING_GAP = 16  # the raw stream had a gap longer than resample.max_gap_s
    NO_VIDEO_FRAME = 32  # no video frame within one step of this step's time
    FINAL_STEP = 64  # last step: its delta is zero (no next pose)
    PERTURBED = 128  # the robot executed an operator's mistake here (a DART perturbation, a coast past
    # the stop: demos/teleop.py MARKS_ENV): never a training sample, masked out of the loss


@dataclass
class AlignedEpisode:
    """One aligned episode; T steps at spec.RATE_HZ."""

    actions: np.ndarray  # (T, 18) float32, layout of egohumanoid.spec
    timestamps_s: np.ndarray  # (T,) step times [s] in the recording clock
    frame_index: np.ndarray  # (T,) int64 index into the episode's video, -1 without video
    wrist_poses: np.ndarray  # (T, 2, 4, 4) smoothed wrist poses in the base frame, left first
    flags: np.ndarray  # (T,) uint8 bitmask of Flag
    source: str = "human"  # "human" or "robot"
    velocities: np.ndarray | None = None  # (T, 3) continuous (vx [m/s], vy [m/s], yaw rate [rad/s]) before binning
    grasp_signal: np.ndarray | None = None  # (T, 2) the signal the grippers were thresholded from
    base_poses: np.ndarray | None = None  # (T, 4, 4) base frame in the (z-up) world
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        t = len(self.actions)
        spec.validate_actions(self.actions)
        for name, shape in (
            ("timestamps_s", (t,)),
            ("frame_index", (t,)),
            ("wrist_poses", (t, 2, 4, 4)),
            ("flags", (t,)),
        ):
            if getattr(self, name).shape != shape:
                raise ValueError(f"AlignedEpisode.{name} has shape {getattr(self, name).shape}, expected {shape}")
        if self.source not in ("human", "robot"):
            raise ValueError(f"source must be 'human' or 'robot', got '{self.source}'")

    def __len__(self) -> int:
        return len(self.actions)

    @property
    def flagged_share(self) -> float:
        """Share of steps with a quality flag (any except FINAL_STEP and PERTURBED, which say what the
        operator did, not how well it was recorded)."""
        ok = ~np.uint8(Flag.FINAL_STEP | Flag.PERTURBED)
        return float(np.mean((self.flags & ok) != 0)) if len(self) else 0.0

    def save(self, path: str | Path) -> Path:
        """Write an .npz (arrays) with the meta as JSON inside, atomically (a temporary file beside it,
        then renamed): a reader never sees half a file. ``.npz`` is appended when ``path`` lacks it."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        tmp = path.with_name(f".{path.stem}.tmp.npz")
        arrays = {k: getattr(self, k) for k in ("actions", "timestamps_s", "frame_index", "wrist_poses", "flags")}
        for k in ("velocities", "grasp_signal", "base_poses"):
            if getattr(self, k) is not None:
                arrays[k] = getattr(self, k)
        np.savez_compressed(tmp, source=np.array(self.source), meta=np.array(json.dumps(self.meta)), **arrays)
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> AlignedEpisode:
        with np.load(path, allow_pickle=False) as z:
            kw = {k: z[k] for k in z.files if k not in ("source", "meta")}
            return cls(source=str(z["source"]), meta=json.loads(str(z["meta"])), **kw)
