"""Runs an evaluation's trials in parallel workers and appends each result to ``trials.jsonl``.

``--path lcm``: every trial is its own process (eval/trial.py) in its own private network namespace
(deploy/netns.py) with its own LCM port and channel suffix, so parallel trials never hear each
other. ``--path inproc``: each worker slot keeps one process (eval/worker.py, in a private network
namespace of its own) that runs its slot's trials one after another, each in that one process with
no LCM, so that the interpreter and the imports are paid once per slot, not per trial; a worker that
dies (its trial is then an errored trial) is replaced for the next trial. Either way up to
``workers`` trials run at once. The parent is the only writer of the JSONL file (one line per finished trial, flushed), so
an interrupted eval (Ctrl-C, SIGTERM, even SIGKILL) resumes: trials already in the file are
skipped, a torn last line is dropped. ``eval.json`` in the output folder pins what the folder holds
(task, scene family, seed, policies' specs); a resume with other settings is refused.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import select
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from egohumanoid.deploy import netns
from egohumanoid.deploy.launcher import die_with_parent
from egohumanoid.eval.starts import TrialStart
from egohumanoid.paths import REPO_ROOT

log = logging.getLogger(__name__)

TRIALS_FILE = "trials.jsonl"
BASE_PORT = 7700


@dataclass
class EvalPlan:
    task: str
    family: str
    seed: int
    policies: list[tuple[str, str]]  # (label, spec)
    starts: list[TrialStart]
    out: Path
    prompt: str
    time_limit_s: float
    video: int = 0  # videos of the first K trials of each policy
    workers: int = 1
    use_netns: bool = True
    path: str = "inproc"  # how trials run (eval/trial.py PATHS): in one process, or over LCM
    chunk_every: int | dict[str, int] = 1  # each policy infers on every Nth camera frame: one N for all,
    # or {label: N} (eval/cli.py: --chunk-every, else each checkpoint's deploy.json, else config/policy.yaml)
    jobs: list[dict] = field(default_factory=list)

    def chunk_every_of(self, label: str) -> int:
        return int(self.chunk_every[label] if isinstance(self.chunk_every, dict) else self.chunk_every)

    def identity(self) -> dict:
        return {
            "task": self.task,
            "scene": self.family,
            "seed": self.seed,
            "prompt": self.prompt,
            "time_limit_s": self.time_limit_s,
            "chunk_every": {lab: self.chunk_every_of(lab) for lab, _ in self.policies},
            "policies": dict(self.policies),
        }


def read_records(path: Path) -> list[dict]:
    """The JSONL's complete records; a torn last line (the eval was killed while writing) is dropped."""
    if not path.exists():
        return []
    out = []
    lines = path.read_text().splitlines()
    for n, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            if n != len(lines) - 1:
                raise ValueError(f"{path}: line {n + 1} is not JSON (only a torn last line is tolerated)") from None
            log.warning("%s: dropping a torn last line", path)
    return out


def rewrite_records(path: Path, records: list[dict]) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text("".join(json.dumps(r) + "\n" for r in records))
    tmp.replace(path)


def check_identity(plan: EvalPlan) -> None:
    f = plan.out / "eval.json"
    ident = plan.identity()
    if f.exists():
        old = json.loads(f.read_text())
        every = old.get("chunk_every", 1)  # evals from before the option inferred on every frame
        if not isinstance(every, dict):  # evals from before per-policy settings: one N for all
            every = {lab: every for lab in old["policies"]}
        diff = [k for k in ("task", "scene", "seed", "prompt", "time_limit_s") if old.get(k) != ident[k]]
        diff += [
            f"policy {lab}" for lab, spec in plan.policies if lab in old["policies"] and old["policies"][lab] != spec
        ]
        diff += [
            f"chunk_every of {lab}"
            for lab, _ in plan.policies
            if lab in every and every[lab] != ident["chunk_every"][lab]
        ]
        if diff:
            raise ValueError(
                f"{plan.out} holds an eval with other settings ({', '.join(diff)}): give another --out "
                "or delete that folder"
            )
        ident["policies"] = {**old["policies"], **ident["policies"]}
        ident["chunk_every"] = {**every, **ident["chunk_every"]}
    plan.out.mkdir(parents=True, exist_ok=True)
    f.write_text(json.dumps(ident, indent=2))


