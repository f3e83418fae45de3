"""``record human`` with the simulated headset: a take round-trips (the synthetic human -> simulated
PICO stream -> record -> ``align actions``: the actions of aligning the synthetic HDF5 directly),
and bad input (a dropped service, NaN poses, jumps, lost trackers, a camera that stops) is flagged
in the file and on the terminal, never dropped silently; finished takes survive a crash."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from egohumanoid.align import Flag, align_human_episode
from egohumanoid.capture.camera import FileCamera
from egohumanoid.capture.record import Commands, Recorder, RecordOptions
from egohumanoid.capture.sim_source import SimBehaviour, SimSource, VirtualClock, stream_from_hdf5
from egohumanoid.capture.take import RowFlag
from egohumanoid.cli import main as cli_main
from egohumanoid.formats.human_hdf5 import read_human_hdf5
from egohumanoid.formats.synthetic import DEFAULT_SCRIPT, SyntheticConfig, generate
from egohumanoid.formats.video import write_mp4


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    """17 s of the synthetic human (stand, walk, side step, turn, reach; hand-tracking losses)."""
    p = tmp_path_factory.mktemp("syn") / "syn.hdf5"
    generate(p, SyntheticConfig(seed=1, script=DEFAULT_SCRIPT[:7]))
    return p


def _record(stream, out, duration_s, poll_s=0.005, camera=None, behaviour=None, takes=1, echo=None):
    clk = VirtualClock()
    src = SimSource(stream, clock=clk, behaviour=behaviour or SimBehaviour())
    cam = camera(clk) if camera else None
    msgs = []
    opts = RecordOptions(out=out, duration_s=duration_s, takes=takes, poll_interval_s=poll_s)
    rec = Recorder(src, clk, cam, opts, echo=echo or msgs.append)
    return rec.run(), msgs


@pytest.mark.parametrize(
    "poll_s, tol_dx_m, tol_rot_rad",
    [
        (0.005, 1e-5, 1e-5),  # the default 200 Hz poll sees every sample: the same actions
        (0.010, 2e-3, 0.05),  # the official recorder's 100 Hz poll misses ~5% of them
    ],
)
def test_recorded_take_aligns_as_the_synthetic_episode(synthetic, tmp_path, poll_s, tol_dx_m, tol_rot_rad):
    stream = stream_from_hdf5(synthetic)
    qa, _ = _record(stream, tmp_path, stream.t_rel_s[-1] + 0.05, poll_s=poll_s)
    assert len(qa) == 1 and qa[0]["problems"] == ["left_hand_inactive", "right_hand_inactive"]
    take = tmp_path / "take_0000.hdf5"
    # the clock offset (3.25 s) is estimated to within the transport latency (2 ms) and a poll
    assert 3.25e9 - 2e6 - poll_s * 1e9 <= qa[0]["clock_offset_ns"] <= 3.25e9 - 2e6
    direct, recorded = align_human_episode(synthetic), align_human_episode(take)
    assert len(direct) == len(recorded) > 300
    d = np.abs(direct.actions - recorded.actions)
    assert d[:, [0, 1, 2, 6, 7, 8, 17]].max() < tol_dx_m  # wrist translation deltas, delta height [m]
    assert d[:, [3, 4, 5, 9, 10, 11]].max() < tol_rot_rad  # wrist rotation deltas [rad]
    np.testing.assert_array_equal(direct.actions[:, 12:17], recorded.actions[:, 12:17])  # bins, grippers
    np.testing.assert_array_equal(direct.flags, recorded.flags)
    if poll_s == 0.005:
        rec = read_human_hdf5(take)
        np.testing.assert_allclose(
            rec.t_s - rec.t_s[0], read_human_hdf5(synthetic).t_s - read_human_hdf5(synthetic).t_s[0], atol=1e-6
        )


def test_a_service_drop_is_flagged_and_becomes_a_recording_gap(synthetic, tmp_path):
    stream = stream_from_hdf5(synthetic)
    lines = []
    qa, _ = _record(stream, tmp_path, 6.0, behaviour=SimBehaviour(drops_s=((3.0, 3.6),)), echo=lines.append)
    q = qa[0]
    assert "stalled" in q["problems"] and q["rows_flagged"]["after_stall"] == 1
    ev = next(e for e in q["events"] if e["kind"] == "stalled")
    assert 0.55 < (ev["end_ns"] - ev["start_ns"]) * 1e-9 < 0.65
    assert any("QA: stalled" in m for m in lines)  # said live on the terminal
    ep = align_human_episode(tmp_path / "take_0000.hdf5")
    gap = (ep.flags & Flag.RECORDING_GAP) != 0
    t = ep.timestamps_s - ep.timestamps_s[0]
    assert gap.any() and np.all((t[gap] > 2.8) & (t[gap] < 3.8))
    with h5py.File(tmp_path / "take_0000.hdf5") as f:
        assert "stalled" in f.attrs["qa_problems"]


def _bad_stream(synthetic, **edit):
    s = stream_from_hdf5(synthetic)
    t = s.t_rel_s
    for kind, (a, b) in edit.items():
        m = (t >= a) & (t < b)
        if kind == "nan":
            s.body[m, 5, :3] = np.nan
        elif kind == "jump":
            s.body[m, :, 0] += 1.0
        elif kind == "lost":
            s.body[m] = 0.0
    return s


@pytest.mark.parametrize(
    "edit, problem, flag",
    [
        ({"nan": (2.0, 2.2)}, "not_finite", RowFlag.NOT_FINITE),
        ({"jump": (2.0, 2.05)}, "jump", RowFlag.JUMP),
        ({"lost": (2.0, 2.5)}, "body_lost", RowFlag.BODY_LOST),
    ],
)
def test_bad_poses_are_flagged_rows_not_dropped(synthetic, tmp_path, edit, problem, flag):
    stream = _bad_stream(synthetic, **edit)
    qa, msgs = _record(stream, tmp_path, 4.0)
    assert problem in qa[0]["problems"] and any(f"QA: {problem}" in m for m in msgs)
    with h5py.File(tmp_path / "take_0000.hdf5") as f:
        flags = f["sample_flags"][()]
        t = (f["body_timestamps_ns"][()] - f["body_timestamps_ns"][0]) * 1e-9
        n = len(f["body_pose"])
    assert n == qa[0]["samples"] and 395 < n < 405  # every sample kept
    hit = (flags & int(flag)) != 0
    a, b = next(iter(edit.values()))
    assert hit.any() and np.all((t[hit] >= a - 0.02) & (t[hit] < b + 0.02))
    if problem == "body_lost":  # the reader takes lost rows out, counted
        assert read_human_hdf5(tmp_path / "take_0000.hdf5").body_lost_samples == int(hit.sum())


def _video(path, n, fps=30.0, size=(64, 48)):
    frames = [np.full((size[1], size[0], 3), 4 * i, np.uint8) for i in range(n)]
    write_mp4(path, frames, fps)
    return path


def test_camera_file_frames_are_stored_with_timestamps_and_a_stop_is_flagged(synthetic, tmp_path):
    video = _video(tmp_path / "cam.mp4", 30)  # 1 s of video for a 2 s take: the camera stops
    out = tmp_path / "rec"
    qa, msgs = _record(stream_from_hdf5(synthetic), out, 2.0, camera=lambda clk: FileCamera(video, fovy_deg=60.0))
    q = qa[0]
    # the take starts with the first sample (2 ms after the camera's first frame, which is preview only)
    assert q["camera_frames"] == 29 and "camera_stopped" in q["problems"]
    assert any("QA: camera_stopped" in m for m in msgs)
    ts = np.loadtxt(out / "take_0000.mp4.timestamps.txt", dtype=np.int64)
    assert len(ts) == 29 and np.allclose(np.diff(ts), 1e9 / 30, atol=1e3)
    with h5py.File(out / "take_0000.hdf5") as f:
        K = f.attrs["camera_intrinsics"]
        assert tuple(f.attrs["camera_size"]) == (64, 48) and not f.attrs["camera_calibrated"]
        assert abs(K[1, 1] - 24 / np.tan(np.radians(30))) < 1e-9
        np.testing.assert_array_equal(f["camera_timestamps_ns"][()], ts)
    ep = align_human_episode(out / "take_0000.hdf5", video=out / "take_0000.mp4")
    far = (ep.flags & Flag.NO_VIDEO_FRAME) != 0
    assert not far[:18].any() and far[-15:].all()  # frames for the first second only, flagged after


def test_takes_are_appended_and_a_crash_keeps_the_finished_ones(synthetic, tmp_path):
    stream = stream_from_hdf5(synthetic)
    _record(stream, tmp_path, 1.0, takes=2)
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"take_000{i}.{x}" for i in (0, 1) for x in ("hdf5", "json")]

    class Crashing(SimSource):
        def get_body_joints_pose(self):
            if self._t() > 1.5:
                raise RuntimeError("the binding crashed")
            return super().get_body_joints_pose()

    clk = VirtualClock()
    rec = Recorder(
        Crashing(stream, clock=clk),
        clk,
        None,
        RecordOptions(out=tmp_path, duration_s=1.0, takes=2),
        echo=lambda m: None,
    )
    with pytest.raises(RuntimeError, match="crashed"):
        rec.run()
    assert (tmp_path / "take_0002.hdf5").is_file() and not (tmp_path / "take_0003.hdf5").exists()
    for i in range(3):
        assert len(read_human_hdf5(tmp_path / f"take_000{i}.hdf5").t_s) > 90


def test_buttons_start_save_and_discard_takes(synthetic, tmp_path):
    """A starts a take and saves it, B discards the take in progress (rising edges)."""
    presses = [(0.5, "A"), (1.5, "A"), (2.0, "A"), (2.6, "B"), (3.0, "A"), (3.4, "A")]

    def controls(t):
        return {b: True for at, b in presses if at <= t < at + 0.05}

    clk = VirtualClock()
    src = SimSource(stream_from_hdf5(synthetic), clock=clk, controls=controls)
    cmds = Commands()
    rec = Recorder(src, clk, None, RecordOptions(out=tmp_path), cmds, echo=lambda m: None)

    class Stop:  # quit at 4 s through the command inbox (what the keyboard and the page use)
        def __init__(self, inner):
            self.inner = inner

        def from_buttons(self, b):
            self.inner.from_buttons(b)
            if src._t() > 4.0:
                self.inner.put("quit")

        def __getattr__(self, k):
            return getattr(self.inner, k)

    rec.commands = Stop(cmds)
    saved = rec.run()
    assert [s["take"] for s in saved] == ["take_0000", "take_0001"]
    assert abs(saved[0]["duration_s"] - 1.0) < 0.02 and abs(saved[1]["duration_s"] - 0.4) < 0.02


def test_cli_records_a_scripted_take_and_refuses_a_missing_sdk(synthetic, tmp_path, monkeypatch, capsys):
    import sys

    out = tmp_path / "takes"
    rc = cli_main(
        [
            "record",
            "human",
            "--out",
            str(out),
            "--source",
            f"sim:{synthetic},offset_s=-1.5",
            "--duration",
            "1.5",
            "--clock",
            "virtual",
        ]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "take_0000:" in text and "clock offset -1.50" in text
    meta = json.loads((out / "take_0000.json").read_text())
    assert meta["source"].startswith("sim:") and 95 < meta["qa"]["service_rate_hz"] < 105
    monkeypatch.setitem(sys.modules, "xrobotoolkit_sdk", None)
    assert cli_main(["record", "human", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "pip install xrobotoolkit-sdk" in err


def test_ctrl_c_saves_the_take_in_progress_flagged_interrupted(synthetic, tmp_path):
    class Interrupted(SimSource):
        def get_body_joints_pose(self):
            if self._t() > 1.0:
                raise KeyboardInterrupt
            return super().get_body_joints_pose()

    clk = VirtualClock()
    rec = Recorder(
        Interrupted(stream_from_hdf5(synthetic), clock=clk), clk, None, RecordOptions(out=tmp_path), echo=lambda m: None
    )
    rec.commands.put("start")
    with pytest.raises(KeyboardInterrupt):
        rec.run()
    meta = json.loads((tmp_path / "take_0000.json").read_text())
    assert meta["qa"]["interrupted"] is True and 95 < meta["qa"]["samples"] < 105
    with h5py.File(tmp_path / "take_0000.hdf5") as f:
        assert bool(f.attrs["interrupted"])
    assert not list(tmp_path.glob("*.partial"))
