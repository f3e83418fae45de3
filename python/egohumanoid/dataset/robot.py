"""One robot teleoperation episode through the real stack: ``build_robot_episode(RobotJob)``.

1. generate: the trial's lab scene (tasks/scene.py), then a lock-step ``egohumanoid run`` of the
   C++ controller, the MuJoCo fake G1 and the policy client driving the simulated teleoperator
   (demos/teleop.py) of the job's tier, recorded to ``OUT/run/lcm.log`` (robot state, commands,
   head-camera frames); the sim's ``DemoMonitor`` (the task's stage tracker) ends the run
   ``TAIL_S`` after the last stage succeeded, at once when a stage fails, or at the time limit;
2. score: the referee re-simulates the recorded commands and runs the stage detectors
   (tasks/referee.py); an episode that does not succeed is kept out (``ok`` False, the reason kept);
3. align: the robot-log reader and aligner (100 Hz state -> 20 Hz actions: the labels are what
   the robot did), cut 1 s after the last stage succeeded, saved as ``OUT/aligned.npz``;
4. compact: the run's log stored small and lossless (formats/lcm_compact.py): ``OUT/run/lcm.log.xz``
   (every event, xz-compressed, the camera messages without their pixels) and
   ``OUT/run/lcm.log.camera.mp4`` (every camera frame, lossless H.264 RGB: the frames the exporter
   writes, indexed by the aligned ``frame_index``); the raw ``lcm.log`` goes once ``outcome.json`` points
   at them. A failed episode keeps what explains its failure (outcome, sim summary, report, trajectory,
   scene), not its log. With ``RobotJob.compact`` False (``dataset build --keep-raw-logs``) the episode
   keeps the raw log and gets ``OUT/ego.mp4``, the camera frame of every aligned step (step 4 as it was).

``OUT/outcome.json`` (jobs.py) is written last: a job whose outcome exists is finished (resume).
Step 3's cut, flags and re-alignment of old episodes are in robot_labels.py; step 4's storage, and
``compact_episode`` (an episode of the older form, raw log and ``ego.mp4``, stored compact, as a build
that reuses it does), in robot_store.py.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from egohumanoid import spec
from egohumanoid.dataset.jobs import ROBOT_PATHS, VIDEO_STEPS, EpisodeOutcome, RobotJob, Stages, load_outcome
from egohumanoid.dataset.robot_labels import (
    MARKS_FILE,
    ROBOT_LABELS_VERSION,
    mark_perturbed,
    trim,
)
from egohumanoid.dataset.robot_store import RUN_LOG, STEP_VIDEO, drop_logs, store_compact, write_step_video
from egohumanoid.deploy import netns
from egohumanoid.formats.robot_lcm import read_robot_log
from egohumanoid.sim.config import load_sim_config
from egohumanoid.tasks.config import default_config
from egohumanoid.tasks.monitor import TaskMonitor

TAIL_S = 1.0  # aligned steps kept after the last stage succeeded [s]
TELEOP_POLICY = "python:egohumanoid.demos.teleop:from_env"
#: The referee re-simulates the logged commands and must reproduce the run's final poses: within 0.1 mm
#: (runs here reproduce to ~1e-6 m or better; a run whose log lost commands misses by centimetres)
REPRODUCE_TOL_M = 1e-4
#: Wall seconds a dataset run's sim waits for a command, a chunk or the start-up before it goes on
#: without them (config/sim.yaml's few seconds are for interactive runs; a dead process ends the run
#: anyway): a wait that times out makes the episode depend on the machine's load.
LOCKSTEP_TIMEOUT_S = 300.0


def time_limit_s(task: str) -> float:
    """A demonstration's time limit: the task's (an eval trial's, config/tasks.yaml) times the
    teleoperator's ``episode_time_limit_factor`` (config/teleop.yaml): an operator slower than a
    policy is allowed is still demonstrating, and the mixed tier took 59.5-60+ s of Toy Transfer's 60."""
    from egohumanoid.demos.teleop import load_teleop_config

    return float(default_config().task(task).time_limit_s) * load_teleop_config().episode_time_limit_factor


#: The recorded run goes on this long after the last stage, so the episode can be cut ``TAIL_S`` after
#: it (a few frames of margin for the aligner's last step) [s].
RUN_TAIL_S = TAIL_S + 0.25
DEMO_MONITOR = "egohumanoid.dataset.robot:DemoMonitor"


def run_duration_s(limit_s: float) -> float:
    """Simulated seconds a run with this time limit may last: the limit, the tail and a margin (the
    monitor ends it first)."""
    return limit_s + RUN_TAIL_S + 0.5


class DemoMonitor(TaskMonitor):
    """The sim's monitor of a recorded demonstration (``--monitor egohumanoid.dataset.robot:DemoMonitor``):
    the task's stage tracker, which ends the run ``tail_s`` after the trial succeeded (the episode keeps
    its last second) and at once when it failed or ran out of time (the episode is kept out)."""

    def __init__(self, robot, time_limit_s: str | float | None = None, tail_s: str | float = RUN_TAIL_S):
        super().__init__(robot, time_limit_s)
        self.robot, self.tail_s = robot, float(tail_s)
        if not self.tail_s >= 0:
            raise ValueError(f"DemoMonitor: tail_s must be >= 0 s, got {tail_s}")

    def on_frame(self) -> bool:
        if not super().on_frame():
            return False
        r = self.tracker.result
        return not r.success or self.robot.time_s >= r.t_end_s + self.tail_s


def _cli(*args: str, env: dict, timeout: float) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "egohumanoid.cli", *args], capture_output=True, text=True, env=env, timeout=timeout
    )


