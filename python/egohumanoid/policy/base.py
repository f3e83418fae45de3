"""The policy interface: ``infer(observation) -> (50, 18) chunk`` and ``reset()``.

Everything a policy may look at is in ``Observation``; the chunk is float32 in the unified action
space (egohumanoid.spec), one action per 1/20 s starting at the observation's time.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class Observation:
    """One observation, stamped with the camera's capture time."""

    timestamp_us: int  # capture time of the image [us] (sim or wall clock)
    seq: int  # camera frame number
    image: np.ndarray | None  # (H, W, 3) uint8 RGB, head camera
    depth: np.ndarray | None = None  # (H, W) float32 z-depth [m], when published
    q: np.ndarray | None = None  # (29,) body joints, SDK order [rad]
    hand_q: np.ndarray | None = None  # (14,) Dex3 joints [rad]
    base_pos: np.ndarray | None = None  # (3,) pelvis in the world [m]
    base_quat: np.ndarray | None = None  # (4,) w x y z
    ee_poses_base: np.ndarray | None = None  # (2, 4, 4) left, right palm frames in the base frame
    extras: dict = field(default_factory=dict)
    instruction: str | None = None  # the task instruction (language prompt); None: the policy's default


class PolicyUnavailable(RuntimeError):
    """The policy cannot answer this observation now (a remote server is slow, down, or refused it).
    The client publishes no chunk for it (the controller holds after its chunk timeout), counts it,
    and asks again on the next frame. Any other exception from ``infer`` is a bug and stops the client."""


@runtime_checkable
class Policy(Protocol):
    """A policy maps an observation to a chunk of CHUNK_LENGTH actions.

    Optional attribute ``uses_image`` (absent: True): False declares that ``infer`` never reads the
    observation's ``image`` or ``depth`` (the task oracles, the zero floor, scripted and replayed
    sequences). An in-process lock-step run (deploy/inproc.py) then renders no head camera for it and
    gives it ``image=None``: the run's commands, poses and stages are the same, its rendering is saved."""

    name: str

    def infer(self, observation: Observation) -> np.ndarray:
        """(CHUNK_LENGTH, ACTION_DIM) float32 actions starting at observation.timestamp_us."""
        ...

    def reset(self) -> None:
        """Forget any episode state (the next infer starts a new episode)."""
        ...


def uses_image(policy) -> bool:
    """Whether ``policy`` reads the observation's image (its ``uses_image`` attribute; absent: True)."""
    return bool(getattr(policy, "uses_image", True))
