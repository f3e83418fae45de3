"""``egohumanoid teleop --robot sim``: scripted controller motions drive the fake G1 through the C++
controller in lock-step; the wrist reaches the controller's target (base frame, within 1 cm), the
locomotion bins and grasps are the ones commanded, X/Y squat and stand, a service drop and a
released clutch (the dead man) give HOLD within 100 ms of the last chunk, and the span closed
with A is saved as an aligned robot episode."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from egohumanoid.align.actions import align_robot_episode
from egohumanoid.align.episode import AlignedEpisode
from egohumanoid.capture.controls import REST, ControlScript
from egohumanoid.cli import main as cli_main
from egohumanoid.formats.robot_lcm import read_robot_log

T0 = 1.0  # the lock-step sim's first observation [s]; the stream's time 0 is there
R = REST["right_controller"]
MOVED = [R[0], R[1] + 0.05, R[2] - 0.10, *R[3:]]  # 10 cm forward (OpenXR -z), 5 cm up
CONTROLS = [
    {"t": 0.0, "left_grip": 1, "right_grip": 1, "right_controller": R},
    {"t": 0.5, "right_controller": R},
    {"t": 1.5, "right_controller": MOVED},
    {"t": 2.0, "X": True},
    {"t": 2.1, "X": False},
    {"t": 3.0, "left_axis": [0, 1], "right_trigger": 1},
    {"t": 4.0, "left_axis": [0, 0], "right_axis": [1, 0]},
    {"t": 4.5, "right_axis": [0, 0], "left_axis": [-1, 0], "A": True},
    {"t": 4.6, "A": False},
    {"t": 5.0, "left_axis": [0, 0], "Y": True},
    {"t": 5.1, "Y": False},
    {"t": 6.5, "left_grip": 0, "right_grip": 0},
]
RELEASE = 6.5
DROP = (5.6, 5.8)  # the service drops: no fresh sample


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    d = tmp_path_factory.mktemp("teleop")
    (d / "controls.yaml").write_text(yaml.safe_dump(CONTROLS))
    src = f"sim:static,controls={d / 'controls.yaml'},drop={DROP[0]}-{DROP[1]}"
    rc = cli_main(["teleop", "--robot", "sim", "--source", src, "--out", str(d / "s"), "--duration", "7.5"])
    assert rc == 0
    return d / "s", align_robot_episode(d / "s" / "run"), read_robot_log(d / "s" / "run")


def _at(ep, t):
    return int(np.argmin(np.abs(ep.timestamps_s - (T0 + t))))


def test_wrist_follows_the_controller_within_1cm(session):
    _, ep, _ = session
    w0 = ep.wrist_poses[_at(ep, 0.2)]
    for t in (2.5, 5.2):  # settled after the move; and after walking and turning (base-frame targets)
        w = ep.wrist_poses[_at(ep, t)]
        assert np.linalg.norm(w[1, :3, 3] - (w0[1, :3, 3] + [0.10, 0.0, 0.05])) < 0.01
        assert np.linalg.norm(w[0, :3, 3] - w0[0, :3, 3]) < 0.01  # the left controller did not move
        assert np.linalg.norm(w[1, :3, :3] - w0[1, :3, :3]) < 0.03  # nor did any controller turn


def test_bins_grasps_and_height_as_commanded(session):
    _, ep, log = session
    a = ep.actions
    for t, (vx, vy, yaw) in ((3.6, (1, 0, 0)), (4.4, (0, 0, -1)), (4.9, (0, 1, 0)), (5.4, (0, 0, 0))):
        np.testing.assert_array_equal(a[_at(ep, t), 12:15], (vx, vy, yaw), err_msg=f"bins at t={t}")
    assert a[_at(ep, 2.5), 16] == 0 and np.all(a[_at(ep, 4.0) : _at(ep, 5.4), 16] == 1)  # right trigger from 3.0
    assert np.all(a[: _at(ep, 6.0), 15] == 0)  # the left one never pressed
    # the commanded pelvis height (the fake G1's pelvis follows it ~0.2 s behind)
    h = log.loco[:, 3]

    def h_at(t):
        return h[np.searchsorted(log.loco_t_s, T0 + t)]

    assert abs(h_at(4.95) - (h_at(1.95) - 0.15)) < 0.01  # X at 2.0: squat 15 cm
    # Y at 5.0: standing up again (slower while the side step's velocity ramps down: the controller's
    # locomotion smoother synchronises its four dimensions; and a drop on the way)
    assert h_at(6.45) - h_at(4.95) > 0.1 and h.max() <= h_at(1.95) + 1e-9


def test_dead_man_holds_within_100ms(session):
    out, _, log = session
    modes = json.loads((out / "session.json").read_text())["mode_changes"]
    holds = [m for m in modes if m["mode"] == "HOLD"]
    assert len(holds) == 2, modes  # the service drop, then the released grips
    chunks = np.sort(log.chunk_obs_us)
    for h, release_s in zip(holds, (DROP[0], RELEASE)):
        last = chunks[chunks < h["since_us"]][-1]
        assert last <= (T0 + release_s) * 1e6  # no chunk once the sample went stale or the grip was released
        assert h["since_us"] - last <= 100_000 and "no fresh chunk" in h["reason"]
    assert any(m["mode"] == "RUNNING" and m["since_us"] > holds[0]["since_us"] for m in modes)  # resumed after the drop


def test_the_span_closed_with_A_is_a_robot_episode(session):
    out, ep, _ = session
    meta = json.loads((out / "session.json").read_text())
    assert len(meta["episodes"]) == 1
    e = AlignedEpisode.load(meta["episodes"][0]["path"])
    assert (
        e.source == "robot" and abs(e.timestamps_s[-1] - (T0 + 4.5)) < 0.06 and e.timestamps_s[0] == ep.timestamps_s[0]
    )
    # the head camera is in the session's log for every frame of the episode (without --preview too):
    # the episode is training data (dataset ingest reads its frames from there)
    log = read_robot_log(out / "run")
    idx = e.frame_index[[0, len(e) // 2, len(e) - 1]]
    frames = list(log.camera_frames(idx))
    assert len(frames) == 3 and all(f.ndim == 3 and f.shape[2] == 3 and f.std() > 0 for f in frames)


def test_controls_and_sources_refused_with_a_reason(tmp_path, capsys):
    with pytest.raises(ValueError, match="unknown key"):
        ControlScript([{"t": 0, "grip": 1}])
    with pytest.raises(ValueError, match="before the one above it"):
        ControlScript([{"t": 1}, {"t": 0}])
    assert cli_main(["teleop", "--source", "xrt", "--out", str(tmp_path), "--duration", "1"]) == 2
    assert "real-time stack" in capsys.readouterr().err
