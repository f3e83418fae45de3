"""Consecutive stage scoring of one trial, and the aggregates over trials (the paper's appendix).

``TaskTracker.update(state)`` evaluates the current stage; S_k is evaluated only after
S_1..S_(k-1) succeeded, in order. A trial ends when every stage succeeded, when the current stage
fails, on the task's time limit, when the pelvis leaves the arena (``common.arena_radius_m`` around
its start), or when the task's key object touches the floor (impossible to finish). Per trial
Score = mean of the stage indicators; success = all stages.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from egohumanoid.tasks.config import TasksConfig, check_task, default_config
from egohumanoid.tasks.scene import STAGES
from egohumanoid.tasks.stages import CHECKS, KEY_OBJECTS, SUCCESS, StageCtx
from egohumanoid.tasks.state import TaskState


@dataclass
class TrialResult:
    task: str
    stages: list[bool]  # consecutive stage indicators s_k
    stage_times_s: list[float | None]  # when each stage succeeded [s]
    ended: str | None = None  # success | failure | time_limit | left_arena | impossible
    failure: dict | None = None  # {"stage", "reason", "t_s"} of the stage that failed
    t_end_s: float | None = None

    @property
    def score(self) -> float:
        return float(np.mean(self.stages)) if self.stages else 0.0

    @property
    def success(self) -> bool:
        return bool(self.stages) and all(self.stages)

    def as_dict(self) -> dict:
        names = [n for n, _ in STAGES[self.task]]
        return {
            "task": self.task,
            "stages": dict(zip(names, self.stages)),
            "score": self.score,
            "success": self.success,
            "ended": self.ended,
            "failure": self.failure,
            "stage_times_s": dict(zip(names, self.stage_times_s)),
            "t_end_s": self.t_end_s,
        }


@dataclass
class TaskTracker:
    task: str
    cfg: TasksConfig = field(default_factory=default_config)

    def __post_init__(self) -> None:
        check_task(self.task)
        self.checks = CHECKS[self.task]
        self.ctx = StageCtx(self.cfg.thresholds, self.cfg.task(self.task))
        self.result = TrialResult(self.task, [False] * len(self.checks), [None] * len(self.checks))
        self.k = 0
        self.start_xy: np.ndarray | None = None

    @property
    def done(self) -> bool:
        return self.result.ended is not None

    def _end(self, how: str, t: float, reason: str | None = None) -> None:
        self.result.ended, self.result.t_end_s = how, t
        if reason is not None and self.k < len(self.checks):
            self.result.failure = {"stage": STAGES[self.task][self.k][0], "reason": reason, "t_s": t}

    def update(self, s: TaskState) -> bool:
        """Evaluate ``s``; returns True while the trial goes on."""
        if self.done:
            return False
        if self.start_xy is None:
            self.start_xy = np.asarray(s.base_pos[:2], float).copy()
        self.ctx.t = s.t
        while self.k < len(self.checks):  # a state may satisfy several consecutive stages
            out = self.checks[self.k](s, self.ctx)
            if out is SUCCESS:
                self.result.stages[self.k] = True
                self.result.stage_times_s[self.k] = s.t
                self.k += 1
                continue
            if isinstance(out, str):
                self._end("failure", s.t, out)
                return False
            break
        if self.k == len(self.checks):
            self._end("success", s.t)
            return False
        key = KEY_OBJECTS[self.task]
        if s.touching(key, "floor"):
            self._end("impossible", s.t, f"{key} on the floor")
        elif np.linalg.norm(np.asarray(s.base_pos[:2]) - self.start_xy) > self.cfg.common.arena_radius_m:
            self._end("left_arena", s.t, "the robot left the arena")
        elif s.t >= self.ctx.task.time_limit_s:
            self._end("time_limit", s.t, "time limit")
        return not self.done


def average_score(results: list[TrialResult]) -> float:
    """Mean of the trials' scores (= mean of the per-stage consecutive success rates)."""
    return float(np.mean([r.score for r in results])) if results else 0.0


def success_rate(results: list[TrialResult]) -> float:
    return float(np.mean([r.success for r in results])) if results else 0.0


def stage_rates(results: list[TrialResult]) -> list[float]:
    """Per-stage consecutive success rates."""
    return np.mean([r.stages for r in results], axis=0).tolist() if results else []
