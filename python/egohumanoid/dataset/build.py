"""The work of ``egohumanoid dataset build``: plan the episodes, run them in parallel, export.

Layout under OUT::

    OUT/<task>/episodes/robot/<tier>-<seed>/   one robot job (dataset/robot.py): scene, run/ (its log compact:
                                               lcm.log.xz, lcm.log.camera.mp4), aligned.npz, outcome.json
    OUT/<task>/episodes/human/<style>-<seed>/  one human job (dataset/human.py)
    OUT/<task>/robot/  OUT/<task>/human/       the LeRobot datasets (v2.1 or v3.0), norm_stats.json inside
    OUT/<task>/dataset.png                     action distributions and sample frames (dataset/plot.py)
    OUT/summary.json                           episodes, frames, yield and time per stage of every task
                                               built into OUT, each with the run that built it

Seeds: robot episode i of task T has trial seed ``S * 100000 + i``, human episode j ``S * 100000 +
50000 + j``; robot tiers alternate over ``tiers``; human episode j uses style ``styles[j % K]``, the
first K non-held-out generalized styles of the task (held-out styles are never used). A job whose
``outcome.json`` exists is finished and reused (resume); an export is redone only when its set of
episodes changed.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import logging
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from egohumanoid.dataset.human import refresh_human_labels
from egohumanoid.dataset.jobs import ROBOT_PATHS, EpisodeOutcome, HumanJob, RobotJob, load_outcome, step_frames
from egohumanoid.dataset.plot import plot_dataset
from egohumanoid.executors import make_executor
from egohumanoid.formats.lerobot import ExportItem, write_lerobot
from egohumanoid.formats.lerobot_v3 import write_lerobot_v3
from egohumanoid.formats.video import VideoFrames
from egohumanoid.tasks.config import default_config

log = logging.getLogger(__name__)

HUMAN_FN = "egohumanoid.dataset.human:build_human_episode"
ROBOT_FN = "egohumanoid.dataset.robot:build_robot_episode"
HUMAN_SEED_OFFSET = 50_000
EXPORT_MANIFEST = "export.json"


#: How robot runs are made (jobs.py ROBOT_PATHS): in one process by default (deploy/inproc.py; the same
#: episodes as the LCM stack, tests/integration/test_inproc_equivalence.py, at a fraction of its CPU).
DEFAULT_ROBOT_PATH = "inproc"
#: The referee re-simulates every Nth robot episode. lcm: every one, since a run whose log lost a message
#: (a loaded machine) is caught only that way. inproc: the log is written in the loop that runs (nothing
#: can be lost) and the monitor scores the very states the referee would re-simulate (the test shows it
#: bit for bit), so the referee is a regression check there: every 5th episode, which with the tiers
#: alternating over episodes samples both tiers (10 of 50 per task).
REFEREE_EVERY = {"lcm": 1, "inproc": 5}


@dataclass
class BuildPlan:
    tasks: list[str]
    robot_episodes: int = 50
    human_episodes: int = 150
    human_styles: int | None = None        # None: every non-held-out generalized style
    seed: int = 0
    out: Path = Path("datasets")
    fmt: str = "v2.1"
    tiers: tuple[str, ...] = ("proficient", "mixed")
    depth: str = "sim"
    human_recording: str = "steps"         # how human head cameras are recorded (jobs.py HUMAN_RECORDINGS)
    human_fn: str = HUMAN_FN
    robot_fn: str = ROBOT_FN
    plot: bool = True
    replay_check: int = 0                  # re-execute the first K (-1: all) kept robot episodes per task; one that
                                           # does not reproduce its stages is kept out of the export
    robot_path: str = DEFAULT_ROBOT_PATH   # how robot runs are made (jobs.py ROBOT_PATHS): inproc | lcm
    referee_every: int | None = None       # the referee re-simulates every Nth robot episode (0: none; None: REFEREE_EVERY)
    compact: bool = True                   # robot runs stored compact, old ones compacted when reused (dataset/robot_store.py
                                           # compact_episode); False: raw LCM logs and ego.mp4 (--keep-raw-logs)


@dataclass
class TaskReport:
    task: str
    requested: dict = field(default_factory=lambda: {"robot": 0, "human": 0})
    ok: dict = field(default_factory=lambda: {"robot": 0, "human": 0})
    failed: dict = field(default_factory=lambda: {"robot": 0, "human": 0})     # kept out by the stage detectors
    errors: list = field(default_factory=list)                               # jobs that could not run
    frames: dict = field(default_factory=lambda: {"robot": 0, "human": 0})
    seconds: dict = field(default_factory=dict)                              # pipeline stage -> summed wall s
    failures: list = field(default_factory=list)                             # [(episode, reason)]
    datasets: dict = field(default_factory=dict)
    skipped: list = field(default_factory=list)                              # why a kind was not generated
    replay: dict = field(default_factory=dict)                               # re-execution check of robot episodes

    def yield_(self, kind: str) -> float | None:
        n = self.ok[kind] + self.failed[kind]
        return self.ok[kind] / n if n else None

    def as_dict(self) -> dict:
        return {"task": self.task, "requested": self.requested, "ok": self.ok, "failed": self.failed,
                "yield": {k: self.yield_(k) for k in ("robot", "human")}, "frames": self.frames,
                "seconds_per_stage": self.seconds, "errors": self.errors, "failures": self.failures,
                "datasets": self.datasets, "skipped": self.skipped, "replay": self.replay}


def resolve_fn(spec: str):
    mod, _, attr = spec.partition(":")
    return getattr(importlib.import_module(mod), attr)


def human_generator_missing(spec: str = HUMAN_FN) -> str | None:
    """Why the human generator cannot be used, or None when it can."""
    try:
        resolve_fn(spec)
    except (ImportError, AttributeError) as e:
        return (f"the human episode generator ({spec}) is not installed in this build ({type(e).__name__}: {e}); "
                "human episodes are skipped")
    return None


def human_styles(task: str, k: int | None) -> list[str]:
    styles = list(default_config().family(task).styles("generalized"))
    if k is None:
        return styles
    if not 1 <= k <= len(styles):
        raise ValueError(f"--human-styles must be 1..{len(styles)} for {task} (its non-held-out generalized styles)")
    return styles[:k]


def _refereed(plan: BuildPlan, i: int) -> bool:
    """Whether the referee re-simulates the plan's robot episode ``i`` (of each task)."""
    every = REFEREE_EVERY[plan.robot_path] if plan.referee_every is None else plan.referee_every
    return every > 0 and i % every == 0


