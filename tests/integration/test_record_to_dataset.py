"""Across the issues: a run recorded by the closed loop (issue 3) goes through action alignment
(issue 4) and comes back as the actions that were commanded, then exports to LeRobot.

A replay file commands, at 20 Hz: rest, walk forward, turn left in place, move the left wrist
+5 cm along its x, close the left hand. The recorded robot states and commands are aligned with
`align_robot_episode` and compared with what was commanded.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from egohumanoid import spec
from egohumanoid.deploy.launcher import Launcher

pytestmark = pytest.mark.integration

RATE = 20
SEGMENTS = [  # (seconds, what)
    (1.0, "rest"),
    (2.5, "walk"),
    (2.5, "turn"),
    (1.0, "rest"),
    (1.0, "reach"),
    (1.0, "grasp"),
    (1.0, "rest"),
]


def _commanded() -> tuple[np.ndarray, np.ndarray]:
    rows, labels = [], []
    grip = 0.0
    for seconds, what in SEGMENTS:
        n = int(seconds * RATE)
        a = np.zeros((n, spec.ACTION_DIM), np.float32)
        if what == "walk":
            a[:, spec.LOCOMOTION.start] = 1
        elif what == "turn":
            a[:, spec.LOCOMOTION.start + 2] = 1
        elif what == "reach":
            a[:, spec.LEFT_WRIST.start] = 0.05 / n
        elif what == "grasp":
            grip = 1.0
        a[:, spec.GRIPPER.start] = grip
        rows.append(a)
        labels += [what] * n
    return np.concatenate(rows), np.array(labels)


def _run(spec_, timeout_s: float = 120.0) -> None:
    import time

    with Launcher(spec_) as la:
        la.start()
        t0 = time.monotonic()
        while not la.sim_done():
            la.check()
            assert time.monotonic() - t0 < timeout_s, "simulator not done in time"
            time.sleep(0.05)


def test_recorded_run_aligns_back_to_the_commanded_actions(run_spec, tmp_path):
    from egohumanoid.align import align_robot_episode
    from egohumanoid.cli import main as cli_main

    actions, labels = _commanded()
    path = tmp_path / "commands.npy"
    np.save(path, actions)
    run = run_spec(policy=f"replay:{path}", lockstep=True, duration_s=len(actions) / RATE + 1.0)
    _run(run)

    ep = align_robot_episode(run.run_dir, channel_suffix=run.suffix)
    assert ep.source == "robot" and ep.actions.shape[1] == spec.ACTION_DIM
    # Steps of the recording that fall inside each commanded segment, away from its edges (the
    # robot's base and arms lag the commands by a few hundred ms).
    t_cmd = ep.timestamps_s - ep.timestamps_s[0]
    bins = ep.actions[:, spec.LOCOMOTION]
    start = 0.0
    for seconds, what in SEGMENTS:
        inside = (t_cmd > start + 0.6) & (t_cmd < start + seconds - 0.2)
        start += seconds
        if not inside.any():
            continue
        want = {"walk": (1, 0, 0), "turn": (0, 0, 1)}.get(what, (0, 0, 0))
        agree = np.mean(np.all(bins[inside] == np.array(want), axis=1))
        assert agree >= 0.9, f"{what}: bins {want} on {agree:.0%} of its steps"
    # Gripper closed at the end; the left wrist moved ~5 cm in its own frame, the right did not.
    assert ep.actions[-5:, spec.GRIPPER.start].min() == 1
    left = ep.wrist_poses[:, 0]
    moved = np.linalg.inv(left[0]) @ left[-1]
    assert moved[0, 3] == pytest.approx(0.05, abs=0.01), moved[:3, 3]
    right = ep.wrist_poses[:, 1]
    assert np.linalg.norm(right[-1, :3, 3] - right[0, :3, 3]) < 0.01

    out = tmp_path / "aligned"
    assert cli_main(["align", "actions", str(run.run_dir), "--out", str(out), "--jobs", "1"]) == 0
    ds = tmp_path / "dataset"
    assert cli_main(["export", "lerobot", str(out), "--out", str(ds), "--task", "walk, turn, reach, grasp"]) == 0
    info = json.loads((ds / "meta" / "info.json").read_text())
    assert info["total_episodes"] == 1 and info["total_frames"] == len(ep)