class NotLockstep(RuntimeError):
    """A run in which the sim stopped waiting for a process (a wall-clock lock-step timeout): what it
    recorded depends on the machine's load, not only on the job, so it is not an episode."""


def lockstep_timeouts(run_dir: Path) -> int:
    """Lock-step waits of the run's sim that timed out and went on without a command or a chunk."""
    waits = json.loads((Path(run_dir) / "sim_summary.json").read_text())["lockstep_waits"]
    return int(waits["command_timeouts"]) + int(waits["chunk_timeouts"])


def record_run(
    scene: Path, run_dir: Path, policy: str, duration_s: float, env_extra: dict, monitor_args: list[str] | None = None
) -> dict:
    """A lock-step ``egohumanoid run`` in the task scene, recorded to ``run_dir``; its report.

    Its outcome is a function of the scene, the policy and its environment only, whatever runs beside it:
    - the run makes its own network namespace (``EGOHUMANOID_IN_NETNS`` is dropped from its environment),
      so two episodes at once never hear each other's LCM messages (a build inside ``scripts/netns.sh``
      once ran every episode on one bus: a sim stepped on the other episode's commands);
    - the sim's lock-step waits get ``LOCKSTEP_TIMEOUT_S`` (instead of a couple of seconds) before they
      give up on a process, and a run in which one still gave up raises ``NotLockstep``.
    ``monitor_args``: the sim runs ``DemoMonitor`` with these KEY=VALUE arguments (None: no monitor)."""
    from egohumanoid.tasks.oracle_steps import SCENE_ENV

    env = {k: v for k, v in os.environ.items() if k != netns.ENV}
    env.update(MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"), **{SCENE_ENV: str(scene)}, **env_extra)
    if run_dir.exists():  # a run cut short by an interruption: redo it
        shutil.rmtree(run_dir)
    waits = [
        f"lockstep.{k}={LOCKSTEP_TIMEOUT_S:g}" for k in ("command_timeout_s", "chunk_timeout_s", "startup_timeout_s")
    ]
    mon = (
        []
        if monitor_args is None
        else ["--monitor", DEMO_MONITOR, *(x for a in monitor_args for x in ("--monitor-arg", a))]
    )
    r = _cli(
        "run",
        "--scene",
        f"file:{scene}",
        "--lockstep",
        "--duration",
        f"{duration_s:g}",
        "--policy",
        policy,
        "--record",
        str(run_dir),
        "--no-plot",
        "--json",
        *(a for w in waits for a in ("--sim-set", w)),
        *mon,
        env=env,
        timeout=60 + 20 * duration_s,
    )
    if r.returncode != 0:
        raise RuntimeError(f"egohumanoid run failed (status {r.returncode}): {(r.stderr or r.stdout)[-1500:]}")
    n = lockstep_timeouts(run_dir)
    if n:
        raise NotLockstep(
            f"{run_dir}: the sim gave up waiting for a process {n} times (lock-step waits of "
            f"{LOCKSTEP_TIMEOUT_S:g} s timed out; see sim.log): the run depends on the machine's load"
        )
    return json.loads(r.stdout.strip().splitlines()[-1])


def record_run_inproc(
    scene: Path, run_dir: Path, policy: str, duration_s: float, env_extra: dict, monitor_args: list[str] | None = None
) -> dict:
    """``record_run``'s run in this process (deploy/inproc.py), with the same run directory and report.
    Lock-step without waits, so it cannot time out: its outcome is a function of the scene, the policy
    and ``env_extra`` (the policy is built with them in the environment)."""
    from egohumanoid.deploy.inproc import run_inproc
    from egohumanoid.tasks.oracle_steps import SCENE_ENV

    if run_dir.exists():  # a run cut short by an interruption: redo it
        shutil.rmtree(run_dir)
    mon = None if monitor_args is None else DEMO_MONITOR
    return run_inproc(
        run_dir,
        f"file:{scene}",
        policy,
        duration_s,
        env={SCENE_ENV: str(scene), **env_extra},
        monitor=mon,
        monitor_args=monitor_args,
    )


def monitor_result(run_dir: Path):
    """The score the run's own monitor gave it (sim_summary.json ``monitor``), as ``referee`` returns one,
    for an episode the referee does not re-simulate: ``check`` has ``max_error_m`` None (not checked)."""
    from egohumanoid.tasks.tracker import TrialResult

    mon = json.loads((Path(run_dir) / "sim_summary.json").read_text()).get("monitor")
    if mon is None:
        raise ValueError(f"{run_dir}: the run had no monitor, so only the referee can score it")
    names = list(mon["stages"])
    result = TrialResult(
        mon["task"],
        [bool(mon["stages"][n]) for n in names],
        [mon["stage_times_s"][n] for n in names],
        mon["ended"],
        mon["failure"],
        mon["t_end_s"],
    )
    return result, {"reproduced": None, "max_error_m": None, "monitor_agrees": True, "refereed": False}


def build_robot_episode(job: RobotJob, time_limit: float | None = None) -> EpisodeOutcome:
    """Generate, score, align and store one robot episode; see the module docstring. ``time_limit``:
    the trial's [s] (default the task's, config/tasks.yaml)."""
    from egohumanoid.align.actions import align_robot_episode
    from egohumanoid.demos.teleop import MARKS_ENV, TELEOP_ENV, get_tier
    from egohumanoid.tasks.referee import referee
    from egohumanoid.tasks.scene import write_task_scene

    get_tier(job.tier)  # a bad tier fails before minutes of simulation
    done = load_outcome(job.out_dir)
    if done is not None:
        return done
    out = Path(job.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    st = Stages()
    secs = st.secs
    scene = write_task_scene(out, job.task, "lab", job.trial_seed)
    style = default_config().family(job.task).lab
    run_dir = out / "run"
    limit = time_limit_s(job.task) if time_limit is None else float(time_limit)
    if job.path not in ROBOT_PATHS:
        raise ValueError(f"robot episode path must be one of {', '.join(ROBOT_PATHS)}, got {job.path!r}")
    run = record_run if job.path == "lcm" else record_run_inproc
    marks = out / MARKS_FILE
    marks.unlink(missing_ok=True)
    run(
        scene,
        run_dir,
        TELEOP_POLICY,
        run_duration_s(limit),
        {TELEOP_ENV: f"{job.tier}:{job.trial_seed}", MARKS_ENV: str(marks)},
        monitor_args=[f"time_limit_s={limit:g}", f"tail_s={RUN_TAIL_S:g}"],
    )
    st.done("generate")
    if job.referee:
        result, check = referee(run_dir, tol_m=REPRODUCE_TOL_M)
    else:
        result, check = monitor_result(run_dir)
    st.done("score")
    if not check.get("monitor_agrees", True):
        raise RuntimeError(
            f"{run_dir}: the referee's re-simulation scored the run otherwise than the sim's monitor "
            f"(sim_summary.json 'monitor' against {result.as_dict()})"
        )
    stages = result.as_dict()["stages"]
    base = dict(kind="robot", task=job.task, style=style, trial_seed=job.trial_seed, stages=stages, tier=job.tier)
    if not result.success:
        f = result.failure or {}
        reason = f"stage {f.get('stage')} failed: {f.get('reason')} at {f.get('t_s', 0):.1f} s" if f else result.ended
        if job.compact:  # what explains the failure stays (outcome, sim summary, report, trajectory, scene)
            drop_logs(run_dir)
        outcome = EpisodeOutcome(ok=False, reason=reason, seconds_per_stage=secs, **base)
        outcome.save(out)
        return outcome
    t_wire0 = load_sim_config().lockstep.start_time_us * 1e-6
    ep = trim(align_robot_episode(run_dir), t_wire0 + result.t_end_s + TAIL_S)
    perturbed = mark_perturbed(ep, marks)
    ep.meta.update(
        {
            "task": job.task,
            "style": style,
            "tier": job.tier,
            "trial_seed": job.trial_seed,
            "scene": str(scene),
            "stages": stages,
            "path": job.path,
            "referee_max_error_m": None if check["max_error_m"] is None else float(check["max_error_m"]),
            "stage_times_s": result.as_dict()["stage_times_s"],
            "instruction": default_config().task(job.task).instruction,
            "labels_version": ROBOT_LABELS_VERSION,
            "perturbed_steps": perturbed,
        }
    )
    aligned = ep.save(out / "aligned.npz")
    st.done("align")
    outcome = EpisodeOutcome(ok=True, aligned_path=aligned, frames=len(ep), seconds_per_stage=secs, **base)
    if job.compact:
        return store_compact(out, run_dir, outcome, ep)
    video = out / STEP_VIDEO
    n = write_step_video(read_robot_log(run_dir), ep, video)
    if n != len(ep):
        raise RuntimeError(f"{video}: {n} frames for {len(ep)} steps")
    st.done("video")
    outcome = replace(outcome, video_path=video, video_index=VIDEO_STEPS, seconds_per_stage=secs)
    outcome.save(out)
    return outcome


REPLAY_FILE = "replay.json"


def replay_robot_episode(out_dir: Path, keep_log: bool = False) -> dict:
    """Issue 10 §4: re-execute a kept robot episode's recorded (aligned) actions open loop in the same
    scene (``replay:`` policy, lock-step) and score the replay; ``reproduced`` when it succeeds at the
    same stages. Also the final pelvis distance between episode and replay. Kept in ``OUT/replay.json``;
    the replay's run stays in ``OUT/replay/`` without its raw log (``keep_log``: with it), which only the
    referee reads, right after the run."""
    from egohumanoid.align.episode import AlignedEpisode
    from egohumanoid.tasks.referee import referee

    out = Path(out_dir)
    done = out / REPLAY_FILE
    if done.exists():
        prev = json.loads(done.read_text())
        # one made before replays were scored with the demonstration's time limit counts unless it
        # failed (a later stage may have missed only the task's shorter limit): that one is redone
        if "time_limit_s" in prev or prev.get("reproduced"):
            return prev
    ep = AlignedEpisode.load(out / "aligned.npz")
    actions = out / "replay_actions.npy"
    np.save(actions, ep.actions)
    t0 = time.monotonic()
    run = record_run if ep.meta.get("path", "lcm") == "lcm" else record_run_inproc  # as the episode was run
    report = run(Path(ep.meta["scene"]), out / "replay", f"replay:{actions}", len(ep) * spec.STEP_PERIOD_S + 1.0, {})
    # scored as the demonstration was: with its time limit (an operator may take longer than a policy
    # is allowed, time_limit_s), not the task's, which a slow demonstration's late stages would miss
    limit = time_limit_s(ep.meta["task"])
    result, check = referee(out / "replay", tol_m=REPRODUCE_TOL_M, time_limit_s=limit)
    stages = result.as_dict()["stages"]
    base_ep = np.asarray(ep.base_poses[-1][:2, 3]) if ep.base_poses is not None else None
    base_re = np.asarray(report["final_base"]["pos"][:2]) if report.get("final_base") else None
    res = {
        "episode": out.name,
        "stages": stages,
        "episode_stages": ep.meta.get("stages"),
        "reproduced": stages == ep.meta.get("stages"),
        "replay_success": result.success,
        "time_limit_s": limit,
        "final_base_distance_m": None
        if base_ep is None or base_re is None
        else float(np.linalg.norm(base_ep - base_re)),
        "wall_s": time.monotonic() - t0,
    }
    tmp = done.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(res, indent=1))
    tmp.replace(done)
    if not keep_log:
        (out / "replay" / RUN_LOG).unlink(missing_ok=True)
    return res
