"""The work of ``egohumanoid dataset ingest``: recorded folders -> the layout ``dataset build`` writes.

    OUT/<task>/episodes/human/<recording>-<take>/   raw/ (the take, hard-linked), <stem>.npz, views/<stem>.mp4
    OUT/<task>/episodes/robot/<recording>-<episode>/ aligned.npz, frames.mp4
        each with ingest.json (its source and settings) and outcome.json (written last: finished)
    OUT/<task>/robot/  OUT/<task>/human/             LeRobot v2.1 (or v3.0) of every episode kept so far
    OUT/summary.json                                 as dataset build's, one entry per task

The episodes (dataset/ingest_episode.py) run through ``dataset build``'s job runner (``run_job``: an
episode with an ``outcome.json`` is reused) and are exported by its ``export`` (redone only when the
set of episodes changed). Ingesting more recordings into the same OUT adds to the task's datasets.
An episode ingested before with other settings is redone when it was kept out (a new ``--allow-qa``
or ``--min-s`` may keep it), and reported when it is in the dataset (delete its folder to redo it);
two recordings with one folder name would share episode names, so the second is reported, not mixed in.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

from egohumanoid.dataset.build import BuildPlan, TaskReport, export, run_job, tally
from egohumanoid.dataset.ingest_episode import IngestJob
from egohumanoid.dataset.ingest_sources import IngestInputError, find_human, find_robot
from egohumanoid.dataset.jobs import OUTCOME_FILE, load_outcome
from egohumanoid.executors import make_executor

INGEST_FN = "egohumanoid.dataset.ingest_episode:ingest_episode"
INGEST_FILE = "ingest.json"


@dataclass
class IngestPlan:
    task: str
    out: Path
    robot: list = field(default_factory=list)  # teleop sessions, folders of them, official robot HDF5 folders
    human: list = field(default_factory=list)  # record human folders (or official human HDF5 folders)
    view: str = "aligned"
    depth: str = "moge"
    min_s: float = 2.0
    allow_qa: tuple[str, ...] = ()
    fmt: str = "v2.1"


def plan_jobs(plan: IngestPlan) -> tuple[list[IngestJob], list[dict]]:
    """The episodes of every given folder, and the problems found beside them. IngestInputError for a
    folder that is missing, empty or of the wrong kind."""
    jobs, problems, seen = [], [], {}
    root = Path(plan.out) / plan.task / "episodes"
    for kind, paths, find in (("robot", plan.robot, find_robot), ("human", plan.human, find_human)):
        for p in paths:
            found, probs = find(p)
            problems += probs
            for f in found:
                key = (kind, f.name)
                if key in seen and seen[key] != f.path:
                    problems.append(
                        {
                            "episode": f"{kind}/{f.name}",
                            "error": f"{f.path} and {seen[key]} get the same "
                            f"name (their recordings' folders are both '{f.style}'): rename one; not ingested",
                        }
                    )
                    continue
                seen[key] = f.path
                jobs.append(
                    IngestJob(
                        plan.task,
                        kind,
                        f.source,
                        f.path,
                        f.style,
                        f.number,
                        (root / kind / f.name).resolve(),
                        plan.view,
                        plan.depth,
                        plan.min_s,
                        tuple(plan.allow_qa),
                    )
                )
    return jobs, problems


def check_out(out: Path, task: str) -> None:
    """IngestInputError when OUT/<task> holds `dataset build` episodes: the two exports would replace each other."""
    for kind in ("robot", "human"):
        d = Path(out) / task / "episodes" / kind
        built = [e for e in sorted(d.iterdir()) if e.is_dir() and not (e / INGEST_FILE).exists()] if d.is_dir() else []
        if built:
            raise IngestInputError(
                f"--out {out}: {task} holds episodes of `dataset build` ({built[0]}); ingest into "
                "another folder (train takes several --dataset)"
            )


def _reusable(job: IngestJob, reports_errors: list) -> bool | None:
    """True: reuse the finished episode; False: (re)do it; None: reported, leave it."""
    d = Path(job.out_dir)
    name = f"{job.kind}/{d.name}"
    f = d / INGEST_FILE
    old = json.loads(f.read_text()) if f.exists() else None
    if old is not None and old.get("source") != job.settings()["source"]:
        reports_errors.append(
            {
                "episode": name,
                "error": f"{d} holds {old.get('source')}, not {job.path}: two "
                "recordings share the folder name; rename one (not ingested)",
            }
        )
        return None
    done = load_outcome(d)
    if done is None:
        return False
    if old == job.settings():
        return True
    if not done.ok:  # kept out before: other settings may keep it
        (d / OUTCOME_FILE).unlink()
        return False
    changed = sorted(k for k, v in job.settings().items() if old.get(k) != v)
    reports_errors.append(
        {
            "episode": name,
            "error": f"ingested before with other settings ({', '.join(changed)}); "
            f"it stays as it was: delete {d} to ingest it again with these",
        }
    )
    return True


def _line(job: IngestJob, what: str, i: int, n: int) -> None:
    print(
        f"dataset ingest: {job.kind} {job.task}/{Path(job.out_dir).name}: {what} [{i}/{n}]", file=sys.stderr, flush=True
    )


def _what(o) -> str:
    return f"kept ({o.frames} frames)" if o.ok else f"kept out ({o.reason})"


def ingested_outcomes(out: Path, task: str) -> list:
    """Every finished ingested episode of OUT/<task> (this run's and earlier runs'), in name order."""
    outs = []
    for kind in ("robot", "human"):
        d = Path(out) / task / "episodes" / kind
        for e in sorted(d.iterdir()) if d.is_dir() else []:
            o = load_outcome(e) if (e / INGEST_FILE).exists() else None
            if o is not None:
                outs.append(o)
    return sorted(outs, key=lambda o: (o.kind, o.style, o.trial_seed))


def ingest(plan: IngestPlan, executor: str = "local", workers: int = 1) -> TaskReport:
    """Ingest every episode of the plan's folders, then export the task's datasets. Raises
    IngestInputError on bad folders before any work."""
    check_out(plan.out, plan.task)
    jobs, problems = plan_jobs(plan)
    report = TaskReport(plan.task)
    report.errors += problems
    for p in problems:
        print(f"dataset ingest: {p['episode']}: error: {p['error']}", file=sys.stderr, flush=True)
    todo, n, i = [], len(jobs), 0
    for job in jobs:
        before = len(report.errors)
        reuse = _reusable(job, report.errors)
        if reuse and len(report.errors) > before:  # reused, with a word on why not redone
            print(
                f"dataset ingest: {report.errors[-1]['episode']}: error: {report.errors[-1]['error']}",
                file=sys.stderr,
                flush=True,
            )
        if reuse is None:
            i += 1
            _line(job, f"error: {report.errors[-1]['error']}", i, n)
        elif reuse:
            i += 1
            _line(job, f"already ingested: {_what(load_outcome(job.out_dir))}", i, n)
        else:
            Path(job.out_dir).mkdir(parents=True, exist_ok=True)
            (Path(job.out_dir) / INGEST_FILE).write_text(json.dumps(job.settings(), indent=1))
            todo.append((INGEST_FN, job))
    if todo:
        with make_executor(executor, workers) as ex:
            for (_, job), res, err in ex.map_unordered(run_job, todo):
                i += 1
                if err is not None:  # could not run: reported by name, redone by the next run
                    msg = f"{type(err).__name__}: {err}"
                    report.errors.append({"episode": f"{job.kind}/{Path(job.out_dir).name}", "error": msg})
                    _line(job, f"error: {msg[-600:]}", i, n)
                else:
                    _line(job, _what(res), i, n)
    outcomes = ingested_outcomes(plan.out, plan.task)
    tally(report, outcomes)
    for kind in ("robot", "human"):
        report.requested[kind] = (
            report.ok[kind]
            + report.failed[kind]
            + sum(
                1 for e in report.errors if e["episode"].startswith(f"{kind}/") and "ingested before" not in e["error"]
            )
        )
        try:
            path = export(
                BuildPlan(tasks=[plan.task], out=Path(plan.out), fmt=plan.fmt), plan.task, kind, outcomes, report
            )
        except Exception as e:  # noqa: BLE001 - one dataset failing must not lose the other
            report.errors.append({"episode": f"export {kind}", "error": f"{type(e).__name__}: {e}"})
            continue
        if path is not None:
            report.datasets[kind] = str(path)
    return report
