"""Score a recorded lock-step run by re-simulating it: the referee.

A run with the task monitor (tasks/monitor.py) scored itself while it ran, and may have stopped
early; the referee is the check of that score and the renderer of videos. A lock-step run is deterministic, so
the referee rebuilds the same scene, feeds a fresh ``FakeRobot`` the joint and locomotion commands
recorded in the run's ``lcm.log`` (or its compact form, ``lcm.log.xz``; step k gets the newest command stamped <= t_k, as the node
applies them), reads the task state on every camera frame (20 Hz) and runs the ``TaskTracker``. It checks
that the re-simulation reproduces the run (the final object and base positions against
``sim_summary.json``) and refuses to score a run it does not reproduce. When the run had a monitor,
the referee uses the monitor's time limit and reports whether both reached the same result.
``on_frame(robot)`` (optional) is called on every camera frame, after the kinematics refresh (videos).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import yaml

from egohumanoid.paths import CONFIG_DIR
from egohumanoid.sim.config import load_sim_config
from egohumanoid.sim.fake_robot import FakeRobot
from egohumanoid.sim.scenes import SCENE_FILE_PREFIX, get_scene
from egohumanoid.tasks.monitor import tracker_for
from egohumanoid.tasks.state import StateReader
from egohumanoid.tasks.tracker import TrialResult
from egohumanoid.transport.log import find_log, iter_events

#: The sim node refreshes kinematics (``FakeRobot.forward_kinematics``) before rendering a frame and
#: after every 10th step (its trajectory record). The grasp reads the site poses MuJoCo last
#: computed, so those calls change a held object's pose by a step's motion: the re-simulation makes
#: the same calls at the same steps to reproduce the run exactly.
TRAJECTORY_EVERY = 10


def _commands(log_path: Path, suffix: str):
    """The run's joint and locomotion commands by their time stamps, from its log (raw or compact:
    ``lcm.log`` or ``lcm.log.xz``, transport/log.py)."""
    from egolcm import joint_command_t, locomotion_command_t

    ch = yaml.safe_load((CONFIG_DIR / "channels.yaml").read_text())["channels"]
    jc_name, lc_name = ch["joint_command"]["name"] + suffix, ch["locomotion_command"]["name"] + suffix
    joints, locos = {}, {}
    for _, channel, _, data in iter_events(find_log(log_path)):
        if channel == jc_name:
            m = joint_command_t.decode(data)
            joints[int(m.timestamp_us)] = m
        elif channel == lc_name:
            m = locomotion_command_t.decode(data)
            locos[int(m.timestamp_us)] = m
    return joints, locos


def referee(
    run_dir: str | Path, tol_m: float = 1e-6, on_frame=None, time_limit_s: float | None = None
) -> tuple[TrialResult, dict]:
    """Re-simulate the lock-step run in ``run_dir`` and score it; returns the result and a check dict.
    ``time_limit_s``: the trial's limit (default: the one the run's monitor had, else the task's,
    config/tasks.yaml)."""
    run_dir = Path(run_dir)
    report = json.loads((run_dir / "report.json").read_text())
    summary = json.loads((run_dir / "sim_summary.json").read_text())
    run = report["run"]
    if not run.get("lockstep"):
        raise ValueError(f"{run_dir}: the referee re-simulates lock-step runs only (run with --lockstep)")
    if not str(run["scene"]).startswith(SCENE_FILE_PREFIX):
        raise ValueError(f"{run_dir}: not a task scene run (scene {run['scene']})")
    cfg = load_sim_config()
    scene = get_scene(run["scene"], cfg)
    task = scene.meta.get("task")
    robot = FakeRobot(scene, cfg)
    monitor = summary.get("monitor")
    if time_limit_s is None and monitor:
        time_limit_s = monitor["time_limit_s"]
    reader, tracker = StateReader(robot), tracker_for(task, time_limit_s)
    joints, locos = _commands(run_dir / "lcm.log", run.get("channel_suffix", ""))
    jt, lt = np.array(sorted(joints)), np.array(sorted(locos))
    t0, dt_us = cfg.lockstep.start_time_us, int(round(robot.dt * 1e6))
    cam_every = cfg.camera_every_n_steps
    last_j = last_l = None
    for k in range(int(summary["steps"])):
        t = t0 + k * dt_us
        i = int(np.searchsorted(jt, t, side="right")) - 1
        if i >= 0 and jt[i] != last_j:
            m, last_j = joints[int(jt[i])], jt[i]
            robot.set_joint_command(
                *(np.asarray(getattr(m, f), float) for f in ("q", "dq", "kp", "kd", "hand_q", "hand_kp", "hand_kd"))
            )
        i = int(np.searchsorted(lt, t, side="right")) - 1
        if i >= 0 and lt[i] != last_l:
            m, last_l = locos[int(lt[i])], lt[i]
            robot.set_locomotion_command(m.vx, m.vy, m.yaw_rate, m.base_height)
        if k % cam_every == 0:  # the node refreshes kinematics to render each frame
            robot.forward_kinematics()
            if on_frame is not None:
                on_frame(robot)
            if not tracker.done:
                tracker.update(reader.read())
        robot.step()
        if robot.step_count % TRAJECTORY_EVERY == 0:
            robot.forward_kinematics()  # ... and to record its trajectory
    robot.forward_kinematics()  # ... and for its summary
    if not tracker.done:
        tracker.update(reader.read())
    got = {n: robot.data.xpos[b].tolist() for n, b in scene.objects.items()}
    err = max(
        [float(np.linalg.norm(np.subtract(got[n], summary["objects_world"][n]))) for n in got]
        + [float(np.linalg.norm(robot.base.pos - summary["final_base"]["pos"]))]
    )
    check = {"reproduced": err <= tol_m, "max_error_m": err, "steps": int(summary["steps"])}
    if monitor:
        mine = tracker.result.as_dict()
        check["monitor_agrees"] = all(mine[k] == monitor[k] for k in ("stages", "ended", "failure", "t_end_s"))
    if not check["reproduced"]:
        raise ValueError(f"{run_dir}: the re-simulation does not reproduce the run (final poses differ by {err:.3g} m)")
    return tracker.result, check