def pending_jobs(plan: EvalPlan, done: list[dict]) -> list[dict]:
    """Requests for the trials not in ``done``, interleaved by trial (every policy's trial i before i+1)."""
    have = {(r["policy_label"], r["index"], r["trial_seed"]) for r in done}
    jobs = []
    for st in plan.starts:
        for label, spec in plan.policies:
            if (label, st.index, st.trial_seed) in have:
                continue
            d = plan.out / "runs" / label / f"{st.index:04d}"
            jobs.append(
                {
                    "task": plan.task,
                    "family": plan.family,
                    **asdict(st),
                    "policy_label": label,
                    "policy": spec,
                    "prompt": plan.prompt,
                    "time_limit_s": plan.time_limit_s,
                    "path": plan.path,
                    "chunk_every": plan.chunk_every_of(label),
                    "video": st.index < plan.video,
                    "run_dir": str(d),
                    "video_path": str(plan.out / "videos" / f"{label}_{st.index:04d}.mp4"),
                }
            )
    return jobs


class _Worker:
    """One eval/worker.py process: ``send`` a request, ``answer()`` is its status once it is done."""

    def __init__(self, argv: list[str], env: dict, log_path: Path):
        self.log_path = log_path
        log_path.parent.mkdir(parents=True, exist_ok=True)
        with open(log_path, "w") as logf:
            self.p = subprocess.Popen(
                argv,
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=logf,
                env=env,
                cwd=REPO_ROOT,
                start_new_session=True,
                preexec_fn=die_with_parent,
            )
        self._buf = b""

    def send(self, msg: dict) -> None:
        self.p.stdin.write((json.dumps(msg) + "\n").encode())
        self.p.stdin.flush()

    def answer(self) -> int | None:
        """The exit status of the trial it was sent (0: its record is written), or None while it runs."""
        fd = self.p.stdout.fileno()
        while b"\n" not in self._buf and select.select([fd], [], [], 0)[0]:
            chunk = os.read(fd, 4096)
            if not chunk:  # EOF: the worker is gone
                break
            self._buf += chunk
        if b"\n" not in self._buf:
            return None
        line, self._buf = self._buf.split(b"\n", 1)
        return int(line.split()[1])

    def alive(self) -> bool:
        return self.p.poll() is None

    def close(self) -> None:
        """Close the pipes to it (after it ended)."""
        for f in (self.p.stdin, self.p.stdout):
            with contextlib.suppress(OSError):
                f.close()


