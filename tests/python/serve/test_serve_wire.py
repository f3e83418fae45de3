"""The openpi wire format and observation keys (no network): our msgpack-numpy against openpi-client's,
checks on what a peer sends, the Observation <-> openpi dict mapping, and ``openpi:`` specs."""

from __future__ import annotations

import msgpack
import numpy as np
import pytest

from egohumanoid.config import ConfigError
from egohumanoid.policy.base import Observation
from egohumanoid.policy.openpi.observation import ObservationError, OpenpiKeys, from_openpi, resize_with_pad, to_openpi
from egohumanoid.policy.openpi.remote import RemoteConfig, parse_spec
from egohumanoid.policy.openpi.wire import WireError, packb, unpackb
from egohumanoid.policy.registry import make_policy

openpi_np = pytest.importorskip(
    "openpi_client.msgpack_numpy", reason="openpi-client is installed by scripts/setup.sh (requirements-nodeps.txt)"
)

MESSAGE = {
    "actions": np.arange(900, dtype=np.float32).reshape(50, 18),
    "img": np.zeros((4, 5, 3), np.uint8),
    "flags": np.array([True, False]),
    "names": np.array(["a", "bc"]),
    "t": np.int64(7),
    "x": np.float32(0.5),
    "nested": {"policy_timing": {"infer_ms": 1.5}, "list": [1, "two", np.arange(3.0)]},
    "prompt": "walk",
}


def _same(a, b):
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b)
        for k in a:
            _same(a[k], b[k])
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _same(x, y)
    elif isinstance(a, (np.ndarray, np.generic)):
        assert type(b) is type(a) and b.dtype == a.dtype and np.array_equal(a, b)
    else:
        assert a == b and type(a) is type(b)


@pytest.mark.parametrize("enc,dec", [(packb, openpi_np.unpackb), (openpi_np.packb, unpackb), (packb, unpackb)])
def test_messages_cross_between_our_encoding_and_openpi_clients(enc, dec):
    _same(MESSAGE, dec(enc(MESSAGE)))


def test_the_bytes_are_openpis():
    assert packb(MESSAGE) == openpi_np.packb(MESSAGE)


@pytest.mark.parametrize("value", [np.array([object()]), np.zeros(2, dtype=[("a", "f4")]), np.array([1j])])
def test_object_structured_and_complex_arrays_are_refused(value):
    with pytest.raises(WireError, match="cannot send"):
        packb({"v": value})


@pytest.mark.parametrize(
    "arr,words",
    [
        ({b"__ndarray__": True, b"data": b"\0" * 3, b"dtype": "<f4", b"shape": [1]}, "needs 4 data bytes, got 3"),
        ({b"__ndarray__": True, b"data": b"", b"dtype": "|O", b"shape": [0]}, "refused"),
        ({b"__ndarray__": True, b"data": b"", b"dtype": "nonsense", b"shape": [0]}, "not a numpy dtype"),
        ({b"__ndarray__": True, b"data": b"", b"dtype": "<f4", b"shape": [-1]}, "non-negative"),
        ({b"__ndarray__": True, b"data": "text", b"dtype": "<f4", b"shape": [1]}, "expected bytes"),
    ],
)
def test_malformed_arrays_say_what_is_wrong(arr, words):
    with pytest.raises(WireError, match=words.replace("(", r"\(")):
        unpackb(msgpack.packb({"a": arr}))


def test_garbage_is_a_wire_error():
    for data in (b"\xc1", packb({"a": 1}) + b"\x01", "text"):
        with pytest.raises(WireError):
            unpackb(data)


