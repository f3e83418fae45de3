"""LCM channels (config/channels.yaml) and the run's URL.

The table is read on first use (not at import) and kept: ``channel_table()`` maps each channel key
(``robot_state``, ...) to its :class:`ChannelSpec` (base name and message type). A run appends a
suffix to every name (tests give every run its own port and suffix so parallel runs never hear each
other): ``Channels(suffix).robot_state`` or ``Channels(suffix)["robot_state"]``.
"""

from __future__ import annotations

import functools
import importlib
import re
import socket
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

from egohumanoid.paths import config_path

DEFAULT_GROUP = "239.255.76.67"
#: Receive buffer asked for by every process of a run [bytes]: 20 Hz images (150 kB each) plus the
#: 500 Hz streams overflow the kernel's default (~200 kB) when a process is descheduled for a few
#: milliseconds, and UDP then drops messages (the logger loses some). Capped by net.core.rmem_max.
RECV_BUF_BYTES = 4 * 1024 * 1024
_URL_RE = re.compile(r"^udpm://(?P<addr>[0-9.]+):(?P<port>\d+)(\?.*)?$")


class ChannelTableError(ValueError):
    """config/channels.yaml is malformed; the message names the file and the entry."""


@dataclass(frozen=True)
class ChannelSpec:
    key: str  # e.g. "robot_state"
    name: str  # base channel name, e.g. "EGO_ROBOT_STATE" (a run appends its suffix)
    type: str  # LCM message type in package egolcm, e.g. "robot_state_t"


@dataclass(frozen=True)
class ChannelTable:
    lcm_url: str  # the default URL of a run
    channels: dict[str, ChannelSpec]  # key -> spec, in file order

    @property
    def default_port(self) -> int:
        m = _URL_RE.match(self.lcm_url)
        return int(m.group("port")) if m else 7667


def load_channel_table(path: str | Path) -> ChannelTable:
    """Parse a channels YAML (``lcm_url`` + ``channels: {key: {name, type, ...}}``)."""
    path = Path(path)
    with open(path) as f:
        raw = yaml.safe_load(f) or {}
    if not isinstance(raw, dict) or not isinstance(raw.get("channels"), dict) or not raw["channels"]:
        raise ChannelTableError(f"{path}: expected a mapping with 'lcm_url' and a non-empty 'channels' mapping")
    url = raw.get("lcm_url")
    if not isinstance(url, str) or not _URL_RE.match(url):
        raise ChannelTableError(f"{path}: lcm_url {url!r} must look like udpm://239.255.76.67:PORT?ttl=0")
    out = {}
    for key, entry in raw["channels"].items():
        if not isinstance(entry, dict):
            raise ChannelTableError(f"{path}: channel '{key}' must be a mapping with 'name' and 'type'")
        for field in ("name", "type"):
            if not isinstance(entry.get(field), str) or not entry[field]:
                raise ChannelTableError(f"{path}: channel '{key}' has no '{field}' (a non-empty string)")
        out[str(key)] = ChannelSpec(str(key), entry["name"], entry["type"])
    return ChannelTable(url, out)


@functools.lru_cache(maxsize=1)
def channel_table() -> ChannelTable:
    """The project's table (config/channels.yaml), read once on first use."""
    return load_channel_table(config_path("channels.yaml"))


def message_type(key: str):
    """The egolcm class of channel ``key`` (imported on demand: the LCM types are generated at build time)."""
    spec = _spec(key)
    try:
        return getattr(importlib.import_module(f"egolcm.{spec.type}"), spec.type)
    except ImportError as e:
        raise ImportError(
            f"LCM type egolcm.{spec.type} (channel '{key}') is not generated ({e}): "
            "build the project first (make build)"
        ) from e


def _spec(key: str) -> ChannelSpec:
    table = channel_table().channels
    try:
        return table[key]
    except KeyError:
        raise KeyError(f"no channel '{key}' in config/channels.yaml (known: {', '.join(table)})") from None


@dataclass(frozen=True)
class Channels:
    """Channel names of one run (base names from config/channels.yaml + suffix)."""

    suffix: str = ""

    def __getattr__(self, key: str) -> str:
        if key.startswith("__"):
            raise AttributeError(key)
        try:
            return _spec(key).name + self.suffix
        except KeyError as e:
            raise AttributeError(str(e)) from None

    def __getitem__(self, key: str) -> str:
        return _spec(key).name + self.suffix

    def all(self) -> dict[str, str]:
        """{key: name + suffix} for every channel."""
        return {k: s.name + self.suffix for k, s in channel_table().channels.items()}

    def keys_by_name(self) -> dict[str, str]:
        """{name + suffix: key}: what a log reader needs."""
        return {v: k for k, v in self.all().items()}


def lcm_url(port: int | None = None, group: str = DEFAULT_GROUP) -> str:
    """The run's multicast URL, the only one any process or test uses: loopback only (ttl=0), a 4 MB
    receive buffer, by default on the port of config/channels.yaml."""
    if port is None:
        port = channel_table().default_port
    if not 1 <= int(port) <= 65535:
        raise ValueError(f"LCM port must be in 1..65535, got {port}")
    return f"udpm://{group}:{int(port)}?ttl=0&recv_buf_size={RECV_BUF_BYTES}"


def check_url(url: str) -> str:
    """Refuse URLs that could leave the host: only udpm with ttl=0 (or memq) is allowed."""
    if url.startswith("memq://"):
        return url
    m = _URL_RE.match(url)
    if not m or "ttl=0" not in url:
        raise ValueError(f"LCM URL '{url}' must be udpm://239.255.76.67:PORT?ttl=0 (ttl=0 keeps traffic on this host)")
    return url


def connect(url: str):
    """An ``lcm.LCM`` on ``url`` after :func:`check_url` (how every Python process joins a run)."""
    import lcm

    return lcm.LCM(check_url(url))


def free_port() -> int:
    """A UDP port number that is free on this host now (for per-test LCM URLs)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def multicast_available(url: str | None = None, timeout_s: float = 0.5) -> tuple[bool, str]:
    """Whether LCM multicast works here (a message published is heard back). Returns (ok, why)."""
    import lcm

    url = url or lcm_url(free_port())
    try:
        lc = lcm.LCM(url)
    except Exception as e:  # noqa: BLE001 - report any failure to start
        return False, f"LCM could not start on {url}: {e}"
    got: list[bytes] = []
    sub = lc.subscribe("EGO_PROBE", lambda c, d: got.append(d))
    lc.publish("EGO_PROBE", b"probe")
    deadline = time.monotonic() + timeout_s
    while not got and time.monotonic() < deadline:
        lc.handle_timeout(50)
    lc.unsubscribe(sub)
    if got:
        return True, "ok"
    return False, (
        "LCM multicast is not routed here: run inside a private network namespace "
        "(scripts/netns.sh CMD, or `make test`)"
    )