class Runner:
    """Starts up to ``workers`` trials at a time (a process each, or ``--path inproc``: in a worker process
    per slot); ``on_record(record)`` after each one."""

    def __init__(self, plan: EvalPlan, on_record):
        self.plan, self.on_record = plan, on_record
        self.running: dict[int, tuple[subprocess.Popen | _Worker, dict, Path]] = {}
        self.workers: dict[int, _Worker] = {}
        self.env = {k: v for k, v in os.environ.items() if k != netns.ENV}  # each trial makes its own namespace
        self.env["EGOHUMANOID_EVAL_PID"] = str(os.getpid())
        # each trial process renders single-threaded (Mesa llvmpipe) unless the user chose: the trials
        # run side by side, so the renderer's own threads only add hand-offs (executors.py)
        self.env.setdefault("LP_NUM_THREADS", "0")

    def _argv(self, argv: list[str]) -> list[str]:
        if self.plan.use_netns:
            return [sys.executable, str(Path(netns.__file__).resolve())] + argv
        return argv

    def _worker(self, slot: int) -> _Worker:
        w = self.workers.get(slot)
        if w is None or not w.alive():
            argv = self._argv([sys.executable, "-m", "egohumanoid.eval.worker"])
            w = self.workers[slot] = _Worker(argv, self.env, self.plan.out / "runs" / f"worker{slot}.log")
        return w

    def _start(self, slot: int, job: dict) -> None:
        d = Path(job["run_dir"])
        if d.exists():  # a trial that was cut off: start it afresh
            shutil.rmtree(d)
        d.mkdir(parents=True)
        job = {**job, "port": BASE_PORT + slot, "suffix": f"_e{slot}"}
        res = d / "result.json"
        if job.get("path") == "inproc":
            (d / "trial.log").touch()
            w = self._worker(slot)
            try:
                w.send({"request": job, "result": str(res)})
            except OSError:  # it died since its last trial (a broken pipe): a new one
                self.workers.pop(slot).close()
                w = self._worker(slot)
                w.send({"request": job, "result": str(res)})
            self.running[slot] = (w, job, res)
            return
        argv = self._argv(
            [sys.executable, "-m", "egohumanoid.eval.trial", "--request", json.dumps(job), "--result", str(res)]
        )
        logf = open(d / "trial.log", "w")  # noqa: SIM115 - a child process log, closed when the process is stopped
        p = subprocess.Popen(
            argv,
            stdout=logf,
            stderr=subprocess.STDOUT,
            env=self.env,
            cwd=REPO_ROOT,
            start_new_session=True,
            preexec_fn=die_with_parent,
        )
        logf.close()
        self.running[slot] = (p, job, res)

    def _done(self, slot: int) -> int | None:
        """The finished trial's exit status (negative: killed by that signal), or None while it runs."""
        p = self.running[slot][0]
        if isinstance(p, subprocess.Popen):
            return p.poll()
        st = p.answer()
        if st is None and not p.alive():
            st = p.answer()  # an answer written just before it died
            if st is None:  # it died in the trial: replaced at the next one
                self.workers.pop(slot, None)
                p.close()
                return p.p.returncode if p.p.returncode != 0 else 1
        return st

    def _finish(self, slot: int, rc: int) -> None:
        p, job, res = self.running.pop(slot)
        if rc == 0 and res.exists():
            rec = json.loads(res.read_text())
        else:
            tail = (Path(job["run_dir"]) / "trial.log").read_text(errors="replace")[-1500:]
            if isinstance(p, _Worker) and not p.alive():
                tail += "\n" + p.log_path.read_text(errors="replace")[-500:]
            rec = {k: job[k] for k in ("policy_label", "policy", "index", "trial_seed", "style", "task", "family")}
            from egohumanoid.tasks.scene import STAGES

            rec.update(
                {
                    "stages": {n: False for n, _ in STAGES[job["task"]]},
                    "score": 0.0,
                    "success": False,
                    "ended": "error",
                    "failure": None,
                    "video": None,
                    "error": f"trial process exited with status {rc}: {tail}",
                }
            )
        self.on_record(rec)

    def run(self, jobs: list[dict]) -> None:
        queue = list(jobs)
        try:
            while queue or self.running:
                for slot in range(self.plan.workers):
                    if slot not in self.running and queue:
                        self._start(slot, queue.pop(0))
                for slot in list(self.running):
                    rc = self._done(slot)
                    if rc is not None:
                        self._finish(slot, rc)
                time.sleep(0.1)
        finally:
            self.stop()

    def stop(self) -> None:
        """End every trial still running and every worker process."""
        procs = [p for p, _, _ in self.running.values() if isinstance(p, subprocess.Popen)]
        procs += [w.p for w in self.workers.values()]
        for p in procs:
            if p.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=5)
        for w in self.workers.values():
            w.close()
        self.running.clear()
        self.workers.clear()


def append_record(path: Path, rec: dict) -> None:
    with open(path, "a") as f:
        f.write(json.dumps(rec) + "\n")
        f.flush()
        os.fsync(f.fileno())