def test_observation_round_trip_keeps_every_field():
    rng = np.random.default_rng(0)
    obs = Observation(
        timestamp_us=123_456,
        seq=9,
        image=rng.integers(0, 255, (224, 224, 3), dtype=np.uint8),
        q=rng.normal(size=29),
        hand_q=rng.normal(size=14),
        base_pos=rng.normal(size=3),
        base_quat=np.array([1.0, 0, 0, 0]),
        ee_poses_base=rng.normal(size=(2, 4, 4)),
    )
    keys = OpenpiKeys()
    d = unpackb(packb(to_openpi(obs, keys, "pick up the box", (224, 224))))
    assert d["prompt"] == "pick up the box" and d["observation/image"].shape == (224, 224, 3)
    back = from_openpi(d, keys)
    for f in ("timestamp_us", "seq"):
        assert getattr(back, f) == getattr(obs, f)
    for f in ("image", "q", "hand_q", "base_pos", "base_quat", "ee_poses_base"):
        np.testing.assert_array_equal(getattr(back, f), getattr(obs, f))
    assert back.extras == {"prompt": "pick up the box"}
    only = to_openpi(obs, OpenpiKeys(image="observation/exterior_image_1_left"), "p", None, send_state=False)
    assert set(only) == {"prompt", "observation/exterior_image_1_left"}


def test_without_a_timestamp_the_server_stamps_the_observation():
    assert from_openpi({"prompt": "x"}, OpenpiKeys(), now_us=42).timestamp_us == 42


def test_images_are_resized_keeping_the_aspect_with_bars():
    img = np.full((540, 960, 3), 200, np.uint8)  # the ZED X Mini's 960 x 540
    out = resize_with_pad(img, 224, 224)
    assert out.shape == (224, 224, 3) and out[0, 112].tolist() == [0, 0, 0] and out[112, 112].tolist() == [200] * 3


@pytest.mark.parametrize(
    "d,words",
    [
        ({"egohumanoid/q": np.zeros(28)}, "shape (29,)"),
        ({"egohumanoid/q": np.full(29, np.nan)}, "non-finite"),
        ({"egohumanoid/seq": "3"}, "must be an integer"),
        ({"observation/image": np.zeros((4, 4, 3), np.float32)}, "uint8"),
        ({1: 2}, "keys must be strings"),
        ([1, 2], "must be a map"),
    ],
)
def test_bad_observations_name_the_key(d, words):
    with pytest.raises(ObservationError, match=words.replace("(", r"\(").replace(")", r"\)")):
        from_openpi(d, OpenpiKeys())


def test_openpi_specs_take_overrides_from_the_query():
    url, cfg = parse_spec("ws://gpu-box:8000?prompt=walk%20to%20the%20bed&reply_timeout_s=0.3&send_state=false")
    assert url == "ws://gpu-box:8000" and cfg.prompt == "walk to the bed" and cfg.reply_timeout_s == 0.3
    assert cfg.send_state is False and cfg.image_key == "observation/image"
    pol = make_policy("openpi:ws://127.0.0.1:1")  # builds without connecting
    assert pol.name == "openpi:ws://127.0.0.1:1" and pol.metadata is None


@pytest.mark.parametrize(
    "arg,words",
    [
        ("http://h:1", "use openpi:ws://HOST:PORT"),
        ("ws://h:99999", "out of range"),
        ("ws://h:1?promt=x", "did you mean 'prompt'"),
        ("ws://h:1?reply_timeout_s=soon", "not a float"),
        ("ws://h:1?reply_timeout_s=0", "must be > 0"),
        ("ws://h:1?resize_image=sometimes", "resize_image"),
    ],
)
def test_bad_openpi_specs_say_what_to_fix(arg, words):
    with pytest.raises((ValueError, ConfigError), match=words):
        parse_spec(arg)


def test_a_typo_in_the_kind_suggests_openpi():
    with pytest.raises(ValueError, match="did you mean 'openpi:...'"):
        make_policy("opnpi:ws://h:1")


def test_the_shipped_config_loads():
    assert parse_spec("ws://h:1")[1] == RemoteConfig(), "config/policy.yaml openpi: and the defaults agree"
