"""A process that runs an eval's in-process trials one after another: ``python -m egohumanoid.eval.worker``.

The runner (eval/runner.py) keeps one per worker slot for ``--path inproc`` and sends it one request
per line on stdin, ``{"request": JOB, "result": PATH}``; the worker runs the trial (eval/trial.py
``run_trial``) with its stdout and stderr in the trial's ``trial.log``, writes the record to PATH and
answers ``done 0`` on its stdout (``done 1``: the trial raised, its traceback is in trial.log, the
runner counts it as an errored trial). EOF on stdin ends it; SIGTERM (the runner stopping, or the
eval dying: the parent-death signal) ends it at once, as it ends a trial process.

What a process per trial pays every time, a worker pays once: the interpreter and the imports (NumPy,
MuJoCo, the project; torch with the first learned policy), about a second of CPU here, reported in
its first record as ``cpu_s.worker_startup`` (not in that trial's ``trial_total``). Everything a trial
uses is built for it and dropped after it: the scene file and MuJoCo model, the C++ controller, the
renderer, the policy (``make_policy`` per trial, so e.g. a VLA checkpoint is loaded per trial, ~30 ms)
and its environment; so a trial's record does not depend on the trials the worker ran before it
(tests/python/eval/test_eval.py runs the same start after another one and in a fresh worker).
"""

from __future__ import annotations

import json
import os
import signal
import sys
import traceback
from pathlib import Path

#: Imported before the first request, so that the worker's start-up holds them (not its first trial).
PRELOAD = (
    "egohumanoid.deploy.inproc",
    "egohumanoid.sim.sim_node",
    "egohumanoid.native.controller",
    "egohumanoid.policy.registry",
    "egohumanoid.tasks.monitor",
    "egohumanoid.tasks.oracle",
)


def _redirect(fd: int) -> None:
    sys.stdout.flush()
    sys.stderr.flush()
    os.dup2(fd, 1)
    os.dup2(fd, 2)


def main() -> int:
    import importlib

    from egohumanoid.eval.trial import _children_cpu_s, _die_with_eval, run_trial

    def _term(signum, frame):  # noqa: ARG001 - the eval was stopped: end the trial (its finally blocks run)
        raise SystemExit(128 + signum)

    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(sig, _term)
    _die_with_eval()
    os.environ.setdefault("MUJOCO_GL", "egl")
    for mod in PRELOAD:
        importlib.import_module(mod)
    status = os.fdopen(os.dup(1), "w", buffering=1)  # the runner reads "done N" here
    own_err = os.dup(2)  # the worker's log (the runner's runs/worker<slot>.log), between trials
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    startup = _children_cpu_s()
    for line in sys.stdin:
        if not line.strip():
            continue
        msg = json.loads(line)
        req, result = msg["request"], Path(msg["result"])
        log = os.open(Path(req["run_dir"]) / "trial.log", os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        _redirect(log)
        os.close(log)
        rc = 0
        try:
            rec = run_trial(req, cpu_base=_children_cpu_s())
            if startup is not None:
                rec["cpu_s"]["worker_startup"] = startup
                startup = None
            tmp = result.with_suffix(".tmp")
            tmp.write_text(json.dumps(rec))
            tmp.replace(result)
        except Exception:  # noqa: BLE001 - as a trial process that raised: an errored trial, the worker goes on
            traceback.print_exc()
            rc = 1
        _redirect(devnull)
        os.dup2(own_err, 2)
        status.write(f"done {rc}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
