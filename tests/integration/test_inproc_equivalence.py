"""The in-process lock-step path (deploy/inproc.py: SimNode + the C ABI controller + the policy in one
process) and the multi-process LCM path (``egohumanoid run --lockstep``: ego_controller, the sim node,
the policy client, the recorder) make the same episode: the same joint and locomotion commands, robot
states (base poses), action chunks, trajectory, final object and base poses, stage results, and the
same aligned labels.

Exactly, not within a tolerance: everything LCM carries on this path is lossless (doubles, the policy's
float32 chunk and float32 step period, which the in-process path hands over as float32 too, the image
bytes), and both are lock-step, so nothing depends on the wall clock. The episode: the proficient
simulated teleoperator in a Pillow Placement lab scene, with the dataset's monitor and a 3 s time limit,
so the monitor ends both runs early (a failed trial: its result must agree too).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.integration, pytest.mark.slow]

TASK, SEED, TIER = "pillow_placement", 0, "proficient"
LIMIT_S, DURATION_S = 3.0, 5.0


def _messages(run: Path, key: str) -> dict:
    """Messages of one kind in the run's log by their own timestamp (the first copy of a re-sent one)."""
    from egohumanoid.transport.channels import message_type
    from egohumanoid.transport.log import detect_suffix, iter_events

    events = list(iter_events(run / "lcm.log"))
    from egohumanoid.transport.channels import Channels

    name = Channels(detect_suffix({e[1] for e in events}, "robot_state", str(run))).all()[key]
    T = message_type(key)
    out = {}
    for _, ch, _, data in events:
        if ch == name:
            m = T.decode(data)
            out.setdefault(int(m.obs_timestamp_us if key == "action_chunk" else m.timestamp_us), m)
    return out


FIELDS = {
    "joint_command": ("seq", "q", "dq", "kp", "kd", "hand_q", "hand_kp", "hand_kd"),
    "locomotion_command": ("seq", "vx", "vy", "yaw_rate", "base_height"),
    "robot_state": ("q", "dq", "tau", "hand_q", "hand_dq", "base_pos", "base_quat", "base_lin_vel", "base_ang_vel"),
    "action_chunk": ("seq", "step_period_s", "num_steps", "action_dim", "actions"),
    "camera_rgb": ("seq", "width", "height", "data"),
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory, lcm_netns, controller_bin):  # noqa: ARG001 - the LCM run needs both
    from egohumanoid.dataset.robot import DEMO_MONITOR, TELEOP_POLICY, record_run
    from egohumanoid.demos.teleop import TELEOP_ENV
    from egohumanoid.deploy.inproc import run_inproc
    from egohumanoid.tasks.oracle_steps import SCENE_ENV
    from egohumanoid.tasks.scene import write_task_scene

    d = tmp_path_factory.mktemp("inproc_equivalence")
    scene = write_task_scene(d, TASK, "lab", SEED)
    mon = [f"time_limit_s={LIMIT_S:g}", "tail_s=1.25"]
    env = {TELEOP_ENV: f"{TIER}:{SEED}"}
    record_run(scene, d / "lcm", TELEOP_POLICY, DURATION_S, env, monitor_args=mon)
    run_inproc(
        d / "inproc",
        f"file:{scene}",
        TELEOP_POLICY,
        DURATION_S,
        env={SCENE_ENV: str(scene), **env},
        monitor=DEMO_MONITOR,
        monitor_args=mon,
    )
    return d / "lcm", d / "inproc"


@pytest.mark.parametrize("key", sorted(FIELDS))
def test_same_messages(runs, key):
    a, b = (_messages(r, key) for r in runs)
    assert len(a) > 0 and sorted(a) == sorted(b), f"{key}: other timestamps ({len(a)} against {len(b)})"
    for t in a:
        for f in FIELDS[key]:
            x, y = getattr(a[t], f), getattr(b[t], f)
            assert np.array_equal(np.asarray(x), np.asarray(y)), f"{key} at t={t} us: {f} differs"


def test_same_poses_stages_and_trajectory(runs):
    a, b = (json.loads((r / "sim_summary.json").read_text()) for r in runs)
    for k in (
        "steps",
        "camera_frames",
        "final_base",
        "final_wrists_base",
        "objects_world",
        "grasp_events",
        "holding",
        "joint_commands",
        "locomotion_commands",
        "rejected_total",
        "chunks_seen",
    ):
        assert a[k] == b[k], k
    assert a["monitor"] == b["monitor"]
    assert a["monitor"]["stopped_run"] and a["monitor"]["ended"] is not None  # the monitor ended both runs
    assert a["lockstep_waits"]["command_timeouts"] == b["lockstep_waits"]["command_timeouts"] == 0
    assert np.array_equal(np.load(runs[0] / "trajectory.npy"), np.load(runs[1] / "trajectory.npy"))


def test_same_aligned_labels_and_referee(runs):
    from egohumanoid.align.actions import align_robot_episode
    from egohumanoid.tasks.referee import referee

    a, b = (align_robot_episode(r) for r in runs)
    for k in (
        "actions",
        "timestamps_s",
        "frame_index",
        "flags",
        "wrist_poses",
        "velocities",
        "grasp_signal",
        "base_poses",
    ):
        x, y = getattr(a, k), getattr(b, k)
        assert (x is None) == (y is None), k
        if x is not None:
            assert np.array_equal(x, y), k
    ra, ca = referee(runs[0])
    rb, cb = referee(runs[1])
    assert ra.as_dict() == rb.as_dict()
    assert ca["monitor_agrees"] and cb["monitor_agrees"] and cb["max_error_m"] == 0.0
