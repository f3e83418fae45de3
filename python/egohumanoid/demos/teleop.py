"""A simulated VR teleoperator: the task oracle's plan, executed the way a person on a teleop rig
executes it (reaction delays, overshoot and correction, pauses, stop-pose variance, slower fine
motions), in two operator tiers (config/teleop.yaml: proficient / mixed, as robomimic's PH / MH).

``TeleopPolicy(oracle, tier, seed)`` wraps any oracle built from ``Walk`` / ``ScriptStep`` steps
(tasks/oracle_steps.py; every entry of tasks.oracle ``ORACLES``): each ``Walk`` becomes a
``TeleopWalk`` (goal offset, reaction before moving, coasting past the stop once, mid-walk pauses,
DART perturbations; still closed loop, so the operator corrects; the coast and the perturbations are
mistakes, written to ``MARKS_ENV``'s file so the dataset can mask them), each ``ScriptStep`` gets its actions perturbed by
``perturb_script`` (demos/teleop_script.py, with the tiers) when it is built. Steps of other kinds run
unchanged. The same (oracle, tier,
seed) gives the same commands for the same observations, so a lock-step run is reproducible.

The noise is in the executed commands only; the dataset's labels are what the robot then did
(``egohumanoid align actions`` on the run's LCM log).

Use: ``EGOHUMANOID_TASK_SCENE=PATH EGOHUMANOID_TELEOP=mixed:7 egohumanoid run --scene file:PATH
--lockstep --record DIR --policy python:egohumanoid.demos.teleop:from_env``.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from egohumanoid import spec
from egohumanoid.demos.teleop_script import (
    TeleopConfig,
    Tier,
    draw,
    get_tier,
    load_teleop_config,
    perturb_script,
    still,
)
from egohumanoid.policy.base import Observation
from egohumanoid.tasks.oracle_steps import SCENE_ENV, ScriptStep, TaskOracle, Walk

TELEOP_ENV = "EGOHUMANOID_TELEOP"
#: A file the operator appends its mistakes to (JSON lines ``{"t0_us", "t1_us", "kind"}``, observation
#: times): the walk's coast past its stop and the DART perturbations. The dataset marks the steps they
#: drove as perturbed (dataset/robot.py), and training never learns them (learn/data.py).
MARKS_ENV = "EGOHUMANOID_TELEOP_MARKS"
#: DART perturbations (Laskey et al. 2017) mid-walk: a wrong lateral or yaw bin, a forward bin held on,
#: or an early stop, for ``dart_s``; then the closed loop corrects, and that correction is what the
#: policy learns (the mistake itself is masked out of the loss).
PERTURBATION_KINDS = ("lateral", "yaw", "forward", "stop")


def _teleop_class(teleop: type, walk: type) -> type:
    """``Teleop<Walk subclass>``: the operator's overrides first, then the step's own (one per class)."""
    key = (teleop, walk)
    if key not in _TELEOP_CLASSES:
        _TELEOP_CLASSES[key] = type(f"Teleop{walk.__name__}", (teleop, walk), {"__module__": __name__})
    return _TELEOP_CLASSES[key]


_TELEOP_CLASSES: dict = {}


#: Frames the operator must have stood still before a new start gets a reaction delay: the on/off
#: nudges of a walk correcting near its goal (the step's stop-early lead alternates them) are one
#: continuous correction, not new starts (a reaction before each 50 ms nudge left the base creeping
#: for the whole time limit).
RESTART_STILL_FRAMES = 6
#: The stop-pose offset is at most this fraction of the walk's tolerance, per axis (yaw too): the
#: operator's stops vary, ending within 1.5x the band the oracle's step tolerates (its arms correct
#: that much; offsets of up to 1.2x the tolerance, yaw unbounded, on top of it put the cart askew and
#: the toy beside the basket). The walk keeps its own tolerance: a tighter one made it hunt sideways
#: until the time limit.
STOP_WITHIN_TOL = 0.5


class TeleopWalk(Walk):
    """A ``Walk`` driven by an operator: the goal offset by the stop-pose variance, a reaction delay
    before each start (after standing still ``RESTART_STILL_FRAMES``, or after the coast past the
    stop), coasting past the first stop (then the closed loop corrects), random pauses."""

    @classmethod
    def wrap(cls, w: Walk, tier: Tier, rng: np.random.Generator) -> TeleopWalk:
        """``w`` driven by an operator. A subclass of ``Walk`` (e.g. one that plans its goal on its first
        frame) keeps its own behaviour: the operator is mixed in above it (``Teleop<Class>``)."""
        kind = cls if type(w) is Walk else _teleop_class(cls, type(w))
        tw = kind.__new__(kind)
        tw.__dict__.update(w.__dict__)
        tw.tier, tw.rng = tier, rng
        # the stop-pose variance: an offset of whatever goal the step has, forward and sideways of the
        # goal's heading, within STOP_WITHIN_TOL of the tolerance
        tol = np.asarray(w.tol, float)
        tw.offset_fs = np.clip(
            rng.normal(0.0, 1.0, 2) * tier.stop_sigma_frac * tol, -STOP_WITHIN_TOL * tol, STOP_WITHIN_TOL * tol
        )
        tw.offset_yaw = float(
            np.clip(
                rng.normal(0.0, tier.stop_sigma_frac * w.tol_yaw),
                -STOP_WITHIN_TOL * w.tol_yaw,
                STOP_WITHIN_TOL * w.tol_yaw,
            )
        )
        tw.offset_xy = np.zeros(2)  # the last goal's offset in the world [m]
        tw._hold_until = tw._coast_until = None
        tw._armed, tw._coasted, tw._last = False, False, np.zeros(3, np.float32)
        tw._t_prev, tw._still = None, 0
        tw._dart = None  # (until [s], bins) of a perturbation under way
        tw.marks = None  # the policy's list of mistakes (TeleopPolicy._wrap sets it)
        return tw

    def _mark(self, t0_s: float, t1_s: float, kind: str) -> None:
        if self.marks is not None:
            self.marks.append({"t0_us": int(round(t0_s * 1e6)), "t1_us": int(round(t1_s * 1e6)), "kind": kind})

    def _perturbation(self, obs: Observation, bins: np.ndarray) -> tuple[str, np.ndarray]:
        """A DART mistake (its kind and bins), drawn for this walking frame (``bins``: the correct ones)."""
        kinds = list(PERTURBATION_KINDS)
        goal_xy, _ = self.goal(obs)
        if np.linalg.norm(np.asarray(goal_xy) - np.asarray(obs.base_pos)[:2]) < self.tier.dart_forward_min_m:
            kinds.remove("forward")  # held on near the goal it walks into the furniture
        kind = kinds[int(self.rng.integers(len(kinds)))]
        b = np.array(bins, np.float32)
        if kind == "lateral":
            b[1] = float(self.rng.choice([v for v in (-1.0, 1.0) if v != b[1]]))
        elif kind == "yaw":
            b[2] = float(self.rng.choice([v for v in (-1.0, 1.0) if v != b[2]]))
        elif kind == "forward":
            b[:] = (1.0, 0.0, 0.0)
        else:
            b[:] = 0.0
        return kind, b

    def goal(self, obs: Observation) -> tuple[np.ndarray, float]:
        xy, yaw = super().goal(obs)
        c, s = math.cos(yaw), math.sin(yaw)
        f, side = self.offset_fs
        self.offset_xy = np.array([c * f - s * side, s * f + c * side])
        return np.asarray(xy, float) + self.offset_xy, float(yaw) + self.offset_yaw

    def _row(self, bins) -> np.ndarray:
        row = np.zeros(spec.ACTION_DIM, np.float32)
        row[spec.GRIPPER] = self.grip
        row[spec.LOCOMOTION] = bins
        return row

    def row(self, obs: Observation) -> np.ndarray | None:
        r = self._operate(obs)
        if r is not None:
            self._still = 0 if np.any(r[spec.LOCOMOTION]) else self._still + 1
        return r

    def _operate(self, obs: Observation) -> np.ndarray | None:
        t = float(obs.timestamp_us) * 1e-6
        dt = 0.0 if self._t_prev is None else t - self._t_prev
        self._t_prev = t
        if self._hold_until is None and not self._armed and not any(self._last) and self.frames == 0:
            self._hold_until, self._armed = t + draw(self.rng, self.tier.reaction_s), True  # reacting to the cue
        if self._hold_until is not None and t < self._hold_until:
            return self._row((0, 0, 0))
        self._hold_until = None
        if self._coast_until is not None and t < self._coast_until:
            self.settle = 0
            return self._row(self._last)
        if self._dart is not None:
            until, bins_p = self._dart
            if t < until:
                self.settle = 0
                return self._row(bins_p)
            self._dart = None  # over: the closed loop corrects from wherever it got to
        if self._coast_until is not None:  # the coast is over: whatever comes next starts after a reaction
            self._coast_until, self._last = None, np.zeros(3, np.float32)
            self._still = RESTART_STILL_FRAMES
        r = super().row(obs)
        if r is None:
            return None
        bins = r[spec.LOCOMOTION].copy()
        if any(bins) and self._still >= RESTART_STILL_FRAMES and not self._armed:  # about to start: react first
            self._hold_until, self._armed = t + draw(self.rng, self.tier.reaction_s), True
            return self._row((0, 0, 0))
        if any(bins) and self.rng.random() < self.tier.walk_pause_rate_hz * dt:  # a mid-walk pause
            self._hold_until, self._armed = t + draw(self.rng, self.tier.pause_s), True
            self._last[:] = 0
            return self._row((0, 0, 0))
        if any(bins) and self.tier.dart_rate_hz > 0 and self.rng.random() < self.tier.dart_rate_hz * dt:
            kind, bins_p = self._perturbation(obs, bins)
            d = draw(self.rng, self.tier.dart_s)
            self._dart = (t + d, bins_p)
            self._mark(t, t + d, kind)
            self.settle = 0
            return self._row(bins_p)
        if not any(bins) and any(self._last) and not self._coasted:  # should stop: coasts on once
            self._coasted = True
            d = draw(self.rng, self.tier.walk_overshoot_s)
            if d > 0:
                self._coast_until = t + d
                self._mark(t, t + d, "coast")
                self.settle = 0
                return self._row(self._last)
        if any(bins):
            self._armed = False
        self._last = bins
        return r


class TeleopPolicy:
    """An operator of one tier executing the oracle's plan; see the module docstring."""

    def __init__(
        self,
        oracle: TaskOracle,
        tier: str,
        seed: int,
        cfg: TeleopConfig | None = None,
        marks_path: str | Path | None = None,
    ):
        self.cfg = cfg or load_teleop_config()
        self.oracle, self.tier_name, self.tier, self.seed = oracle, tier, get_tier(tier, self.cfg), int(seed)
        self.name = f"teleop:{tier}:{oracle.task}"
        self.marks_path = Path(marks_path) if marks_path else None
        self.reset()

    def reset(self) -> None:
        self._last, self.stale_frames = None, 0
        self.marks: list[dict] = []  # the operator's mistakes so far (MARKS_ENV)
        self._marks_written = 0
        if self.marks_path is not None:
            self.marks_path.write_text("")
        self.oracle.reset()
        rngs = [
            np.random.default_rng(s) for s in np.random.SeedSequence([self.seed, 0x7E1E]).spawn(len(self.oracle.queue))
        ]
        self.oracle.queue = [self._wrap(step, rng) for step, rng in zip(self.oracle.queue, rngs)]

    def _wrap(self, step, rng):
        if isinstance(step, Walk):
            tw = TeleopWalk.wrap(step, self.tier, rng)
            tw.marks = self.marks
            return tw
        if isinstance(step, ScriptStep):
            build, tier, margin = step.build, self.tier, self.cfg.rate_margin
            return ScriptStep(lambda obs: perturb_script(build(obs), tier, rng, margin))
        return step

    def infer(self, observation: Observation) -> np.ndarray:
        if observation.base_pos is None or observation.base_quat is None or observation.ee_poses_base is None:
            return self._carry_on(observation)
        chunk = self.oracle.infer(observation)
        self._last = (int(observation.timestamp_us), np.asarray(chunk, np.float32))
        if self.marks_path is not None and len(self.marks) > self._marks_written:
            import json

            with open(self.marks_path, "a") as f:
                for m in self.marks[self._marks_written :]:
                    f.write(json.dumps(m) + "\n")
            self._marks_written = len(self.marks)
        return chunk

    def _carry_on(self, observation: Observation) -> np.ndarray:
        """A frame without a fresh robot state (the client found none recent enough, e.g. a dropped message
        on a loaded machine): the operator keeps going with the plan already sent (the previous chunk from
        this frame's time on), as a person does when the feedback stutters. Counted in ``stale_frames``."""
        self.stale_frames += 1
        if self._last is None:
            return still(spec.CHUNK_LENGTH, np.zeros(2, np.float32))
        t0, chunk = self._last
        k = min(len(chunk), max(0, int(round((observation.timestamp_us - t0) / (spec.STEP_PERIOD_S * 1e6)))))
        rest = chunk[k:]
        if len(rest) == len(chunk):
            return rest
        return np.concatenate([rest, still(len(chunk) - len(rest), chunk[-1, spec.GRIPPER])])


def parse_teleop(value: str) -> tuple[str, int]:
    tier, sep, seed = value.partition(":")
    try:
        return tier, int(seed)
    except ValueError:
        raise ValueError(f"{TELEOP_ENV}={value!r}: use TIER:SEED (e.g. proficient:3)") from None


def from_env() -> TeleopPolicy:
    """The operator for the scene named by ``EGOHUMANOID_TASK_SCENE``, tier and seed from
    ``EGOHUMANOID_TELEOP=TIER:SEED``."""
    from egohumanoid.tasks.oracle import from_env as oracle_from_env

    value = os.environ.get(TELEOP_ENV)
    if not value:
        raise ValueError(
            f"the teleoperator reads {TELEOP_ENV}=TIER:SEED (tiers: {', '.join(load_teleop_config().tiers)}) "
            f"and the scene file named by {SCENE_ENV}"
        )
    tier, seed = parse_teleop(value)
    return TeleopPolicy(oracle_from_env(), tier, seed, marks_path=os.environ.get(MARKS_ENV) or None)
