"""Capture sources: the simulated headset reproduces the real binding's behaviours (its rate with a
poller seeing duplicates, a clock offset, zero-fill with frozen timestamps while dropped, the sticky
body-available flag, a stale stream at its end), and the real SDK's absence or silence is a one-line
error, never a hang."""

from __future__ import annotations

import sys
import threading
import types

import numpy as np
import pytest

from egohumanoid.capture.conventions import pose_row_to_matrix, yaw_only
from egohumanoid.capture.sim_source import SimBehaviour, SimSource, VirtualClock, parse_sim_spec, stream_from_hdf5
from egohumanoid.capture.source import CaptureUnavailable, XrtSource, open_source, read_sample
from egohumanoid.formats.synthetic import Segment, SyntheticConfig, generate


@pytest.fixture(scope="module")
def stream(tmp_path_factory):
    p = tmp_path_factory.mktemp("sim") / "walk.hdf5"
    generate(p, SyntheticConfig(seed=2, script=(Segment(1.0), Segment(2.0, vx=0.3)), dropouts_per_hand=0))
    return stream_from_hdf5(p)


def _poll(src, clk, seconds, interval=0.005):
    out = []
    for _ in range(int(round(seconds / interval))):
        out.append(read_sample(src, clk))
        clk.sleep(interval)
    return out


def test_sim_source_rate_duplicates_and_offset(stream):
    clk = VirtualClock(5_000_000_000)
    src = SimSource(stream, clock=clk, behaviour=SimBehaviour(offset_s=7.5, latency_ms=2.0))
    src.init()
    samples = _poll(src, clk, 2.0)
    ts = np.array([s.body_ns for s in samples if s.body_ns])
    fresh = np.unique(ts)
    assert len(ts) > 1.8 * len(fresh)  # polled at 200 Hz, the ~100 Hz stream repeats each sample
    assert 95 < len(fresh) / 2.0 < 105
    # the headset clock runs 7.5 s ahead of the PC's: a sample's stamp is its capture time there
    age = np.array([s.pc_after_ns - (s.body_ns - 7_500_000_000) for s in samples if s.body_ns])
    assert age.min() >= 2_000_000 and age.max() < 2_000_000 + 20_000_000
    # rows are the file's rows, in the SDK's convention
    k = np.searchsorted(stream.t_rel_s * 1e9, fresh[10] - 7_500_000_000 - 5_000_000_000 - 0.5)
    row = next(s for s in samples if s.body_ns == fresh[10])
    np.testing.assert_array_equal(row.body, stream.body[k])


def test_sim_source_zero_fills_a_drop_freezes_timestamps_keeps_body_available(stream):
    clk = VirtualClock()
    src = SimSource(stream, clock=clk, behaviour=SimBehaviour(drops_s=((1.0, 1.5),)))
    assert not src.__dict__.get("_body_seen")
    src.init()
    s0 = read_sample(src, clk)
    assert not s0.body_available and s0.body_ns == 0 and np.all(s0.body == 0)  # nothing received yet
    samples = _poll(src, clk, 2.5)
    during = [s for s in samples if 1.01 < (s.pc_before_ns - src._t_init_ns) * 1e-9 < 1.49]
    assert during and all(np.all(s.body == 0) and np.all(s.headset == 0) and np.all(s.hands == 0) for s in during)
    assert all(s.body_available for s in during)  # sticky, as the binding's flag
    assert len({s.body_ns for s in during}) == 1  # frozen at the last sample before the drop
    after = [s for s in samples if (s.pc_before_ns - src._t_init_ns) * 1e-9 > 1.6]
    assert after[-1].body_ns > during[0].body_ns and np.any(after[-1].body != 0)
    # the stream has ended (3 s): it keeps serving its last sample, stale
    end = _poll(src, clk, 1.0)[-50:]
    assert len({s.body_ns for s in end}) == 1 and end[-1].body_available


