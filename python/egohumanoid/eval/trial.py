"""One evaluation trial, as its own process (inside its own network namespace, see eval/runner.py):
``python -m egohumanoid.eval.trial --request JSON --result PATH``.

It writes the trial's scene file, runs controller + fake G1 + policy in lock-step with the task
monitor in the sim (tasks/monitor.py: the stage tracker ends the trial as soon as it is decided),
and writes one result record (JSON) to ``--result``: the stages, score, how the trial ended and the
failure (which predicate failed, when), the final poses, timing and CPU seconds by part. A video
trial is also recorded and then re-simulated by the referee, which checks the run (reproduced,
same result as the monitor) and renders the head and third-person cameras.

Two paths (the request's ``path``, ``egohumanoid eval --path``), the same trial from both (the same
commands, poses and stages: tests/integration/test_inproc_equivalence.py, tests/python/eval):

- ``inproc`` (the default): the sim node, the C++ controller through the C ABI and the policy in this
  one process (deploy/inproc.py), no LCM. It writes no lcm.log (a video trial's log keeps what the
  referee and the report read: everything but the camera frames) and renders the head camera only for
  a policy that reads images (policy/base.py ``uses_image``);
- ``lcm``: the deployment stack, ``ego_controller``, the sim and the policy client as processes over
  LCM (deploy/launcher.py), recorded in full for a video trial.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import signal
import sys
import time
import traceback
from contextlib import contextmanager
from pathlib import Path

from egohumanoid.tasks.oracle_steps import SCENE_ENV
from egohumanoid.tasks.scene import STAGES, write_task_scene

MONITOR = "egohumanoid.tasks.monitor:TaskMonitor"
#: How a trial runs (the request's ``path``): in this process, or as the LCM processes.
PATHS = ("inproc", "lcm")
DEFAULT_PATH = "inproc"
#: Simulated seconds the sim may run past the time limit (the monitor ends the trial first).
DURATION_MARGIN_S = 0.5
#: Wall-clock limit of a trial: this many wall seconds per simulated second, plus the start-up.
WALL_PER_SIM_S, WALL_STARTUP_S = 20.0, 120.0


def _proc_cpu_s(pid: int) -> float | None:
    """utime + stime of a live process (all its threads) [s], from /proc."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


