"""``egohumanoid teleop --robot sim --out DIR``: teleoperate the robot from PICO controllers
(capture/teleop.py's mapping), recorded as robot episodes.

``--robot sim``: the MuJoCo fake G1 and the C++ controller in this process, in lock-step
(deploy/inproc.py), for ``--duration`` seconds of sim time; the run (``DIR/run``: ``lcm.log``,
``report.json``) is what ``align actions`` and ``dataset``/export read as a robot episode, and each
span the operator closed with A (save) is also written aligned as ``DIR/episodes/episode_NNNN.npz``
(B discards the span; what follows the last A or B is not kept). The operator sees the head camera
in ``DIR/preview.png`` (``--preview``), replaced once a second. Lock-step runs as fast as the CPU
allows, not in real time: it is for scripted sessions (``--source sim:static,controls=FILE``); a
person in a real headset drives the real-time stack: ``EGOHUMANOID_CAPTURE_SOURCE=xrt egohumanoid
run --policy python:egohumanoid.capture.teleop:from_env``. ``--robot dds`` runs the same session
through ``egohumanoid run --robot dds --lockstep`` (controller, ``ego_dds_bridge`` with its safety
unchanged, the DDS fake G1). See docs/capture.md.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np


def add_arguments(p) -> None:
    p.add_argument(
        "--robot",
        choices=("sim", "dds"),
        default="sim",
        help="sim: the MuJoCo fake G1 in this process; dds: through ego_dds_bridge (egohumanoid run --robot dds: "
        "the DDS fake G1, or the real one per --bridge-config), in a private network namespace",
    )
    p.add_argument("--bridge-config", default=None, help="with --robot dds: the bridge's YAML (config/dds_bridge.yaml)")
    p.add_argument("--source", default="xrt", help="xrt (the PICO SDK) or sim:... (e.g. sim:static,controls=FILE.yaml)")
    p.add_argument("--out", required=True, help="session folder (run/, episodes/, marks.jsonl, preview.png)")
    p.add_argument("--duration", type=float, required=True, help="session length [s of sim time]")
    p.add_argument("--scene", default="empty", help="sim scene (as egohumanoid run --scene)")
    p.add_argument("--preview", action="store_true", help="render the head camera to OUT/preview.png once a second")


def split_episodes(ep, marks: list[dict]) -> list[tuple[str, object]]:
    """Cut the aligned session at the A / B marks: [(kind, episode)] with kind 'save' or 'discard'."""
    from egohumanoid.align.episode import AlignedEpisode, Flag

    out = []
    t = ep.timestamps_s
    start = t[0]
    for m in sorted(marks, key=lambda m: m["t_us"]):
        end = m["t_us"] * 1e-6
        sel = np.flatnonzero((t >= start) & (t < end))
        start = end
        if len(sel) < 2:
            continue
        a, b = sel[0], sel[-1] + 1
        actions = ep.actions[a:b].copy()
        actions[-1, list(range(12)) + [17]] = 0.0  # no next pose inside the episode
        flags = ep.flags[a:b].copy()
        flags[-1] |= np.uint8(Flag.FINAL_STEP)
        opt = {
            k: getattr(ep, k)[a:b] for k in ("velocities", "grasp_signal", "base_poses") if getattr(ep, k) is not None
        }
        out.append(
            (
                m["kind"],
                AlignedEpisode(
                    actions=actions,
                    timestamps_s=t[a:b],
                    frame_index=ep.frame_index[a:b],
                    wrist_poses=ep.wrist_poses[a:b],
                    flags=flags,
                    source="robot",
                    meta={**ep.meta, "teleop_span_s": [float(t[a]), float(t[b - 1])]},
                    **opt,
                ),
            )
        )
    return out


def main(args) -> int:
    from egohumanoid.capture.teleop import MARKS_ENV, PREVIEW_ENV, SOURCE_ENV
    from egohumanoid.deploy import netns
    from egohumanoid.deploy.inproc import run_inproc

    if args.robot == "dds" and (rc := netns.cli_enter()) is not None:  # LCM between the processes: a private loopback
        return rc

    if not args.source.startswith("sim:"):
        print(
            "egohumanoid teleop: --robot sim runs in lock-step (faster than real time) and takes a sim: source; "
            f"with a headset, run the real-time stack: {SOURCE_ENV}=xrt egohumanoid run --policy "
            "python:egohumanoid.capture.teleop:from_env",
            file=sys.stderr,
        )
        return 2
    from egohumanoid.capture.source import open_source

    try:
        open_source(args.source)  # the spec's errors here, in one line, before a run starts
    except ValueError as e:
        print(f"egohumanoid teleop: {e}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    marks = out / "marks.jsonl"
    marks.write_text("")
    env = {SOURCE_ENV: args.source, MARKS_ENV: str(marks)}
    if args.preview:
        env[PREVIEW_ENV] = str(out / "preview.png")
    policy = "python:egohumanoid.capture.teleop:from_env"
    if args.robot == "sim":
        # the head camera is always rendered and logged: the episodes are training data (dataset ingest)
        report = run_inproc(out / "run", args.scene, policy, args.duration, env=env, render=True)
    else:  # the launcher's processes (controller, bridge, DDS fake G1, policy client) inherit the environment
        import argparse
        import os

        from egohumanoid.deploy import run_cli

        rp = argparse.ArgumentParser()
        run_cli.add_arguments(rp)
        argv = ["--robot", "dds", "--lockstep", "--policy", policy, "--duration", str(args.duration)]
        argv += ["--record", str(out / "run"), "--scene", args.scene, "--no-plot", "--no-netns"]
        if args.bridge_config:
            argv += ["--bridge-config", args.bridge_config]
        os.environ.update(env)
        rc = run_cli.main(rp.parse_args(argv))
        if rc != 0:
            print(f"egohumanoid teleop: the run failed (exit {rc}); see {out / 'run'}", file=sys.stderr)
            return rc
        report = json.loads((out / "run" / "report.json").read_text())
    from egohumanoid.align.actions import align_robot_episode

    ep = align_robot_episode(out / "run")
    kept = []
    (out / "episodes").mkdir(exist_ok=True)
    for kind, e in split_episodes(ep, [json.loads(x) for x in marks.read_text().splitlines() if x.strip()]):
        if kind == "save":
            p = e.save(out / "episodes" / f"episode_{len(kept):04d}.npz")
            kept.append({"path": str(p), "steps": len(e), "span_s": e.meta["teleop_span_s"]})
    summary = {
        "report": str(out / "run" / "report.json"),
        "episodes": kept,
        "mode_changes": report.get("mode_changes", []),
    }
    (out / "session.json").write_text(json.dumps(summary, indent=1))
    print(f"teleop: {len(kept)} episode(s) saved in {out / 'episodes'}; the whole session in {out / 'run'}")
    return 0