def plan_jobs(plan: BuildPlan, task: str) -> tuple[list[RobotJob], list[HumanJob]]:
    root = Path(plan.out) / task / "episodes"
    base = plan.seed * 100_000
    robots = []
    for i in range(plan.robot_episodes):
        tier = plan.tiers[i % len(plan.tiers)]
        s = base + i
        robots.append(RobotJob(task, s, tier, (root / "robot" / f"{tier}-{s}").resolve(), path=plan.robot_path,
                               referee=_refereed(plan, i), compact=plan.compact))
    humans = []
    if plan.human_episodes:
        styles = human_styles(task, plan.human_styles)
        for j in range(plan.human_episodes):
            st, s = styles[j % len(styles)], base + HUMAN_SEED_OFFSET + j
            humans.append(HumanJob(task, st, s, (root / "human" / f"{st}-{s}").resolve(), plan.depth,
                                   plan.human_recording))
    return robots, humans


def run_job(fn_spec: str, job) -> EpisodeOutcome:
    """One job in a worker (module-level: picklable for process pools and Ray)."""
    done = load_outcome(job.out_dir)
    if done is not None:
        return done
    Path(job.out_dir).mkdir(parents=True, exist_ok=True)
    out = resolve_fn(fn_spec)(job)
    if not isinstance(out, EpisodeOutcome):
        raise TypeError(f"{fn_spec} returned {type(out).__name__}, not an EpisodeOutcome")
    if load_outcome(job.out_dir) is None:
        out.save(job.out_dir)
    return out


def _name(job) -> str:
    return Path(job.out_dir).name


