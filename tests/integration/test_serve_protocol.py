"""``egohumanoid serve`` against the stock openpi client (openpi-client from the package index) and raw
websocket frames: metadata on connect, one reply per observation with the timings, GET /healthz, an
error frame with the reason on bad input, and the server going on for this client and others.
All on loopback inside the private network namespace."""

from __future__ import annotations

import json
import signal

import msgpack
import numpy as np
import pytest
from websockets.sync.client import connect

from egohumanoid import spec
from egohumanoid.policy.openpi.wire import packb, unpackb
from egohumanoid.policy.replay import save_actions
from egohumanoid.serve.process import ServerProcess, healthy

pytestmark = [
    pytest.mark.integration,
    # openpi-client 0.1.2 calls websockets' connect() directly, which websockets 17 deprecates (it works)
    pytest.mark.filterwarnings("ignore:connect\\(\\) must be used as a context manager:DeprecationWarning"),
]
openpi_client = pytest.importorskip(
    "openpi_client.websocket_client_policy",
    reason="openpi-client is installed by scripts/setup.sh (requirements-nodeps.txt)",
)


@pytest.fixture
def served(lcm_netns, tmp_path):
    """A replay policy (row i = i * 1e-4 in dim 0, so a chunk shows which step it starts at) served by the CLI."""
    a = np.zeros((200, spec.ACTION_DIM), np.float32)
    a[:, 0] = np.arange(200) * 1e-4
    path = save_actions(tmp_path / "ramp.npy", a)
    with ServerProcess(f"replay:{path}", tmp_path / "serve.log") as s:
        yield s, a


def _obs(t_us: int) -> dict:
    return {
        "observation/image": np.zeros((224, 224, 3), np.uint8),
        "prompt": "walk forward",
        "egohumanoid/timestamp_us": t_us,
    }


def test_stock_client_gets_metadata_and_one_chunk_per_observation(served):
    s, a = served
    c = openpi_client.WebsocketClientPolicy(host=s.host, port=s.port)
    meta = c.get_server_metadata()
    assert meta["action_horizon"] == 50 and meta["action_dim"] == 18 and meta["policy"].startswith("replay:")
    for k, t_us in enumerate((1_000_000, 1_000_000 + 5 * 50_000, 1_000_000 + 7 * 50_000)):
        r = c.infer(_obs(t_us))
        i = (0, 5, 7)[k]  # the replay's step: (t - t_first) / 50 ms
        assert r["actions"].shape == (50, 18) and r["actions"].dtype == np.float32
        np.testing.assert_array_equal(r["actions"], a[i : i + 50])
        assert r["policy_timing"]["infer_ms"] >= 0 and r["server_timing"]["infer_ms"] >= r["policy_timing"]["infer_ms"]
        assert ("prev_total_ms" in r["server_timing"]) == (k > 0)
    assert healthy(s.host, s.port)


def test_bad_input_gets_an_error_frame_and_the_server_goes_on(served):
    s, a = served
    c = openpi_client.WebsocketClientPolicy(host=s.host, port=s.port)
    other = openpi_client.WebsocketClientPolicy(host=s.host, port=s.port)
    for bad, words in (
        ({"egohumanoid/q": np.zeros(3)}, "'egohumanoid/q' must be a numeric array of shape (29,)"),
        ({"observation/image": np.zeros((224, 224), np.uint8)}, "(H, W, 3) uint8"),
        ({"egohumanoid/timestamp_us": -5}, "must be > 0"),
        ({"egohumanoid/base_quat": np.array([1.0, 1.0, 0, 0])}, "unit quaternion"),
    ):
        with pytest.raises(RuntimeError, match="Error in inference server") as e:
            c.infer(bad)
        assert words in str(e.value)
        assert other.infer(_obs(2_000_000))["actions"].shape == (50, 18), "another client is still served"
    assert c.infer(_obs(2_000_000))["actions"].shape == (50, 18), "the same connection is still served"
    # frames the stock client cannot produce: text, bytes that are not msgpack, an array whose data does not fit
    with connect(s.url, compression=None, proxy=None) as ws:
        assert unpackb(ws.recv(timeout=5))["action_dim"] == 18
        broken = msgpack.packb(
            {"egohumanoid/q": {b"__ndarray__": True, b"data": b"\0" * 8, b"dtype": "<f8", b"shape": [29]}}
        )
        obj = msgpack.packb({"x": {b"__ndarray__": True, b"data": b"", b"dtype": "|O", b"shape": [0]}})
        for frame, words in (
            ("hello", "binary msgpack frame"),
            (b"\xc1\xc1", "not a msgpack message"),
            (broken, "needs 232 data bytes, got 8"),
            (obj, "refused"),
        ):
            ws.send(frame)
            reply = ws.recv(timeout=5)
            assert isinstance(reply, str) and words in reply, reply
        ws.send(packb(_obs(3_000_000)))
        assert unpackb(ws.recv(timeout=5))["actions"].shape == (50, 18)
    s.signal(signal.SIGTERM)
    assert s.proc.wait(timeout=20) == 0
    summ = json.loads(s.summary.read_text())
    assert summ["errors"] == {"observation": 4, "text_frame": 1, "wire": 3}, summ["errors"]
    assert summ["replies"] == 6 and summ["connections"] == 3


