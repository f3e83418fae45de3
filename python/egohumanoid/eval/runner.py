"""Runs an evaluation's trials in parallel workers and appends each result to ``trials.jsonl``.

Every trial is its own process (eval/trial.py) in its own private network namespace
(deploy/netns.py) with its own LCM port and channel suffix, so parallel trials never hear each
other. The parent is the only writer of the JSONL file (one line per finished trial, flushed), so
an interrupted eval (Ctrl-C, SIGTERM, even SIGKILL) resumes: trials already in the file are
skipped, a torn last line is dropped. ``eval.json`` in the output folder pins what the folder holds
(task, scene family, seed, policies' specs); a resume with other settings is refused.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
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
    jobs: list[dict] = field(default_factory=list)

    def identity(self) -> dict:
        return {
            "task": self.task,
            "scene": self.family,
            "seed": self.seed,
            "prompt": self.prompt,
            "time_limit_s": self.time_limit_s,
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
        diff = [k for k in ("task", "scene", "seed", "prompt", "time_limit_s") if old.get(k) != ident[k]]
        diff += [
            f"policy {lab}" for lab, spec in plan.policies if lab in old["policies"] and old["policies"][lab] != spec
        ]
        if diff:
            raise ValueError(
                f"{plan.out} holds an eval with other settings ({', '.join(diff)}): give another --out "
                "or delete that folder"
            )
        ident["policies"] = {**old["policies"], **ident["policies"]}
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
                    "video": st.index < plan.video,
                    "run_dir": str(d),
                    "video_path": str(plan.out / "videos" / f"{label}_{st.index:04d}.mp4"),
                }
            )
    return jobs


class Runner:
    """Starts up to ``workers`` trial processes at a time; ``on_record(record)`` after each one."""

    def __init__(self, plan: EvalPlan, on_record):
        self.plan, self.on_record = plan, on_record
        self.running: dict[int, tuple[subprocess.Popen, dict, Path]] = {}
        self.env = {k: v for k, v in os.environ.items() if k != netns.ENV}  # each trial makes its own namespace
        self.env["EGOHUMANOID_EVAL_PID"] = str(os.getpid())

    def _start(self, slot: int, job: dict) -> None:
        d = Path(job["run_dir"])
        if d.exists():  # a trial that was cut off: start it afresh
            shutil.rmtree(d)
        d.mkdir(parents=True)
        job = {**job, "port": BASE_PORT + slot, "suffix": f"_e{slot}"}
        res = d / "result.json"
        argv = [sys.executable, "-m", "egohumanoid.eval.trial", "--request", json.dumps(job), "--result", str(res)]
        if self.plan.use_netns:
            argv = [sys.executable, str(Path(netns.__file__).resolve())] + argv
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

    def _finish(self, slot: int) -> None:
        p, job, res = self.running.pop(slot)
        if p.returncode == 0 and res.exists():
            rec = json.loads(res.read_text())
        else:
            tail = (Path(job["run_dir"]) / "trial.log").read_text(errors="replace")[-1500:]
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
                    "error": f"trial process exited with status {p.returncode}: {tail}",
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
                    if self.running[slot][0].poll() is not None:
                        self._finish(slot)
                time.sleep(0.1)
        finally:
            self.stop()

    def stop(self) -> None:
        for p, _, _ in self.running.values():
            if p.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGTERM)
        for p, _, _ in self.running.values():
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=5)
        self.running.clear()


def append_record(path: Path, rec: dict) -> None:
    with open(path, "a") as f:
        f.write(json.dumps(rec) + "\n")
        f.flush()
        os.fsync(f.fileno())
