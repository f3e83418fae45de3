"""The stage tracker inside a running sim: ``--monitor egohumanoid.tasks.monitor:TaskMonitor``.

The sim node (sim/sim_node.py) calls ``on_frame()`` on every camera frame (20 Hz), right after the
frame is rendered; the monitor reads the task state (``StateReader``) and feeds the ``TaskTracker``,
and asks the node to stop once the trial has ended (all stages, a failure, the time limit, the
arena, an impossible task). ``summary()`` is the trial's result (``TrialResult.as_dict()``) plus the
time limit it used, written under ``"monitor"`` in sim_summary.json; the referee re-simulates with
the same limit and checks it reaches the same result.
"""

from __future__ import annotations

import dataclasses

from egohumanoid.tasks.config import TasksConfig, default_config
from egohumanoid.tasks.state import StateReader
from egohumanoid.tasks.tracker import TaskTracker


def with_time_limit(cfg: TasksConfig, task: str, time_limit_s: float | None) -> TasksConfig:
    """``cfg`` with task ``task``'s time limit replaced (None: unchanged)."""
    if time_limit_s is None:
        return cfg
    t = float(time_limit_s)
    if not t > 0:
        raise ValueError(f"time limit must be > 0 s, got {time_limit_s}")
    tasks = dict(cfg.tasks)
    tasks[task] = dataclasses.replace(cfg.task(task), time_limit_s=t)
    return dataclasses.replace(cfg, tasks=tasks)


def tracker_for(task: str, time_limit_s: float | None = None) -> TaskTracker:
    return TaskTracker(task, with_time_limit(default_config(), task, time_limit_s))


class TaskMonitor:
    """Tracks the task of the robot's scene (a task scene file); ``time_limit_s`` overrides config/tasks.yaml."""

    def __init__(self, robot, time_limit_s: str | float | None = None):
        task = robot.scene.meta.get("task")
        if not task:
            raise ValueError(f"scene '{robot.scene.name}' is not a task scene: the task monitor needs one")
        self.reader = StateReader(robot)
        self.tracker = tracker_for(task, None if time_limit_s in (None, "") else float(time_limit_s))

    def on_frame(self) -> bool:
        """Evaluate the current state; True once the trial has ended."""
        if not self.tracker.done:
            self.tracker.update(self.reader.read())
        return self.tracker.done

    def summary(self) -> dict:
        return {**self.tracker.result.as_dict(), "time_limit_s": self.tracker.ctx.task.time_limit_s}