def test_a_failing_policy_is_reported_to_the_client(lcm_netns, tmp_path):
    with ServerProcess("scripted:demo", tmp_path / "serve.log") as s:  # needs the palm poses
        c = openpi_client.WebsocketClientPolicy(host=s.host, port=s.port)
        with pytest.raises(RuntimeError, match="needs the wrist poses"):
            c.infer(_obs(1_000_000))
        obs = {**_obs(1_000_000), "egohumanoid/ee_poses_base": np.stack([np.eye(4)] * 2)}
        assert np.all(np.isfinite(c.infer(obs)["actions"]))


def test_bad_arguments_exit_2_with_the_reason(tmp_path):
    import subprocess
    import sys

    for argv, words in (
        (["scripted:dmeo"], "did you mean 'scripted:demo'"),
        (["replay:/nope.npy"], "does not exist"),
        (["scripted:demo", "--port", "70000"], "not a TCP port"),
    ):
        r = subprocess.run(
            [sys.executable, "-m", "egohumanoid.cli", "serve", *argv], capture_output=True, text=True, timeout=60
        )
        assert r.returncode == 2 and words in r.stderr, r.stderr


def test_bench_serve_reports_the_round_trip_against_a_local_call(lcm_netns):
    import subprocess
    import sys

    r = subprocess.run(
        [sys.executable, "-m", "egohumanoid.cli", "bench", "serve", "--json", "-n", "30"],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    for key in ("round_trip_ms", "stock_client_round_trip_ms", "server_infer_ms", "local_infer_ms"):
        assert 0 < out[key]["p50"] <= out[key]["p99"], (key, out[key])
    assert out["round_trip_ms"]["p50"] > out["server_infer_ms"]["p50"] > out["server_policy_infer_ms"]["p50"]
    assert out["observation_bytes"] > 224 * 224 * 3 and out["reply_bytes"] > 50 * 18 * 4


class _Gate:
    """A policy whose first call blocks until ``release`` is set; chunks are filled with the frame number."""

    name = "gate"

    def __init__(self):
        import threading

        self.release, self.calls = threading.Event(), 0

    def reset(self) -> None:
        pass

    def infer(self, obs) -> np.ndarray:
        self.calls += 1
        if self.calls == 1:
            self.release.wait(30)
        return np.full((50, 18), float(obs.seq), np.float32)


def test_a_late_reply_is_never_used_and_the_client_reconnects(lcm_netns):
    from egohumanoid.policy.base import Observation, PolicyUnavailable
    from egohumanoid.policy.openpi.remote import OpenpiRemotePolicy, RemoteConfig
    from egohumanoid.serve.server import PolicyServer

    gate = _Gate()
    with PolicyServer(gate, port=0).start() as srv:
        pol = OpenpiRemotePolicy(srv.url, RemoteConfig(reply_timeout_s=2.0, reconnect_interval_s=0.01))
        obs = [
            Observation(timestamp_us=1_000_000 + 50_000 * i, seq=i, image=np.zeros((224, 224, 3), np.uint8))
            for i in range(3)
        ]
        with pytest.raises(PolicyUnavailable, match="no reply within 2000 ms"):
            pol.infer(obs[1])  # the server is stuck on it
        gate.release.set()  # its (late) answer for frame 1 now goes to a closed connection
        chunk = pol.infer(obs[2])
        assert np.all(chunk == 2), "the answer to frame 2, not the late one for frame 1"
        assert pol.counts["timeouts"] == 1 and pol.counts["connects"] == 2 and pol.counts["replies"] == 1
        assert pol.stats()["round_trip_ms"]["max"] < 2000


def test_no_server_is_unavailable_and_reconnects_are_rate_limited(lcm_netns):
    import socket

    from egohumanoid.policy.base import Observation, PolicyUnavailable
    from egohumanoid.policy.openpi.remote import OpenpiRemotePolicy, RemoteConfig

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    pol = OpenpiRemotePolicy(f"ws://127.0.0.1:{port}", RemoteConfig(reconnect_interval_s=60.0))
    o = Observation(timestamp_us=1, seq=0, image=None)
    with pytest.raises(PolicyUnavailable, match="cannot connect"):
        pol.infer(o)
    with pytest.raises(PolicyUnavailable, match="next attempt in"):
        pol.infer(o)
    assert pol.counts["connect_failures"] == 1 and pol.counts["requests"] == 0


def test_run_refuses_a_remote_host_it_cannot_reach_from_its_private_namespace(lcm_netns):
    import subprocess
    import sys

    r = subprocess.run(
        [sys.executable, "-m", "egohumanoid.cli", "run", "--policy", "openpi:ws://10.255.0.1:8000", "--duration", "1"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and "add --no-netns" in r.stderr, r.stderr[-2000:]
