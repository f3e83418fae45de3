"""LCM channel names (config/channels.yaml) and the run's URL, with a per-run suffix."""

from __future__ import annotations

import re
import time
from dataclasses import dataclass

import yaml

from egohumanoid.paths import config_path

with open(config_path("channels.yaml")) as _f:
    _CH = yaml.safe_load(_f)

DEFAULT_LCM_URL: str = _CH["lcm_url"]
_URL_RE = re.compile(r"^udpm://(?P<addr>[0-9.]+):(?P<port>\d+)(\?.*)?$")


@dataclass(frozen=True)
class Channels:
    """Channel names of one run (base names from config/channels.yaml + suffix)."""

    suffix: str = ""

    def __getattr__(self, key: str) -> str:
        try:
            return _CH["channels"][key]["name"] + self.suffix
        except KeyError:
            raise AttributeError(f"no channel '{key}' in config/channels.yaml "
                                 f"(known: {', '.join(_CH['channels'])})") from None

    def all(self) -> dict[str, str]:
        return {k: v["name"] + self.suffix for k, v in _CH["channels"].items()}


#: Receive buffer asked for by every process of a run [bytes]: 20 Hz images (150 kB each) plus the
#: 500 Hz streams overflow the kernel's default (~200 kB) when a process is descheduled for a few
#: milliseconds, and UDP then drops messages (the logger loses some). Capped by net.core.rmem_max.
RECV_BUF_BYTES = 4 * 1024 * 1024


def lcm_url(port: int | None = None) -> str:
    """The run's multicast URL (loopback only with ttl=0; a 4 MB receive buffer), by default on the
    port of config/channels.yaml."""
    if port is None:
        m = _URL_RE.match(DEFAULT_LCM_URL)
        port = int(m.group("port")) if m else 7667
    return f"udpm://239.255.76.67:{int(port)}?ttl=0&recv_buf_size={RECV_BUF_BYTES}"


def check_url(url: str) -> str:
    """Refuse URLs that could leave the host: only udpm with ttl=0 (or memq) is allowed."""
    if url.startswith("memq://"):
        return url
    m = _URL_RE.match(url)
    if not m or "ttl=0" not in url:
        raise ValueError(f"LCM URL '{url}' must be udpm://239.255.76.67:PORT?ttl=0 (ttl=0 keeps traffic on this host)")
    return url


def wall_us() -> int:
    """CLOCK_REALTIME [us]: the controller's wall clock base (cpp/include/egohumanoid/clock.hpp)."""
    return time.time_ns() // 1000


def monotonic_us() -> int:
    return time.monotonic_ns() // 1000
