"""The transport layer (python/egohumanoid/transport): the channel table, the one URL builder, message
builders and validators, the log reader, bounded statistics and the controller's command line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from egohumanoid.paths import CONFIG_DIR, REPO_ROOT
from egohumanoid.transport import channels as chmod
from egohumanoid.transport.channels import (
    Channels,
    ChannelTableError,
    channel_table,
    check_url,
    lcm_url,
    load_channel_table,
)
from egohumanoid.transport.stats import RunningStats


def test_importing_the_layer_reads_no_file():
    """The table is read on first use, not at import (an import must not fail on a missing config)."""
    code = (
        "import egohumanoid.transport.channels as c, egohumanoid.transport.log, egohumanoid.transport.messages, "
        "egohumanoid.transport.controller_process, egohumanoid.transport.recorder, egohumanoid.transport.clock, "
        "egohumanoid.transport.stats\n"
        "assert c.channel_table.cache_info().currsize == 0, 'read at import'\n"
        "c.Channels('_X').robot_state\n"
        "assert c.channel_table.cache_info().currsize == 1\n"
        "import sys; assert 'lcm' not in sys.modules and 'egolcm' not in sys.modules, 'LCM imported at import'"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO_ROOT)
    assert r.returncode == 0, r.stderr


def test_the_table_has_every_channel_with_its_type():
    raw = yaml.safe_load((CONFIG_DIR / "channels.yaml").read_text())
    table = channel_table()
    assert list(table.channels) == list(raw["channels"])
    for key, spec in table.channels.items():
        assert (spec.name, spec.type) == (raw["channels"][key]["name"], raw["channels"][key]["type"])
    assert Channels("_S").robot_state == raw["channels"]["robot_state"]["name"] + "_S"
    assert Channels("_S")["camera_rgb"] == Channels("_S").camera_rgb
    assert Channels("_S").keys_by_name()[Channels("_S").sim_clock] == "sim_clock"
    with pytest.raises(AttributeError, match="no channel 'robot_stat'"):
        Channels().robot_stat  # noqa: B018


def test_message_types_come_from_the_table():
    pytest.importorskip("egolcm", reason="LCM types not generated (make build)")
    for key, spec in channel_table().channels.items():
        assert chmod.message_type(key).__name__ == spec.type


@pytest.mark.parametrize(
    "entry, message",
    [
        ("{name: EGO_X}", "channel 'x' has no 'type'"),
        ("{type: x_t}", "channel 'x' has no 'name'"),
        ("EGO_X", "channel 'x' must be a mapping"),
    ],
)
def test_a_malformed_table_names_the_file_and_channel(tmp_path, entry, message):
    p = tmp_path / "channels.yaml"
    p.write_text(f'lcm_url: "udpm://239.255.76.67:7667?ttl=0"\nchannels:\n  x: {entry}\n')
    with pytest.raises(ChannelTableError, match=message) as e:
        load_channel_table(p)
    assert str(p) in str(e.value)


def test_one_url_for_every_process():
    """The controller tests, the benchmark and real runs all get the same form: ttl=0 and a 4 MB buffer
    (lcm_util.lcm_url used to leave the buffer out)."""
    assert lcm_url(17001) == f"udpm://239.255.76.67:17001?ttl=0&recv_buf_size={chmod.RECV_BUF_BYTES}"
    assert lcm_url() == lcm_url(channel_table().default_port) and channel_table().default_port == 7667
    assert check_url(lcm_url(17001)) == lcm_url(17001)
    with pytest.raises(ValueError, match="ttl=0"):
        check_url("udpm://239.255.76.67:7667")
    with pytest.raises(ValueError, match="1..65535"):
        lcm_url(70000)


def test_the_controller_command_line(tmp_path):
    from egohumanoid.transport.controller_process import ControllerProcess, controller_binary

    url = lcm_url(17002)
    cp = ControllerProcess(url, "_T", clock="sim", log_dir=tmp_path, config_overrides={"blend": {"test_key": 1}})
    assert cp.command[0] == str(controller_binary())
    args = dict(zip(cp.command[1::2], cp.command[2::2]))
    assert args["--lcm-url"] == url and args["--channel-suffix"] == "_T" and args["--clock"] == "sim"
    written = yaml.safe_load(Path(args["--config"]).read_text())
    assert written["blend"]["test_key"] == 1
    assert written["model"]["urdf"].startswith(str(REPO_ROOT)), "paths stay valid from the log folder"
    assert cp.log_path == (tmp_path / "ego_controller_T.log").resolve()
    with pytest.raises(ValueError, match="clock"):
        ControllerProcess(url, clock="gps")
    with pytest.raises(ValueError, match="ttl=0"):
        ControllerProcess("udpm://239.255.76.67:7667")


def test_the_launcher_starts_the_controller_through_it():
    """One way to start the controller: the launcher has no command line of its own for it."""
    import inspect

    from egohumanoid.deploy import launcher

    src = inspect.getsource(launcher.Launcher.start_controller)
    assert "ControllerProcess(" in src and "--lcm-url" not in src


# ---- messages -------------------------------------------------------------------------------------
def test_state_and_chunk_builders_round_trip():
    pytest.importorskip("egolcm", reason="LCM types not generated (make build)")
    from egohumanoid.transport.messages import chunk_message, state_message
    from egolcm import action_chunk_t, robot_state_t

    q = np.linspace(-1, 1, 29)
    m = robot_state_t.decode(state_message(123, q, base_quat=(0, 1, 0, 0), seq=7).encode())
    assert (m.timestamp_us, m.seq) == (123, 7) and np.allclose(m.q, q) and list(m.base_quat) == [0, 1, 0, 0]
    assert list(m.dq) == [0.0] * 29 and list(m.hand_q) == [0.0] * 14
    a = np.arange(50 * 18, dtype=np.float32).reshape(50, 18)
    c = action_chunk_t.decode(chunk_message(a, 3, 1000, policy="p", inference_ms=2.5).encode())
    assert (c.seq, c.obs_timestamp_us, c.publish_timestamp_us, c.num_steps, c.action_dim) == (3, 1000, 1000, 50, 18)
    assert np.array_equal(np.asarray(c.actions, np.float32), a) and c.policy == "p"
    with pytest.raises(ValueError, match="2-D"):
        chunk_message(np.zeros(18), 1, 1)


def test_one_quaternion_tolerance():
    pytest.importorskip("egolcm", reason="LCM types not generated (make build)")
    from egohumanoid.transport.messages import QUAT_NORM_TOLERANCE, check_robot_state, state_message

    tol = QUAT_NORM_TOLERANCE
    assert tol == 1e-3  # cpp/src/lcm_bridge/lcm_bridge.cpp rejects the same states
    assert check_robot_state(state_message(1, base_quat=(1 + 0.5 * tol, 0, 0, 0))) is None
    reason, detail = check_robot_state(state_message(1, base_quat=(1 + 1.5 * tol, 0, 0, 0)))
    assert reason == "range" and "unit quaternion" in detail
    assert check_robot_state(state_message(1, base_quat=(float("nan"), 0, 0, 0)))[0] == "nonfinite"
    assert check_robot_state(state_message(0))[0] == "range"


def test_image_checks():
    pytest.importorskip("egolcm", reason="LCM types not generated (make build)")
    from egohumanoid.transport.messages import check_image, image_array, image_message

    rgb = np.random.default_rng(0).integers(0, 255, (4, 6, 3), dtype=np.uint8)
    m = image_message(5, 1, rgb, "rgb8", 1.0, 1.0, 3.0, 2.0)
    assert check_image(m, "rgb8", 6, 4) is None and np.array_equal(image_array(m), rgb)
    assert check_image(m, "rgb8", 224, 224)[0] == "size"
    assert check_image(m, "depth32f")[0] == "encoding"
    d = image_message(5, 1, np.full((4, 6), 1.5), "depth32f", 1.0, 1.0, 3.0, 2.0)
    assert check_image(d, "depth32f") is None and image_array(d).dtype == np.float32
    m.data = m.data[:-1]
    assert check_image(m, "rgb8")[0] == "size"


# ---- log reader -----------------------------------------------------------------------------------
def test_read_log_by_key_with_suffix_and_offsets(tmp_path):
    lcm = pytest.importorskip("lcm")
    pytest.importorskip("egolcm", reason="LCM types not generated (make build)")
    from egohumanoid.transport.log import (
        LogError,
        detect_suffix,
        find_log,
        is_lcm_log,
        iter_events,
        read_events_at,
        read_log,
    )
    from egohumanoid.transport.messages import chunk_message, state_message

    ch = Channels("_L1")
    path = tmp_path / "run" / "lcm.log"
    path.parent.mkdir()
    log = lcm.EventLog(str(path), "w", overwrite=True)
    log.write_event(10, ch.robot_state, state_message(100, seq=1).encode())
    log.write_event(11, "SOMEONE_ELSE", b"x")
    log.write_event(12, ch.action_chunk, chunk_message(np.zeros((50, 18)), 4, 100).encode())
    log.write_event(13, ch.robot_state, b"\x00garbage")
    log.close()
    assert is_lcm_log(path) and find_log(path.parent) == path
    got = list(read_log(path, "_L1"))
    assert [(k, t) for k, t, _ in got] == [("robot_state", 10), ("action_chunk", 12), ("robot_state", 13)]
    assert got[0][2].seq == 1 and got[1][2].seq == 4 and got[2][2] is None
    assert [k for k, _, _ in read_log(path, "_L1", ("action_chunk",))] == ["action_chunk"]
    assert list(read_log(path, "")) == [], "another suffix hears nothing"
    events = list(iter_events(path))
    assert detect_suffix({c for _, c, _, _ in events}) == "_L1"
    assert list(read_events_at(path, [events[2][0], events[0][0]])) == [events[2][3], events[0][3]]
    with pytest.raises(LogError, match="no LCM log"):
        find_log(_empty_dir(tmp_path))


def _empty_dir(tmp_path):
    d = tmp_path / "empty"
    d.mkdir()
    return d


# ---- bounded statistics ---------------------------------------------------------------------------
def test_running_stats_are_bounded_and_exact_where_they_say():
    s = RunningStats(window=100)
    assert s.summary() == {}
    x = np.arange(100_000, dtype=float)
    for v in x:
        s.add(v)
    out = s.summary()
    assert out["n"] == 100_000 and out["mean"] == pytest.approx(x.mean()) and out["max"] == x.max()
    assert np.array_equal(s.recent(), x[-100:]), "the window holds the newest samples, oldest first"
    assert out["p50"] == pytest.approx(np.percentile(x[-100:], 50))
    assert s._ring.size == 100, "memory does not grow with the samples"
    with pytest.raises(ValueError):
        RunningStats(0)


def test_a_chunk_is_stamped_at_the_send_after_its_encode():
    """encode_chunk_at_send puts the clock's reading after the encode into publish_timestamp_us and
    changes nothing else (the offset is action_chunk_t's field order)."""
    import numpy as np

    from egohumanoid.transport.messages import chunk_message, encode_chunk_at_send
    from egolcm import action_chunk_t

    a = np.arange(50 * 18, dtype=np.float32).reshape(50, 18)
    m = chunk_message(a, seq=7, obs_timestamp_us=1_000, publish_timestamp_us=1_000, policy="p", inference_ms=3.5)
    reads = []

    def clock():
        reads.append(123_456_789)
        return reads[-1]

    out = action_chunk_t.decode(encode_chunk_at_send(m, clock))
    assert reads and out.publish_timestamp_us == 123_456_789
    assert (out.seq, out.obs_timestamp_us, out.policy, out.inference_ms) == (7, 1_000, "p", 3.5)
    assert np.array_equal(np.asarray(out.actions, np.float32), a)