def generate(plan: BuildPlan, jobs: list[tuple[str, object]], executor: str, workers: int,
             reports: dict[str, TaskReport]) -> dict[str, list[EpisodeOutcome]]:
    """Run (kind, job) pairs; finished ones are reused. Returns the outcomes per task."""
    from tqdm import tqdm

    outcomes: dict[str, list[EpisodeOutcome]] = {t: [] for t in reports}
    todo, bars = [], {}
    refreshed = {"robot": 0, "human": 0}
    refreshers = {}         # today's labels for finished episodes of the default jobs (others are not ours to redo)
    compacted = 0
    compact = None          # finished robot episodes stored the older way get compact (default jobs only)
    if plan.robot_fn == ROBOT_FN:
        from egohumanoid.dataset.robot_labels import refresh_labels
        from egohumanoid.dataset.robot_store import compact_episode
        refreshers["robot"] = refresh_labels
        compact = compact_episode if plan.compact else None
    if plan.human_fn == HUMAN_FN:
        refreshers["human"] = refresh_human_labels
    for kind, job in tqdm(jobs, desc="finished episodes (labels checked)", unit="episode", file=sys.stderr,
                          disable=None if len(jobs) > 50 else True, leave=False):
        done = load_outcome(job.out_dir)
        if done is not None:
            refresh = refreshers.get(kind)
            if refresh is not None:
                try:
                    refreshed[kind] += refresh(done)
                except (OSError, ValueError) as e:
                    reports[job.task].errors.append({"episode": f"{kind}/{_name(job)}",
                                                     "error": f"re-aligning its labels failed: {type(e).__name__}: {e}"})
                    continue
            if kind == "robot" and compact is not None:
                try:
                    now = compact(job.out_dir)
                except (OSError, ValueError) as e:   # the episode stands as it was (or as far as it got)
                    reports[job.task].errors.append({"episode": f"{kind}/{_name(job)}",
                                                     "error": f"compacting its run failed: {type(e).__name__}: {e}"})
                    now = load_outcome(job.out_dir)
                if now is not None:
                    compacted += now != done
                    done = now
            outcomes[job.task].append(done)
        else:
            todo.append((plan.robot_fn if kind == "robot" else plan.human_fn, job))
    for kind, n in refreshed.items():
        if n:
            print(f"dataset build: re-aligned the labels of {n} finished {kind} episodes (made by an older aligner)",
                  file=sys.stderr, flush=True)
    if compacted:
        print(f"dataset build: stored {compacted} finished robot episodes compact (their raw logs removed)",
              file=sys.stderr, flush=True)
    finished, totals = {}, {}
    for kind in ("robot", "human"):
        n = sum(1 for k, _ in jobs if k == kind)
        if n:
            reused = sum(1 for o in outcomes.values() for x in o if x.kind == kind)
            finished[kind], totals[kind] = reused, n
            bars[kind] = tqdm(total=n, initial=reused, desc=f"{kind} episodes", unit="episode", file=sys.stderr,
                              disable=None)
    if todo:
        with make_executor(executor, workers) as ex:
            for (fn, job), res, err in ex.map_unordered(run_job, todo):
                kind = "robot" if isinstance(job, RobotJob) else "human"
                if err is not None:      # the job could not run: reported by name, the others go on
                    reports[job.task].errors.append({"episode": f"{kind}/{_name(job)}", "error": f"{type(err).__name__}: {err}"})
                else:
                    outcomes[job.task].append(res)
                bars[kind].update()
                ok = sum(o.ok for o in outcomes[job.task] if o.kind == kind)
                bars[kind].set_postfix_str(f"{job.task}: {ok} kept")
                finished[kind] += 1
                if err is not None:        # said at once, bar or not (the summary keeps it too)
                    bars[kind].write(f"dataset build: {kind} {job.task}/{_name(job)}: error: {type(err).__name__}: "
                                     f"{str(err)[-600:]} [{finished[kind]}/{totals[kind]}]", file=sys.stderr)
                elif bars[kind].disable:   # no terminal: a line per episode instead of a bar
                    what = "kept" if res.ok else f"kept out ({res.reason})"
                    print(f"dataset build: {kind} {job.task}/{_name(job)}: {what} [{finished[kind]}/{totals[kind]}]",
                          file=sys.stderr, flush=True)
    for b in bars.values():
        b.close()
    return outcomes