def test_sim_spec_parsing(stream, tmp_path):
    p = tmp_path / "s.hdf5"
    generate(p, SyntheticConfig(seed=3, script=(Segment(1.0),), dropouts_per_hand=0))
    src = parse_sim_spec(f"sim:{p},offset_s=-2,latency_ms=4,drift_ppm=50,drop=0.2-0.3+0.5-0.6", clock=VirtualClock())
    b = src.behaviour
    assert (b.offset_s, b.latency_ms, b.drift_ppm, b.drops_s) == (-2.0, 4.0, 50.0, ((0.2, 0.3), (0.5, 0.6)))
    with pytest.raises(ValueError, match="unknown option 'speed'"):
        parse_sim_spec(f"sim:{p},speed=2")
    with pytest.raises(ValueError, match="END must be after START"):
        parse_sim_spec(f"sim:{p},drop=0.5-0.2")
    with pytest.raises(ValueError, match="is not a file"):
        open_source("sim:/no/such.hdf5")
    with pytest.raises(ValueError, match="unknown capture source"):
        open_source("pico")


def test_missing_sdk_is_a_one_line_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "xrobotoolkit_sdk", None)  # import fails
    with pytest.raises(CaptureUnavailable) as e:
        XrtSource()
    assert "pip install xrobotoolkit-sdk" in str(e.value) and "\n" not in str(e.value)


def _fake_sdk(**calls):
    m = types.ModuleType("xrobotoolkit_sdk")
    m.init = calls.get("init", lambda: None)
    m.close = lambda: None
    m.get_time_stamp_ns = calls.get("get_time_stamp_ns", lambda: 0)
    m.get_headset_pose = calls.get("get_headset_pose", lambda: [0.0] * 7)
    return m


def test_sdk_init_that_blocks_is_refused_not_waited_for(monkeypatch):
    release = threading.Event()
    monkeypatch.setitem(sys.modules, "xrobotoolkit_sdk", _fake_sdk(init=lambda: release.wait(30)))
    try:
        with pytest.raises(CaptureUnavailable, match="did not return within 0.2 s: is the XRoboToolkit PC Service"):
            XrtSource(timeout_s=0.2)
    finally:
        release.set()


def test_sdk_without_a_headset_zero_fills_and_is_refused(monkeypatch):
    """The binding answers with zeros when no headset is connected: refused after the timeout, on an
    injected clock (no waiting here)."""
    monkeypatch.setitem(sys.modules, "xrobotoolkit_sdk", _fake_sdk())
    clk = VirtualClock(0)
    with pytest.raises(CaptureUnavailable, match="no live headset data within 5 s"):
        XrtSource(timeout_s=5.0, sleep=clk.sleep, clock=lambda: clk() * 1e-9)
    ts = iter(range(1, 100))
    monkeypatch.setitem(
        sys.modules,
        "xrobotoolkit_sdk",
        _fake_sdk(get_time_stamp_ns=lambda: next(ts), get_headset_pose=lambda: [0, 1.6, 0, 0, 0, 0, 1.0]),
    )
    XrtSource(timeout_s=5.0, sleep=clk.sleep, clock=lambda: clk() * 1e-9).close()  # live: accepted


def test_pose_rows_convert_to_the_z_up_world():
    # a device at 1.6 m height, 0.5 m in front (OpenXR: -z forward), looking forward, level
    T = pose_row_to_matrix([0.0, 1.6, -0.5, 0.0, 0.0, 0.0, 1.0])
    np.testing.assert_allclose(T[:3, 3], [0.5, 0.0, 1.6])
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-12)
    # turned 90 deg left (about OpenXR's +y): its forward axis is the world's +y (left)
    q = [0.0, np.sin(np.pi / 4), 0.0, np.cos(np.pi / 4)]
    T = pose_row_to_matrix([0, 1.6, 0, *q])
    np.testing.assert_allclose(T[:3, 0], [0, 1, 0], atol=1e-12)
    # pitched down 30 deg as well: yaw_only keeps the heading and drops the pitch
    from scipy.spatial.transform import Rotation

    pitched = Rotation.from_rotvec([0, np.pi / 2, 0]) * Rotation.from_rotvec([-np.pi / 6, 0, 0])
    T = pose_row_to_matrix([0, 1.6, 0, *pitched.as_quat()])
    np.testing.assert_allclose(yaw_only(T)[:3, :3], Rotation.from_rotvec([0, 0, np.pi / 2]).as_matrix(), atol=1e-12)
    with pytest.raises(ValueError, match="a lost device reads as zeros"):
        pose_row_to_matrix([0.0] * 7)
