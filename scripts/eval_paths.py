#!/usr/bin/env python3
"""Where the robot went in an evaluation's trials: the walk, against where the goal was.

    .venv/bin/python scripts/eval_paths.py LABEL=EVAL_DIR [LABEL=EVAL_DIR ...] [--site NAME] [--json OUT]

For every trial of each ``egohumanoid eval`` output folder (its ``trials.jsonl``, each trial's scene
file and ``trajectory.npy``, 50 Hz): the goal site's position in the robot's start frame (default:
the scene's first site named ``*_front``, where the task's first stage stops: ``bed_front``,
``bin_front``, ...), the base's displacement at the end of the trial in that frame, the path length
walked, when the base first and last moved (speed > 0.05 m/s), and how far from the goal it ended.
Per folder: medians, the cosine between displacement and goal direction (does it walk towards the
goal?), the correlation of the goal's and the displacement's lateral components (does it steer to
where the goal is, or walk one memorised path?), and how many trials walked more than 1 m.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

MOVING_M_S = 0.05  # base speed above which it counts as walking [m/s]


def scene_goal(scene_file: str | Path, site: str | None) -> tuple[np.ndarray, np.ndarray, str]:
    """(robot start (x, y, yaw), goal site xy, the site's name) of a trial's scene file."""
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(scene_file))
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    meta = None
    for i in range(m.ntext):
        if mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_TEXT, i) == "ego_scene":
            raw = bytes(m.text_data[m.text_adr[i] : m.text_adr[i] + m.text_size[i]])
            meta = json.loads(raw.decode().rstrip("\x00"))
    if meta is None or "robot_start" not in meta:
        raise ValueError(f"{scene_file}: not a task scene (no ego_scene metadata with robot_start)")
    names = [m.site(i).name for i in range(m.nsite)]
    name = site or next((n for n in names if n.endswith("_front")), None)
    if name not in names:
        raise ValueError(f"{scene_file}: no site {name or '*_front'} (sites: {', '.join(names)}); give --site")
    return np.asarray(meta["robot_start"], float), d.site_xpos[names.index(name)][:2].copy(), name


def trial_path(record: dict, site: str | None) -> dict:
    start, goal, name = scene_goal(record["scene_file"], site)
    tr = np.load(Path(record["run_dir"]) / "trajectory.npy")
    t, xy = tr[:, 0] - tr[0, 0], tr[:, 1:3]
    c, s = np.cos(start[2]), np.sin(start[2])
    to_start = np.array([[c, s], [-s, c]])  # world -> start frame (x forward, y left)
    step = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    speed = step / np.maximum(np.diff(t), 1e-9)
    moving = np.flatnonzero(speed > MOVING_M_S)
    end = np.asarray(record["final_base"][:2], float)
    return {
        "index": record["index"],
        "style": record["style"],
        "success": bool(record["success"]),
        "ended": record["ended"],
        "site": name,
        "goal_in_start_frame": (to_start @ (goal - start[:2])).tolist(),
        "displacement_in_start_frame": (to_start @ (end - start[:2])).tolist(),
        "path_m": float(step.sum()),
        "first_move_s": float(t[moving[0]]) if len(moving) else None,
        "last_move_s": float(t[moving[-1] + 1]) if len(moving) else None,
        "end_to_goal_m": float(np.linalg.norm(goal - end)),
        "start_to_goal_m": float(np.linalg.norm(goal - start[:2])),
        "t_end_s": float(record["t_end_s"]),
    }


def summarize(trials: list[dict]) -> dict:
    g = np.array([r["goal_in_start_frame"] for r in trials])
    d = np.array([r["displacement_in_start_frame"] for r in trials])
    walked = np.linalg.norm(d, axis=1)
    cos = np.sum(d * g, axis=1) / np.maximum(walked * np.linalg.norm(g, axis=1), 1e-9)
    cos = np.where(walked > 0.05, cos, np.nan)  # no direction without a walk
    lateral = float(np.corrcoef(g[:, 1], d[:, 1])[0, 1]) if len(trials) > 2 and d[:, 1].std() > 1e-6 else None
    first = [r["first_move_s"] for r in trials if r["first_move_s"] is not None]
    last = [r["last_move_s"] for r in trials if r["last_move_s"] is not None]
    return {
        "trials": len(trials),
        "success": int(sum(r["success"] for r in trials)),
        "start_to_goal_m_median": float(np.median([r["start_to_goal_m"] for r in trials])),
        "end_to_goal_m_median": float(np.median([r["end_to_goal_m"] for r in trials])),
        "path_m_median": float(np.median([r["path_m"] for r in trials])),
        "walked_over_1m": int(sum(r["path_m"] > 1.0 for r in trials)),
        "heading_cos_median": None if np.isnan(cos).all() else float(np.nanmedian(cos)),
        "lateral_correlation": lateral,
        "first_move_s_median": float(np.median(first)) if first else None,
        "last_move_s_median": float(np.median(last)) if last else None,
        "t_end_s_median": float(np.median([r["t_end_s"] for r in trials])),
    }


def analyse(eval_dir: Path, site: str | None = None) -> dict:
    p = Path(eval_dir) / "trials.jsonl"
    if not p.exists():
        raise FileNotFoundError(f"{p}: not an eval output folder (egohumanoid eval --out)")
    records = [json.loads(line) for line in p.read_text().splitlines() if line.strip()]
    trials = [trial_path(r, site) for r in records if not r.get("error")]
    if not trials:
        raise ValueError(f"{eval_dir}: no finished trial")
    return {"eval_dir": str(eval_dir), "summary": summarize(trials), "trials": trials}


def _fmt(x, spec=".2f") -> str:
    return "-" if x is None else format(x, spec)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("evals", nargs="+", help="LABEL=EVAL_DIR (an egohumanoid eval --out folder)")
    ap.add_argument("--site", default=None, help="the goal site (default: the scene's first *_front site)")
    ap.add_argument("--json", type=Path, default=None, help="write every trial and summary here")
    a = ap.parse_args(argv)
    out = {}
    for item in a.evals:
        label, sep, d = item.partition("=")
        if not sep or not label or not d:
            print(f"eval_paths: '{item}' is not LABEL=EVAL_DIR", file=sys.stderr)
            return 2
        try:
            out[label] = analyse(Path(d), a.site)
        except (OSError, ValueError) as e:
            print(f"eval_paths: {label}: {e}", file=sys.stderr)
            return 1
    print(
        "| eval | success | start->goal | path walked | walked > 1 m | end->goal | heading cos | lateral corr | first / last move | trial end |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for label, r in out.items():
        s = r["summary"]
        print(
            f"| {label} | {s['success']}/{s['trials']} | {s['start_to_goal_m_median']:.2f} m | {s['path_m_median']:.2f} m | "
            f"{s['walked_over_1m']}/{s['trials']} | {s['end_to_goal_m_median']:.2f} m | {_fmt(s['heading_cos_median'])} | "
            f"{_fmt(s['lateral_correlation'])} | {_fmt(s['first_move_s_median'], '.1f')} / {_fmt(s['last_move_s_median'], '.1f')} s | "
            f"{s['t_end_s_median']:.1f} s |"
        )
    if a.json:
        a.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