def _load(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.exists() else None


def _policy_cpu_s(client: dict) -> float:
    """The policy's own inference CPU seconds (the client's process CPU time inside ``infer``); a summary
    without it (older runs) gives the inference wall time, an upper bound of it."""
    if client.get("inference_cpu_s") is not None:
        return float(client["inference_cpu_s"])
    inf = client.get("inference_ms") or {}
    return float(inf.get("n", 0)) * float(inf.get("mean", 0.0)) * 1e-3


def _breakdown(sim: dict | None, client: dict | None, cpu: dict) -> dict:
    """CPU seconds by part of an LCM trial: physics, rendering and the task monitor (process CPU time
    inside the sim), policy (the client's CPU time inside inference), controller (its process),
    sim_startup (imports and scene build before the first step), sim_transport_and_loop (the rest of
    the sim's CPU: LCM encode/publish/receive of 500 Hz state and 20 Hz images, the lock-step
    protocol), client_transport_and_other (the client's CPU outside inference: LCM receive, image
    decode, observation FK, its start-up), and transport = the sum of those two."""
    out: dict = {}
    if sim:
        parts = sim.get("cpu_parts_s") or {}
        out["physics"] = float(parts.get("physics", 0.0))
        out["rendering"] = float(parts.get("rendering", 0.0))
        out["task_monitor"] = float(parts.get("monitor", 0.0))
        out["sim_startup"] = float(sim.get("cpu_startup_s") or 0.0)
    if client:
        out["policy"] = _policy_cpu_s(client)
    if cpu.get("controller") is not None:
        out["controller"] = cpu["controller"]
    if cpu.get("sim") is not None and "physics" in out:
        out["sim_transport_and_loop"] = max(
            0.0, cpu["sim"] - out["sim_startup"] - out["physics"] - out["rendering"] - out["task_monitor"]
        )
    if cpu.get("client") is not None and "policy" in out:
        out["client_transport_and_other"] = max(0.0, cpu["client"] - out["policy"])
    if "sim_transport_and_loop" in out and "client_transport_and_other" in out:
        out["transport"] = out["sim_transport_and_loop"] + out["client_transport_and_other"]
    return out


def _breakdown_inproc(sim: dict | None, c0: float = 0.0) -> dict:
    """CPU seconds by part of an in-process trial (one process; ``c0`` its CPU time when the trial
    began): physics, rendering, task_monitor, controller (the C++ control cycles through the C ABI),
    policy (inside inference), startup (from the trial's start to the first step: the scene file, the
    policy, the MuJoCo model compile, the renderer, the controller), loop_and_other (the rest of the
    run: the sim loop's own Python, the command checks, the state hand-over, the observation FK, the
    log when one is written). The process's own start-up (interpreter, imports) is not here: a trial
    process's ``cpu_s.trial_total`` has it, a worker's first record ``cpu_s.worker_startup``."""
    if not sim:
        return {}
    parts = sim.get("cpu_parts_s") or {}
    out = {
        "physics": float(parts.get("physics", 0.0)),
        "rendering": float(parts.get("rendering", 0.0)),
        "task_monitor": float(parts.get("monitor", 0.0)),
        "controller": float(parts.get("controller", 0.0)),
        "policy": float(parts.get("policy", 0.0)),
        "startup": max(0.0, float(sim.get("cpu_startup_s") or 0.0) - c0),
    }
    out["loop_and_other"] = max(0.0, float(sim.get("cpu_s") or 0.0) - c0 - sum(out.values()))
    return out


@contextmanager
def _wall_limit(seconds: float):
    """TimeoutError in this (main) thread after ``seconds`` of wall time (SIGALRM)."""

    def _alarm(signum, frame):  # noqa: ARG001
        raise TimeoutError(f"the trial did not finish within {seconds:.0f} s of wall time")

    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def run_trial(req: dict, cpu_base: float | None = None) -> dict:
    """The trial ``req`` (eval/runner.py pending_jobs) -> its record. ``cpu_base``: this process's CPU
    seconds (with its children) before the trial, subtracted from ``cpu_s.trial_total``, for a process
    that runs several trials (eval/worker.py); None: the whole process is the trial's."""
    path = req.get("path", "lcm")  # requests without one predate the in-process path
    if path not in PATHS:
        raise ValueError(f"trial path must be one of {', '.join(PATHS)}, got {path!r}")
    task, t0, c0 = req["task"], time.monotonic(), time.process_time()
    run_dir = Path(req["run_dir"])
    scene = write_task_scene(run_dir, task, req["family"], req["trial_seed"], req["style"])
    tl = float(req["time_limit_s"])
    rec = {k: req[k] for k in ("policy_label", "policy", "index", "trial_seed", "style")}
    rec.update(
        {
            "task": task,
            "family": req["family"],
            "scene_file": str(scene),
            "run_dir": str(run_dir),
            "prompt": req["prompt"],
            "time_limit_s": tl,
            "path": path,
            "chunk_every": int(req.get("chunk_every") or 1),
            "error": None,
        }
    )
    duration_s = tl + DURATION_MARGIN_S
    wall_limit = WALL_STARTUP_S + WALL_PER_SIM_S * duration_s
    if path == "inproc":
        video_meta = _run_inproc(req, rec, scene, tl, duration_s, wall_limit, t0, c0)
    else:
        video_meta = _run_lcm(req, rec, scene, tl, duration_s, wall_limit, t0)
    rec["video"] = None
    if req["video"] and not rec["error"]:
        rec.update(_video(req, run_dir, video_meta))
    rec["cpu_s"]["trial_total"] = _children_cpu_s() - (cpu_base or 0.0)
    return rec


def _run_inproc(
    req: dict, rec: dict, scene: Path, tl: float, duration_s: float, wall_limit: float, t0: float, c0: float
) -> dict | None:
    """``c0``: this process's CPU time [s] at the trial's start (the sim's CPU figures count from it)."""
    from egohumanoid.deploy.inproc import run_inproc

    run_dir = Path(req["run_dir"])
    try:
        with _wall_limit(wall_limit):
            run_inproc(
                run_dir,
                f"file:{scene}",
                req["policy"],
                duration_s,
                env={SCENE_ENV: str(scene)},
                monitor=MONITOR,
                monitor_args=[f"time_limit_s={tl}"],
                prompt=req["prompt"],
                suffix=req["suffix"],
                record="no_camera" if req["video"] else "none",
                render=None,
                **_chunk_kwargs(req),
            )
    except Exception as e:  # noqa: BLE001 - what a process dying is on the LCM path: an errored trial
        tb = "".join(traceback.format_exception(e)[-6:])
        rec["error"] = f"the in-process trial failed (the policy, the sim or the controller): {e!r}\n{tb}"[-2000:]
    sim = _load(run_dir / "sim_summary.json")
    _finish_record(rec, sim, req["task"])
    rec["wall_s"] = time.monotonic() - t0
    rec["cpu_s"] = {"inproc": sim["cpu_s"] - c0 if sim else None}
    rec["cpu_breakdown_s"] = _breakdown_inproc(sim, c0)
    return None  # run_inproc wrote report.json


def _chunk_kwargs(req: dict) -> dict:
    """How often the trial's policy infers (``chunk_every``, default every frame) and the controller
    config that goes with it (its chunk timeout raised when the chunks come further apart)."""
    from egohumanoid.native.controller_config import config_for_chunk_every

    every = int(req.get("chunk_every") or 1)
    return {
        "chunk_every_n_frames": every,
        "controller_config": config_for_chunk_every(every, Path(req["run_dir"]) / "config"),
    }


def _finish_record(rec: dict, sim: dict | None, task: str) -> None:
    """The monitor's result (or an errored trial's) and the sim's figures into ``rec``."""
    mon = (sim or {}).get("monitor")
    if mon is None or rec["error"]:
        names = [n for n, _ in STAGES[task]]
        mon = {
            "stages": dict.fromkeys(names, False),
            "score": 0.0,
            "success": False,
            "ended": "error",
            "failure": {"stage": names[0], "reason": rec["error"] or "the sim wrote no monitor result", "t_s": None},
            "stage_times_s": dict.fromkeys(names),
            "t_end_s": None,
        }
        rec["error"] = rec["error"] or "the sim wrote no monitor result"
    mon.pop("time_limit_s", None)
    mon.pop("stopped_run", None)
    rec.update(mon)
    if sim:
        rec.update(
            {
                "sim_time_s": sim["sim_time_s"],
                "steps": sim["steps"],
                "final_base": sim["final_base"]["pos"],
                "final_objects": sim["objects_world"],
                "lockstep_timeouts": sim["lockstep_waits"]["command_timeouts"]
                + sim["lockstep_waits"]["chunk_timeouts"],
            }
        )


def _run_lcm(req: dict, rec: dict, scene: Path, tl: float, duration_s: float, wall_limit: float, t0: float) -> dict:
    from egohumanoid.deploy.launcher import Launcher, ProcessDied, RunSpec
    from egohumanoid.transport.channels import lcm_url

    task, run_dir = req["task"], Path(req["run_dir"])
    spec = RunSpec(
        run_dir=run_dir,
        lcm_url=lcm_url(req["port"]),
        suffix=req["suffix"],
        scene=f"file:{scene}",
        policy=req["policy"],
        duration_s=duration_s,
        lockstep=True,
        record=bool(req["video"]),
        prompt=req["prompt"],
        monitor=MONITOR,
        monitor_args=[f"time_limit_s={tl}"],
        env={SCENE_ENV: str(scene)},
        **_chunk_kwargs(req),
    )
    cpu: dict = {}
    launcher = Launcher(spec)
    try:
        launcher.start()
        while not launcher.sim_done():
            launcher.check()
            if time.monotonic() - t0 > wall_limit:
                raise TimeoutError(f"the trial did not finish within {wall_limit:.0f} s of wall time")
            time.sleep(0.05)
        for name in ("controller", "client", "lcm-logger"):
            if name in launcher.procs:
                cpu[name] = _proc_cpu_s(launcher.procs[name].pid)
    except (ProcessDied, TimeoutError, FileNotFoundError) as e:
        rec["error"] = str(e)[-2000:]
    finally:
        launcher.stop()
    sim = _load(run_dir / "sim_summary.json")
    client = _load(run_dir / "client_summary.json")
    _finish_record(rec, sim, task)
    if sim:
        cpu["sim"] = sim.get("cpu_s")
    rec["wall_s"] = time.monotonic() - t0
    rec["cpu_s"] = cpu
    rec["cpu_breakdown_s"] = _breakdown(sim, client, cpu)
    return {  # the report the referee reads, built from the full recording after the run
        "scene": spec.scene,
        "policy": spec.policy,
        "prompt": spec.prompt,
        "duration_s": spec.duration_s,
        "lockstep": True,
        "lcm_url": spec.lcm_url,
        "channel_suffix": spec.suffix,
        "run_dir": str(run_dir),
    }


def _children_cpu_s() -> float:
    ru_s, ru_c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru_s.ru_utime + ru_s.ru_stime + ru_c.ru_utime + ru_c.ru_stime


def _video(req: dict, run_dir: Path, meta: dict | None) -> dict:
    """Re-simulate the recorded run with the referee and render the video from it. ``meta``: the run's
    report meta when report.json is still to be written (the LCM path), None when the run wrote it."""
    from egohumanoid.eval.video import TrialVideo
    from egohumanoid.sim.config import load_sim_config
    from egohumanoid.tasks.referee import referee

    if meta is not None:
        from egohumanoid.deploy.report import build_report

        (run_dir / "report.json").write_text(json.dumps(build_report(run_dir, meta["channel_suffix"], meta), indent=2))
    cfg = load_sim_config()
    t0 = time.process_time()
    video = TrialVideo(
        Path(req["video_path"]), cfg.model.head_camera, cfg.camera.rate_hz, cfg.camera.width, cfg.camera.slices
    )
    try:
        _, check = referee(run_dir, on_frame=video.add)
    except ValueError as e:
        return {"video": None, "referee": {"error": str(e)}}
    finally:
        video.close()
    return {
        "video": str(req["video_path"]),
        "video_frames": video.frames,
        "referee": {**check, "cpu_s": time.process_time() - t0},
    }


def _die_with_eval() -> None:
    """SIGTERM this trial when the eval that started it dies (even by SIGKILL). The eval's runner sets
    the parent-death signal before exec already; it is set again here, in the process that runs the
    trial (the namespace wrapper execs into it, so the eval stays its parent), in case the wrapper's
    credential change cleared it, and an eval that died before this point ends the trial now."""
    from egohumanoid.deploy.launcher import die_with_parent

    want = os.environ.get("EGOHUMANOID_EVAL_PID")
    if not die_with_parent():
        return
    if want and os.getppid() != int(want):  # the eval died before the prctl
        raise SystemExit(143)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m egohumanoid.eval.trial", description=__doc__.splitlines()[0])
    p.add_argument("--request", required=True, help="the trial as JSON (eval/runner.py writes it)")
    p.add_argument("--result", type=Path, required=True, help="write the result record (JSON) here")
    a = p.parse_args(argv)

    def _term(signum, frame):  # noqa: ARG001 - the eval was stopped: stop this trial's processes (finally)
        raise SystemExit(128 + signum)

    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(sig, _term)
    _die_with_eval()
    rec = run_trial(json.loads(a.request))
    tmp = a.result.with_suffix(".tmp")
    tmp.write_text(json.dumps(rec))
    tmp.replace(a.result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
