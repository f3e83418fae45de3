"""Bad human episodes: each is refused with a message naming the file and what to fix, and the
``align actions`` CLI reports them by name while the good ones go on."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from egohumanoid.align import Flag, align_human_episode
from egohumanoid.cli import main as cli_main
from egohumanoid.formats.human_hdf5 import HumanFormatError, read_human_hdf5
from egohumanoid.formats.synthetic import Segment, SyntheticConfig, generate


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    path = tmp_path_factory.mktemp("bad") / "good.hdf5"
    generate(path, SyntheticConfig(seed=1, script=(Segment(3.0, vx=0.3),), dropouts_per_hand=0))
    with h5py.File(path) as f:
        data = {k: f[k][()] for k in f}
    return path, data


def _write(path, data, **changes):
    d = dict(data)
    for k, v in changes.items():
        if v is None:
            d.pop(k)
        else:
            d[k] = v
    with h5py.File(path, "w") as f:
        for k, v in d.items():
            f.create_dataset(k, data=v)
    return path


def _bad_cases(good, tmp):
    path, data = good
    ts = data["local_timestamps_ns"]
    raw = path.read_bytes()
    (tmp / "truncated.hdf5").write_bytes(raw[: len(raw) // 2])
    (tmp / "empty.hdf5").write_bytes(b"")
    with h5py.File(path) as f:
        info = f["body_pose"].id.get_chunk_info(0)
    corrupt = bytearray(raw)
    corrupt[info.byte_offset + info.size // 2 : info.byte_offset + info.size // 2 + 200] = b"\0" * 200
    (tmp / "corrupt_chunk.hdf5").write_bytes(bytes(corrupt))
    back = ts.copy()
    back[100:] -= 2_000_000_000
    n = len(ts)
    return {
        "truncated.hdf5": (tmp / "truncated.hdf5", "not a readable HDF5 file"),
        "empty.hdf5": (tmp / "empty.hdf5", "empty file"),
        "corrupt_chunk.hdf5": (tmp / "corrupt_chunk.hdf5", "'body_pose' cannot be read, the file is damaged"),
        "missing.hdf5": (
            _write(tmp / "missing.hdf5", data, left_hand_pose=None),
            r"missing dataset\(s\) \['left_hand_pose'\]",
        ),
        "shape.hdf5": (
            _write(tmp / "shape.hdf5", data, body_pose=data["body_pose"].transpose(0, 2, 1).copy()),
            rf"body_pose has shape \({n}, 7, 24\), expected \({n}, 24, 7\)",
        ),
        "length.hdf5": (
            _write(tmp / "length.hdf5", data, right_hand_pose=data["right_hand_pose"][:-3]),
            "right_hand_pose has shape",
        ),
        "dtype.hdf5": (
            _write(tmp / "dtype.hdf5", data, left_hand_active=np.full(n, "y", dtype="S1")),
            "left_hand_active has dtype",
        ),
        "nan_body.hdf5": (
            _write(tmp / "nan_body.hdf5", data, body_pose=np.full_like(data["body_pose"], np.nan)),
            "body tracking is lost in 300 of 300 samples",
        ),
        "backwards.hdf5": (
            _write(tmp / "backwards.hdf5", data, local_timestamps_ns=back),
            r"jumps back by 1.99 s at sample 100",
        ),
        "shuffled.hdf5": (
            _write(tmp / "shuffled.hdf5", data, local_timestamps_ns=np.random.default_rng(0).permutation(ts)),
            "not monotonic",
        ),
        "frozen_clock.hdf5": (
            _write(tmp / "frozen_clock.hdf5", data, local_timestamps_ns=np.full_like(ts, ts[0])),
            "never increases",
        ),
        "seconds.hdf5": (
            _write(tmp / "seconds.hdf5", data, local_timestamps_ns=(ts - ts[0]) * 1e-9),
            "pass timestamp_unit='s'",
        ),
        "one_sample.hdf5": (
            _write(tmp / "one_sample.hdf5", data, **{k: v[:1] for k, v in data.items()}),
            "needs at least 2 samples",
        ),
        "nested.hdf5": (_nested(tmp / "nested.hdf5", data), "at the file's root; groups found"),
    }


def _nested(path, data):
    with h5py.File(path, "w") as f:
        g = f.create_group("episode_0")
        for k, v in data.items():
            g.create_dataset(k, data=v)
    return path


def test_each_bad_file_is_refused_with_its_name_and_reason(good, tmp_path):
    for name, (path, reason) in _bad_cases(good, tmp_path).items():
        with pytest.raises(HumanFormatError, match=reason) as e:
            read_human_hdf5(path)
        assert str(e.value).startswith(str(path)), name


def test_seconds_as_float_are_read_with_the_unit_given(good, tmp_path):
    path, data = good
    ts = data["local_timestamps_ns"]
    p = _write(tmp_path / "s.hdf5", data, local_timestamps_ns=(ts - ts[0]) * 1e-9)
    rec = read_human_hdf5(p, timestamp_unit="s")
    assert np.allclose(np.diff(rec.t_s), np.diff(ts) * 1e-9, atol=1e-9)


def test_column_vectors_are_accepted(good, tmp_path):
    path, data = good
    p = _write(
        tmp_path / "cols.hdf5",
        data,
        local_timestamps_ns=data["local_timestamps_ns"][:, None],
        left_hand_active=data["left_hand_active"][:, None].astype(bool),
    )
    rec = read_human_hdf5(p)
    assert len(rec.t_s) == len(data["local_timestamps_ns"]) and rec.hand_valid[:, 0].all()


def test_small_reordering_is_dropped_not_refused(good, tmp_path):
    path, data = good
    ts = data["local_timestamps_ns"].copy()
    ts[[50, 51]] = ts[[51, 50]]  # one swapped pair: a real-log glitch
    rec = read_human_hdf5(_write(tmp_path / "swap.hdf5", data, local_timestamps_ns=ts))
    assert rec.dropped_samples == 1 and np.all(np.diff(rec.t_s) > 0)


def test_short_body_tracking_loss_is_bridged_and_a_long_one_flagged(good, tmp_path):
    path, data = good
    body = data["body_pose"].copy()
    body[100:130] = np.nan  # 0.3 s of NaN rows
    body[200:260] = 0.0  # 0.6 s of zero rows (collapsed)
    p = _write(tmp_path / "body_loss.hdf5", data, body_pose=body)
    rec = read_human_hdf5(p)
    assert rec.body_lost_samples == 90 and len(rec.t_s) == len(body) - 90
    ep = align_human_episode(p)
    assert np.all(np.isfinite(ep.actions)) and ep.meta["body_lost_samples"] == 90
    gap = (ep.flags & np.uint8(Flag.RECORDING_GAP)) != 0
    rel = ep.timestamps_s - ep.timestamps_s[0]
    assert gap[(rel > 2.05) & (rel < 2.55)].all() and not gap[rel < 1.9].any()  # only the 0.6 s one
    assert np.all(ep.actions[:-1, 12] == np.sign(ep.actions[:-1, 12]))
    assert np.mean(ep.actions[5:-5, 12] == 1) > 0.9  # still walking forward


def test_all_nan_hand_is_aligned_and_every_step_flagged(good, tmp_path):
    path, data = good
    p = _write(tmp_path / "nan_hand.hdf5", data, left_hand_pose=np.full_like(data["left_hand_pose"], np.nan))
    ep = align_human_episode(p)
    assert np.all(ep.flags & np.uint8(Flag.LEFT_HAND_LOST)) and np.all(np.isfinite(ep.actions))
    assert not np.any(ep.flags & np.uint8(Flag.RIGHT_HAND_LOST))


def test_cli_reports_every_bad_file_by_name_and_goes_on(good, tmp_path):
    cases = _bad_cases(good, tmp_path)
    out = tmp_path / "out"
    inputs = [str(good[0])] + [str(p) for p, _ in cases.values()] + [str(tmp_path / "nowhere.hdf5")]
    import io
    from contextlib import redirect_stdout

    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = cli_main(["align", "actions", *inputs, "--out", str(out), "--jobs", "1"])
    text = buf.getvalue()
    assert rc == 1 and (out / "good.npz").exists()
    summary = json.loads((out / "summary.json").read_text())
    failed = {f["path"]: f["error"] for f in summary["failures"]}
    assert len(failed) == len(cases) + 1
    for name, (path, _reason) in cases.items():
        assert f"FAILED {path}: HumanFormatError" in text, name
        assert str(path) not in failed[str(path)]  # the reason does not repeat the path
    assert "no such file or folder" in failed[str(tmp_path / "nowhere.hdf5")]


def test_bad_robot_logs_name_the_file_and_the_reason(tmp_path):
    lcm = pytest.importorskip("lcm")
    from egohumanoid.align import align_robot_episode
    from egohumanoid.formats.robot_lcm import RobotLogError, read_robot_log
    from egohumanoid.formats.synthetic_robot import generate_robot_log

    good = tmp_path / "r.lcm"
    generate_robot_log(good, script=((2.0, 0.2, 0, 0, 0, 1),))
    raw = good.read_bytes()
    (tmp_path / "tiny.lcm").write_bytes(raw[:100])
    no_state = lcm.EventLog(str(tmp_path / "no_state.lcm"), "w", overwrite=True)
    for ev in lcm.EventLog(str(good), "r"):
        if "ROBOT_STATE" not in ev.channel:
            no_state.write_event(ev.timestamp, ev.channel, ev.data)
    no_state.close()
    (tmp_path / "run").mkdir()
    for name, reason in (
        ("tiny.lcm", "no complete event"),
        ("no_state.lcm", "no 'EGO_ROBOT_STATE' channel"),
        ("run", "no LCM log in this directory"),
        ("absent.lcm", "not found"),
    ):
        with pytest.raises(RobotLogError, match=reason) as e:
            read_robot_log(tmp_path / name)
        assert str(e.value).startswith(str(tmp_path / name)), name
    # a log cut off mid-event (the recorder killed) keeps what is complete
    (tmp_path / "cut.lcm").write_bytes(raw[: len(raw) // 2])
    ep = align_robot_episode(tmp_path / "cut.lcm", fk=lambda q: np.tile(np.eye(4), (len(q), 2, 1, 1)))
    assert 5 < len(ep) < 40 and np.all(np.isfinite(ep.actions))
