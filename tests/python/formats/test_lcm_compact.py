"""A run's LCM log stored compact (formats/lcm_compact.py): ``lcm.log.xz`` with the camera frames'
pixels in a lossless ``lcm.log.camera.mp4``. The original comes back byte for byte, and every reader
(transport/log.py, formats/robot_lcm.py, the referee's command reader, the aligner, ``align actions``)
reads the compact form as the raw one."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("lcm")
pytest.importorskip("egolcm", reason="LCM types not generated (make build)")
pytest.importorskip("av")

from robot_log_helpers import SUFFIX, textured_robot_log  # noqa: E402

from egohumanoid.formats import lcm_compact  # noqa: E402
from egohumanoid.formats.lcm_compact import (  # noqa: E402
    CompactError,
    camera_video_name,
    compact_log,
    restore_log,
)
from egohumanoid.formats.robot_lcm import read_robot_log  # noqa: E402
from egohumanoid.transport.channels import Channels  # noqa: E402
from egohumanoid.transport.log import find_log, is_lcm_log, iter_events, read_events_at, read_log  # noqa: E402

ARRAYS = (
    "state_t_s",
    "q",
    "hand_q",
    "base_pos",
    "base_quat",
    "loco_t_s",
    "loco",
    "cmd_t_s",
    "cmd_hand_q",
    "camera_t_s",
    "chunk_seq",
    "chunk_obs_us",
    "chunk_publish_us",
    "chunk_step_s",
    "chunk_actions",
)


def _sha1(p: Path) -> str:
    return hashlib.sha1(Path(p).read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def raw_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("raw") / "run"
    run.mkdir()
    return textured_robot_log(run / "lcm.log")


@pytest.fixture(scope="module")
def compact_run(raw_run, tmp_path_factory):
    """The run of ``raw_run`` compact, its raw log removed."""
    run = tmp_path_factory.mktemp("compact") / "run"
    run.mkdir()
    shutil.copy(raw_run, run / "lcm.log")
    st = compact_log(run / "lcm.log")
    (run / "lcm.log").unlink()
    assert st["indexed"] and st["frames"] > 0
    return run


def test_the_original_comes_back_byte_for_byte_and_is_much_smaller(raw_run, tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(raw_run, run / "lcm.log")
    st = compact_log(run / "lcm.log")
    xz, video = run / "lcm.log.xz", run / "lcm.log.camera.mp4"
    assert camera_video_name(run / "lcm.log") == video == camera_video_name(xz)
    assert st["log_bytes"] == xz.stat().st_size and st["video_bytes"] == video.stat().st_size
    assert st["raw_bytes"] == raw_run.stat().st_size and (run / "lcm.log").exists()  # left to the caller
    rec = read_robot_log(raw_run)
    assert st["frames"] == len(rec.camera_t_s) and st["indexed"]  # one video frame per time stamp
    assert sorted(p.name for p in run.iterdir()) == ["lcm.log", "lcm.log.camera.mp4", "lcm.log.xz"]  # no temporaries
    restore_log(xz, tmp_path / "back.log")
    assert _sha1(tmp_path / "back.log") == _sha1(raw_run)
    # compacting again makes the same files (a build reusing a half-compacted episode redoes it)
    before = (_sha1(xz), _sha1(video))
    compact_log(run / "lcm.log")
    assert (_sha1(xz), _sha1(video)) == before


def test_readers_read_the_compact_form_as_the_raw_one(raw_run, compact_run):
    run = compact_run
    xz = run / "lcm.log.xz"
    assert is_lcm_log(xz) and not is_lcm_log(run / "lcm.log.camera.mp4")
    assert find_log(run) == xz and find_log(run / "lcm.log") == xz  # where the raw log was asked for
    a, b = read_robot_log(raw_run), read_robot_log(run)
    for k in ARRAYS:
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
    assert b.path == str(xz) and b.camera_video == str(run / "lcm.log.camera.mp4")
    n = len(a.camera_t_s)
    assert b.camera_video_frames == list(range(n))
    for idx in (range(n), [0, 0, 3, 3, n - 1], [5, 2, 9, 2], []):  # in order, repeats, out of order
        got, want = list(b.camera_frames(idx)), list(a.camera_frames(idx))
        assert len(got) == len(want) and all(np.array_equal(x, y) for x, y in zip(got, want)), list(idx)
    # the event streams: the same events (the camera ones without their pixels), valid offsets
    ra, rb = list(iter_events(raw_run)), list(iter_events(xz))
    assert [(c, t) for _, c, t, _ in ra] == [(c, t) for _, c, t, _ in rb]
    cam = Channels(SUFFIX).camera_rgb
    assert all(da == db for (_, c, _, da), (_, _, _, db) in zip(ra, rb) if c != cam)
    assert list(read_events_at(xz, [rb[7][0], rb[2][0]])) == [rb[7][3], rb[2][3]]
    ka = [(k, t) for k, t, _ in read_log(raw_run, SUFFIX)]
    assert ka == [(k, t) for k, t, _ in read_log(xz, SUFFIX)]
    depth = [m for k, _, m in read_log(xz, SUFFIX, ("camera_depth",))]
    assert depth and all(m.size == 8 * 6 * 4 for m in depth)  # another encoding stays whole
    stripped = [m for k, _, m in read_log(xz, SUFFIX, ("camera_rgb",))]
    assert all(m.size == 0 and m.width == 40 and m.height == 24 and m.encoding == "rgb8" for m in stripped)


def test_labels_and_the_referees_commands_are_the_same(raw_run, compact_run):
    from egohumanoid.align import align_robot_episode
    from egohumanoid.native._lib import NativeLibraryMissing
    from egohumanoid.tasks.referee import _commands

    run = compact_run
    try:
        a, b = align_robot_episode(raw_run), align_robot_episode(run)
    except NativeLibraryMissing as e:
        pytest.skip(str(e))
    for k in ("actions", "timestamps_s", "frame_index", "wrist_poses", "flags", "velocities", "grasp_signal"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
    assert {k: v for k, v in a.meta.items() if k != "path"} == {k: v for k, v in b.meta.items() if k != "path"}
    ja, la = _commands(raw_run, SUFFIX)
    jb, lb = _commands(run / "lcm.log", SUFFIX)  # the referee asks for lcm.log
    assert ja.keys() == jb.keys() and la.keys() == lb.keys()
    assert all(ja[t].encode() == jb[t].encode() for t in ja) and all(la[t].encode() == lb[t].encode() for t in la)


def test_frames_of_another_size_and_differing_resends_stay_in_the_log(tmp_path):
    import lcm

    from egolcm import camera_image_t

    raw = textured_robot_log(tmp_path / "odd.log", odd_size=True)
    # a re-send whose pixels differ from the first copy's (the reader takes the first)
    cam = Channels(SUFFIX).camera_rgb
    evs = list(lcm.EventLog(str(raw), "r"))
    out = lcm.EventLog(str(tmp_path / "lcm.log"), "w", overwrite=True)
    for ev in evs:
        out.write_event(ev.timestamp, ev.channel, ev.data)
        if ev.channel == cam and camera_image_t.decode(ev.data).seq == 6:
            m = camera_image_t.decode(ev.data)
            m.data = bytes(255 - x for x in m.data)
            out.write_event(ev.timestamp + 3, ev.channel, m.encode())
    out.close()
    st = compact_log(tmp_path / "lcm.log")
    assert not st["indexed"]  # frame 3 (20x12) is not in the video: its index is not the video's
    a, b = read_robot_log(tmp_path / "lcm.log"), read_robot_log(tmp_path / "lcm.log.xz")
    n = len(a.camera_t_s)
    assert b.camera_video_frames[3] == -1 and b.camera_video_frames[:3] == [0, 1, 2]
    assert b.camera_video_frames[4:] == list(range(3, n - 1))
    idx = list(range(n))
    assert all(np.array_equal(x, y) for x, y in zip(a.camera_frames(idx), b.camera_frames(idx)))
    assert next(b.camera_frames([3])).shape == (12, 20, 3)
    restore_log(tmp_path / "lcm.log.xz", tmp_path / "back.log")
    assert _sha1(tmp_path / "back.log") == _sha1(tmp_path / "lcm.log")


def test_a_codec_that_is_not_lossless_or_an_empty_frame_leaves_the_log_as_it_was(raw_run, tmp_path, monkeypatch):
    import lcm

    from egohumanoid.formats import video

    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(raw_run, run / "lcm.log")
    lossy = video.write_mp4

    def yuv(path, frames, fps, **kw):
        return lossy(path, frames, fps, codec="libx264")

    monkeypatch.setattr(video, "write_mp4", yuv)
    with pytest.raises(CompactError, match="does not decode to its logged pixels"):
        compact_log(run / "lcm.log")
    assert sorted(p.name for p in run.iterdir()) == ["lcm.log"]
    monkeypatch.undo()
    # a camera message without pixels would read as one whose pixels are in the video
    from egolcm import camera_image_t

    out = lcm.EventLog(str(tmp_path / "empty.log"), "w", overwrite=True)
    for ev in lcm.EventLog(str(raw_run), "r"):
        out.write_event(ev.timestamp, ev.channel, ev.data)
    m = camera_image_t()
    m.timestamp_us, m.width, m.height, m.encoding, m.size, m.data = 99_000_000, 4, 4, "rgb8", 0, b""
    out.write_event(99_000_000, Channels(SUFFIX).camera_rgb, m.encode())
    out.close()
    with pytest.raises(CompactError, match="no pixels"):
        compact_log(tmp_path / "empty.log")
    assert not (tmp_path / "empty.log.xz").exists() and not (tmp_path / "empty.log.camera.mp4").exists()


def test_a_log_without_camera_frames_and_a_run_with_both_forms(tmp_path):
    import lcm

    raw = tmp_path / "a" / "lcm.log"
    raw.parent.mkdir()
    textured_robot_log(raw)
    out = lcm.EventLog(str(tmp_path / "nocam.log"), "w", overwrite=True)
    for ev in lcm.EventLog(str(raw), "r"):
        if "CAMERA" not in ev.channel:
            out.write_event(ev.timestamp, ev.channel, ev.data)
    out.close()
    st = compact_log(tmp_path / "nocam.log")
    assert st["frames"] == 0 and not (tmp_path / "nocam.log.camera.mp4").exists()
    restore_log(tmp_path / "nocam.log.xz", tmp_path / "back.log")
    assert _sha1(tmp_path / "back.log") == _sha1(tmp_path / "nocam.log")
    # a compaction that stopped before removing the raw log: one log, the raw one
    compact_log(raw)
    assert find_log(raw.parent) == raw and find_log(raw) == raw
    from egohumanoid.align.actions_cli import _episode_name, discover

    found = discover([str(tmp_path / "a")])
    assert found == [("robot", raw)]
    raw.unlink()
    found = discover([str(tmp_path / "a")])
    assert found == [("robot", raw.with_name("lcm.log.xz"))]
    assert _episode_name("robot", found[0][1], set()) == "a_lcm"  # named as its raw log was
    (raw.parent / "lcm.log.camera.mp4").unlink()
    with pytest.raises(lcm_compact.LogError, match="video .* is missing"):
        list(read_robot_log(raw.parent).camera_frames([0]))