def _frames(outcome: EpisodeOutcome, ep):
    """A frame provider: the outcome's video, one frame per step or indexed like its source video."""
    if outcome.video_path is None:
        raise FileNotFoundError(f"{outcome.aligned_path}: the episode has no video")
    v = VideoFrames(outcome.video_path, recording_t0_ns=0, fps=20.0)
    idx = step_frames(outcome, ep, len(v))
    return lambda: v.frames(idx)


def export(plan: BuildPlan, task: str, kind: str, outcomes: list[EpisodeOutcome], report: TaskReport) -> Path | None:
    """Write one LeRobot dataset from the kept episodes (skipped when the same set is already there)."""
    from tqdm import tqdm

    from egohumanoid.align.episode import AlignedEpisode, Flag
    kept = sorted((o for o in outcomes if o.ok and o.kind == kind and not replay_failed(o)), key=lambda o: o.trial_seed)
    out = Path(plan.out) / task / kind
    if not kept:
        return None
    # the episodes and their aligned files' contents: re-aligned labels are exported again
    manifest = {"format": plan.fmt, "episodes": [str(o.aligned_path) for o in kept],
                "sha1": [hashlib.sha1(Path(o.aligned_path).read_bytes()).hexdigest() for o in kept]}
    mpath = Path(plan.out) / task / f"{kind}.{EXPORT_MANIFEST}"
    if out.exists() and mpath.exists() and json.loads(mpath.read_text()) == manifest:
        return out
    instruction = default_config().task(task).instruction
    items = []
    for o in kept:
        ep = AlignedEpisode.load(o.aligned_path)
        tags = {"task_name": task, "scene_style": o.style, "operator_tier": o.tier, "trial_seed": o.trial_seed,
                **ep.meta.get("episode_tags", {})}   # what the episode adds (dataset ingest: its recording, view)
        perturbed = (ep.flags & np.uint8(Flag.PERTURBED)) != 0
        items.append(ExportItem(actions=ep.actions, task=instruction, source=kind, frames=_frames(o, ep),
                                name=Path(o.aligned_path).parent.name, tags=tags, perturbed=perturbed))
    t0, c0 = time.monotonic(), time.process_time()
    writer = write_lerobot_v3 if plan.fmt == "v3.0" else write_lerobot
    with tqdm(total=len(items), desc=f"export {task}/{kind} ({plan.fmt})", unit="episode", file=sys.stderr,
              disable=None) as bar:
        writer(items, out, force=True, progress=lambda e: bar.update())
    report.seconds[f"export_{kind}"] = report.seconds.get(f"export_{kind}", 0.0) + time.monotonic() - t0
    report.seconds[f"export_{kind}_cpu"] = report.seconds.get(f"export_{kind}_cpu", 0.0) + time.process_time() - c0
    mpath.write_text(json.dumps(manifest))
    return out


def replay_check(plan: BuildPlan, outcomes: dict, executor: str, workers: int, reports: dict) -> None:
    """Re-execute the first ``plan.replay_check`` kept robot episodes of each task; per task: how many
    reproduce their stage success, and the final pelvis distances."""
    from tqdm import tqdm

    todo = []
    for task, outs in outcomes.items():
        kept = sorted((o for o in outs if o.ok and o.kind == "robot"), key=lambda o: o.trial_seed)
        todo += [(str(Path(o.aligned_path).parent), not plan.compact)
                 for o in (kept if plan.replay_check < 0 else kept[:plan.replay_check])]
    results: dict[str, list] = {t: [] for t in outcomes}
    task_of = {str(Path(o.aligned_path).parent): t for t, outs in outcomes.items() for o in outs if o.ok}
    with tqdm(total=len(todo), desc="replay check", unit="episode", file=sys.stderr, disable=None) as bar, \
            make_executor(executor, workers) as ex:
        for (d, _), res, err in ex.map_unordered(_replay, todo):
            t = task_of[d]
            if err is not None:        # said at once (the summary keeps it too); the episode stays unchecked
                reports[t].errors.append({"episode": f"robot replay {Path(d).name}", "error": f"{type(err).__name__}: {err}"})
                bar.write(f"dataset build: replay check {t}/{Path(d).name}: error: {type(err).__name__}: "
                          f"{str(err)[-600:]}", file=sys.stderr)
            else:
                results[t].append(res)
            bar.update()
    for t, rs in results.items():
        if rs:
            dist = [r["final_base_distance_m"] for r in rs if r["final_base_distance_m"] is not None]
            reports[t].replay = {"episodes": len(rs), "reproduced": sum(r["reproduced"] for r in rs),
                                 "rate": sum(r["reproduced"] for r in rs) / len(rs),
                                 "kept_out": sum(not r["reproduced"] for r in rs),
                                 "final_base_distance_m_max": max(dist) if dist else None, "per_episode": rs}


