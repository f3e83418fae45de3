"""Which frames of a demonstration are training samples: waiting frames are left out.

A demonstration waits: the operator's reaction time before the first move, the pause after a walk
stops before the arms start, a mid-walk stop. While it waits nothing moves, so the head-camera
image does not change, yet the labels do: "keep still" for the first waiting frames, "go" for the
last one. The policy sees one image and no proprioception, no clock and no memory, so it cannot
tell how long it has waited; trained on those frames it learns "keep still" for that image (most
of them say so), and in closed loop, where keeping still keeps the image, it never starts. openpi's
DROID recipe leaves idle stretches out of training for the same reason ("the policy will not get
stuck outputting stationary actions").

An **idle action** moves nothing: every locomotion bin 0, the grippers as in the episode's
previous frame, every continuous dim (wrist deltas, delta height) within ``eps`` [m or rad per
step]. Frames are dropped by runs of consecutive idle actions:

- a run at the episode's start is dropped whole (the robot rests there from its first frame);
- any other run keeps its first ``keep_frames`` frames and drops the rest: after a stop the base
  still coasts to rest for a few frames (its image changes), and those frames are what teaches
  the policy to stop where the demonstration stopped.

The windows of the kept frames still hold the idle actions that follow them (what the demonstration
did next); only the samples start elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from egohumanoid import spec


@dataclass(frozen=True)
class IdleFilter:
    eps: float = 1e-4  # continuous dims within this are "not moving" [m or rad per 50 ms step]
    keep_frames: int = 6  # frames kept at the start of an idle run that follows motion (0.3 s at 20 Hz)


def idle_actions(actions: np.ndarray, eps: float) -> np.ndarray:
    """(N,) True where the action of one episode's frame moves nothing (see the module docstring)."""
    a = np.asarray(actions)
    cont = [d for d in range(spec.ACTION_DIM) if d not in spec.DISCRETE_DIMS]
    still = np.abs(a[:, cont]).max(axis=1) <= eps
    no_loco = np.all(a[:, spec.LOCOMOTION] == 0, axis=1)
    grip = a[:, spec.GRIPPER]
    same_grip = np.ones(len(a), dtype=bool)
    same_grip[1:] = np.all(grip[1:] == grip[:-1], axis=1)
    return still & no_loco & same_grip


def sample_mask(actions: np.ndarray, ep_start: np.ndarray, ep_len: np.ndarray, filt: IdleFilter) -> np.ndarray:
    """(N,) True for the frames that are training samples, over all episodes of a dataset."""
    if filt.keep_frames < 0 or filt.eps < 0:
        raise ValueError(f"idle filter {filt}: keep_frames and eps must be >= 0")
    keep = np.ones(len(actions), dtype=bool)
    for s, n in zip(np.asarray(ep_start, dtype=np.int64), np.asarray(ep_len, dtype=np.int64)):
        idle = idle_actions(actions[s : s + n], filt.eps)
        i = 0
        while i < n:
            if not idle[i]:
                i += 1
                continue
            j = i
            while j < n and idle[j]:
                j += 1
            first = i if i == 0 else i + filt.keep_frames  # a run at the start: all of it
            keep[s + first : s + j] = False
            i = j
    return keep
