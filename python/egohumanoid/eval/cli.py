"""``egohumanoid eval``: N trials of one or more policies on a task, on the same starts.

    egohumanoid eval --task pillow_placement --scene lab --policy oracle --policy zero \\
        --trials 20 --seed 0 --workers 2 --video 2 --out runs/eval-pillow

Outputs in --out: trials.jsonl (one record per trial, appended as trials finish: an interrupted
eval run again with the same arguments resumes), results.json, results.png, videos/*.mp4 (first K
trials of each policy: head | third-person camera), runs/<policy>/<trial>/ (the trials' logs).
``--policy``: ``oracle`` (the task's privileged scripted policy), ``zero`` (all-zero actions) or
any ``egohumanoid run`` policy spec (scripted:, replay:, python:, vla:, openpi:); LABEL=SPEC names one.
``--path``: inproc (default; one process per trial: sim, C++ controller through the C ABI, policy) or
lcm (the deployment stack's processes over LCM); both give the same trials.
Exit status: 0 done, 1 some trials errored (a process died: counted as failed trials, and run
again on a resume), 2 bad arguments, 130 interrupted (resume by running the same command again).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time
from pathlib import Path

from egohumanoid.config import ConfigError
from egohumanoid.deploy.launcher import absolute_policy_spec
from egohumanoid.deploy.run_cli import check_policy
from egohumanoid.deploy.settings import DEPLOY_FILE, chunk_every_for
from egohumanoid.eval.runner import (
    TRIALS_FILE,
    EvalPlan,
    Runner,
    append_record,
    check_identity,
    pending_jobs,
    read_records,
    rewrite_records,
)
from egohumanoid.eval.seeds import check_disjoint
from egohumanoid.eval.starts import explicit_starts, trial_starts
from egohumanoid.eval.trial import DEFAULT_PATH, PATHS
from egohumanoid.paths import CONFIG_DIR
from egohumanoid.tasks.config import FAMILIES, TASKS, check_task, default_config

ALIASES = {"oracle": "python:egohumanoid.tasks.oracle:from_env", "zero": "python:egohumanoid.tasks.oracle:ZeroPolicy"}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--task", required=True, help=f"one of {', '.join(TASKS)}")
    p.add_argument(
        "--scene",
        default="lab",
        choices=FAMILIES,
        help="scene family: lab, generalized (non-held-out styles) or heldout (evaluation-only styles)",
    )
    p.add_argument(
        "--policy",
        action="append",
        required=True,
        metavar="[LABEL=]SPEC",
        help="oracle, zero, or an `egohumanoid run` policy spec; repeat to compare on the same starts",
    )
    p.add_argument("--trials", type=int, default=20, help="trials per policy")
    p.add_argument("--seed", type=int, default=0, help="seeds the list of initial states (same seed, same starts)")
    p.add_argument(
        "--trial-seeds",
        default=None,
        metavar="LIST",
        help="run on these starts instead (comma-separated SEED or STYLE:SEED, e.g. the trial seeds of "
        "recorded demonstrations); --trials is then their count",
    )
    p.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1), help="trials run in parallel")
    p.add_argument("--video", type=int, default=0, metavar="K", help="mp4 of the first K trials of each policy")
    p.add_argument("--out", type=Path, required=True, help="output folder (resumes an eval already there)")
    p.add_argument("--prompt", default=None, help="instruction for the policy (default: the task's, config/tasks.yaml)")
    p.add_argument(
        "--time-limit",
        type=float,
        default=None,
        help="simulated seconds per trial (default: the task's time_limit_s in config/tasks.yaml)",
    )
    p.add_argument(
        "--path",
        choices=PATHS,
        default=DEFAULT_PATH,
        help="how trials run: inproc (default: sim, C++ controller and policy in one process per trial, "
        "deploy/inproc.py) or lcm (the controller, sim and policy client as processes over LCM, the "
        "deployment path); both give the same trials",
    )
    p.add_argument(
        "--chunk-every",
        type=int,
        default=None,
        metavar="N",
        help="every policy infers on every Nth camera frame (default: a checkpoint's own deploy.json, "
        "else config/policy.yaml's client.chunk_every_n_frames); the controller's chunk timeout is raised to match",
    )
    p.add_argument(
        "--no-netns",
        action="store_true",
        help="run trials in this network namespace (each keeps its own LCM port and suffix)",
    )
    p.add_argument(
        "--allow-training-starts",
        action="store_true",
        help="evaluate learned policies on starts they were trained or selected on (the overfit check); "
        "without it such an evaluation is refused (eval/seeds.py)",
    )
    p.add_argument("--json", action="store_true", help="print results.json on stdout")


def resolve_policies(items: list[str], task: str) -> list[tuple[str, str]]:
    """``[LABEL=]SPEC`` items -> (label, spec) with aliases expanded and specs checked now."""
    from egohumanoid.tasks.oracle import ORACLES

    out: list[tuple[str, str]] = []
    for it in items:
        label, sep, spec = it.partition("=")
        if not sep or ":" in label:
            label, spec = it, it
        if not label.replace("_", "").replace("-", "").isalnum():  # a folder and file name part
            label = "".join(c if c.isalnum() or c in "_-" else "_" for c in label).strip("_")[-60:]
        if label in [lab for lab, _ in out]:
            raise ValueError(f"--policy {label} given twice (name them LABEL=SPEC)")
        spec = ALIASES.get(spec, spec)
        if spec == ALIASES["oracle"]:
            if task not in ORACLES:
                raise ValueError(f"no oracle for task '{task}' yet (oracles: {', '.join(ORACLES)})")
        else:
            check_policy(spec, CONFIG_DIR / "controller.yaml")
        out.append((label, absolute_policy_spec(spec)))
    return out


def _summary_line(recs: dict[str, list[dict]]) -> str:
    return " | ".join(
        f"{lab} {sum(r['success'] for r in rs)}/{len(rs)}"
        + (f" ({100 * sum(r['success'] for r in rs) / len(rs):.0f}%)" if rs else "")
        for lab, rs in recs.items()
    )


def _check_build(path: str) -> None:
    """The C++ build the trials need, before any trial starts (without it every trial would error):
    the shared library for ``inproc`` (the controller in the worker), the controller binary for ``lcm``.
    Raises NativeLibraryMissing (an ImportError) or FileNotFoundError saying what to build."""
    if path == "inproc":
        from egohumanoid.native import _lib

        _lib.lib()
    else:
        from egohumanoid.paths import build_binary

        build_binary("ego_controller")


def main(args: argparse.Namespace) -> int:
    from egohumanoid.eval.report import write_outputs

    try:
        check_task(args.task)
        if args.trials < 1 or args.workers < 1 or args.video < 0:
            raise ValueError("--trials and --workers must be >= 1, --video >= 0")
        _check_build(args.path)
        if args.chunk_every is not None and args.chunk_every < 1:
            raise ValueError(f"--chunk-every must be >= 1 (camera frames per inference), got {args.chunk_every}")
        if args.time_limit is not None and not args.time_limit > 0:
            raise ValueError(f"--time-limit must be > 0 s, got {args.time_limit}")
        cfg = default_config()
        policies = resolve_policies(args.policy, args.task)
        if args.trial_seeds:
            starts = explicit_starts(args.task, args.scene, args.trial_seeds.split(","), cfg)
        else:
            starts = trial_starts(args.task, args.scene, args.seed, args.trials, cfg)
        check_disjoint(policies, starts, args.allow_training_starts)
        every = {}
        for label, spec in policies:
            every[label], source = chunk_every_for(spec, args.chunk_every)
            if source.endswith(DEPLOY_FILE):
                print(
                    f"egohumanoid eval: {label} infers on every {every[label]} frame(s), from {source}", file=sys.stderr
                )
        plan = EvalPlan(
            args.task,
            args.scene,
            args.seed,
            policies,
            starts,
            args.out.resolve(),
            args.prompt if args.prompt is not None else cfg.task(args.task).instruction,
            args.time_limit or cfg.task(args.task).time_limit_s,
            args.video,
            args.workers,
            not args.no_netns,
            args.path,
            every,
        )
        check_identity(plan)
    except (ConfigError, ValueError, FileNotFoundError, ImportError) as e:
        print(f"egohumanoid eval: {e}", file=sys.stderr)
        return 2
    path = plan.out / TRIALS_FILE
    records = read_records(path)
    errored = [r for r in records if r.get("error")]
    records = [r for r in records if not r.get("error")]
    rewrite_records(path, records)  # drops a torn last line (and errored trials, run again) before appending
    jobs = pending_jobs(plan, records)
    by_pol = {lab: [r for r in records if r["policy_label"] == lab] for lab, _ in policies}
    if records or errored:
        print(
            f"egohumanoid eval: resuming {plan.out}: {len(records)} trials done, {len(jobs)} to run"
            + (f" ({len(errored)} that errored run again)" if errored else ""),
            file=sys.stderr,
        )
    from tqdm import tqdm

    bar = tqdm(total=len(jobs), unit="trial", file=sys.stderr, disable=not sys.stderr.isatty(), mininterval=0.5)
    bar.set_postfix_str(_summary_line(by_pol))

    def on_record(rec: dict) -> None:
        append_record(path, rec)
        records.append(rec)
        by_pol.setdefault(rec["policy_label"], []).append(rec)
        bar.update(1)
        bar.set_postfix_str(_summary_line(by_pol))
        if not sys.stderr.isatty():
            why = (
                ""
                if rec["success"]
                else f" ({rec['ended']}: {(rec.get('failure') or {}).get('reason', rec.get('error'))})"
            )
            print(
                f"eval: {rec['policy_label']} trial {rec['index']} {rec['style']} score {rec['score']:.2f}{why}; "
                f"{_summary_line(by_pol)}",
                file=sys.stderr,
            )

    def _term(signum, frame):  # noqa: ARG001
        raise KeyboardInterrupt

    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _term)
    rc, t0 = 0, time.monotonic()
    try:
        Runner(plan, on_record).run(jobs)
    except KeyboardInterrupt:
        print(
            f"egohumanoid eval: interrupted; run the same command again to resume ({len(records)} trials kept)",
            file=sys.stderr,
        )
        rc = 130
    finally:
        bar.close()
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)
    ident = json.loads((plan.out / "eval.json").read_text())
    res = write_outputs(plan.out, ident, policies, records, starts)
    if rc == 0 and any(p["errors"] for p in res["policies"]):
        rc = 1
    if args.json:
        print(json.dumps(res))
    else:
        print(format_results(res, time.monotonic() - t0, len(jobs)))
    return rc


def format_results(res: dict, wall_s: float, ran: int) -> str:
    lines = [f"eval {res['task']} ({res['scene']}, seed {res['seed']}): {ran} trials run in {wall_s:.0f} s"]
    for p in res["policies"]:
        st = ", ".join(f"{s['name']} {s['rate']:.2f}" for s in p["stages"])
        lo, hi = p["success"]["ci95"]
        lines.append(
            f"  {p['label']}: success {p['success']['k']}/{p['trials']} [{lo:.2f}, {hi:.2f}], "
            f"Average Score {p['average_score']['value']:.2f}; stages {st}"
            + (f"; {p['errors']} errored" if p["errors"] else "")
        )
    lines.append("  -> results.json, results.png" + (", videos/" if any(p["videos"] for p in res["policies"]) else ""))
    return "\n".join(lines)