def replay_failed(o: EpisodeOutcome) -> bool:
    """A robot episode whose open-loop re-execution (replay check) did not reproduce its stage success."""
    from egohumanoid.dataset.robot import REPLAY_FILE
    if o.kind != "robot" or o.aligned_path is None:
        return False
    f = Path(o.aligned_path).parent / REPLAY_FILE
    return f.exists() and not json.loads(f.read_text())["reproduced"]


def _replay(out_dir: str, keep_log: bool = False) -> dict:
    from egohumanoid.dataset.robot import replay_robot_episode
    return replay_robot_episode(Path(out_dir), keep_log=keep_log)


def tally(report: TaskReport, outcomes: list[EpisodeOutcome]) -> None:
    for o in outcomes:
        if o.ok:
            report.ok[o.kind] += 1
            report.frames[o.kind] += o.frames
        else:
            report.failed[o.kind] += 1
            report.failures.append({"episode": f"{o.kind}/{o.style}-{o.trial_seed}", "tier": o.tier, "reason": o.reason})
        for stage, s in o.seconds_per_stage.items():
            key = f"{o.kind}_{stage}"
            report.seconds[key] = report.seconds.get(key, 0.0) + float(s)


def build(plan: BuildPlan, executor: str = "local", workers: int = 1) -> dict[str, TaskReport]:
    """Generate, score, align and export every task of the plan; returns a report per task."""
    from egohumanoid.demos.teleop import get_tier
    from egohumanoid.tasks.oracle import ORACLES
    for t in plan.tiers:
        get_tier(t)
    if plan.robot_path not in ROBOT_PATHS:
        raise ValueError(f"robot path must be one of {', '.join(ROBOT_PATHS)}, got {plan.robot_path!r}")
    if plan.fmt not in ("v2.1", "v3.0"):
        raise ValueError(f"--format must be v2.1 or v3.0, got {plan.fmt!r}")
    reports = {t: TaskReport(t) for t in plan.tasks}
    human_missing = human_generator_missing(plan.human_fn) if plan.human_episodes else None
    jobs: list[tuple[str, object]] = []
    for task in plan.tasks:
        robots, humans = plan_jobs(plan, task)
        r = reports[task]
        r.requested = {"robot": len(robots), "human": len(humans)}
        if robots and task not in ORACLES and plan.robot_fn == ROBOT_FN:
            r.skipped.append(f"robot: no task oracle for {task} yet (tasks.oracle ORACLES: {', '.join(ORACLES)}), "
                             "so no teleoperator")
            robots = []
        if humans and human_missing:
            r.skipped.append(f"human: {human_missing}")
            humans = []
        jobs += [("robot", j) for j in robots] + [("human", j) for j in humans]
    for r in reports.values():
        for s in r.skipped:
            print(f"dataset build: {r.task}: {s}", file=sys.stderr)
    outcomes = generate(plan, jobs, executor, workers, reports)
    if plan.replay_check:
        replay_check(plan, outcomes, executor, workers, reports)
    for task in plan.tasks:
        r = reports[task]
        tally(r, outcomes[task])
        for kind in ("robot", "human"):
            try:
                path = export(plan, task, kind, outcomes[task], r)
            except Exception as e:       # one dataset failing must not lose the others
                r.errors.append({"episode": f"export {kind}", "error": f"{type(e).__name__}: {e}"})
                continue
            if path is not None:
                r.datasets[kind] = str(path)
        if plan.plot and r.datasets:
            try:
                t0 = time.monotonic()
                r.datasets["plot"] = str(plot_dataset(Path(plan.out) / task / "dataset.png", task, outcomes[task]))
                r.seconds["plot"] = time.monotonic() - t0
            except Exception as e:       # noqa: BLE001 - the datasets stand without their picture
                r.errors.append({"episode": "plot", "error": f"{type(e).__name__}: {e}"})
    return reports
