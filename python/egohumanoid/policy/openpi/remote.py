"""``openpi:ws://HOST:PORT``: a policy served over openpi's websocket protocol (a pi0.5 by openpi's
``serve_policy.py`` on a GPU machine, or ``egohumanoid serve``), used like any local policy.

Each ``infer`` sends one observation (config/policy.yaml ``openpi``: the image key and size, the
prompt key and text, whether to add the project's state fields) and waits at most
``reply_timeout_s`` for the reply. Whatever goes wrong (no server, a refused handshake, a slow
reply, a closed connection, an error frame, a reply that is not a finite (CHUNK_LENGTH, ACTION_DIM) chunk) raises
``PolicyUnavailable``: the client publishes no chunk, so the controller goes to HOLD after its
chunk timeout and never runs on a stale chunk; a late reply is never used (the connection it
would arrive on is closed). The next ``infer`` reconnects, at most every ``reconnect_interval_s``.
Round-trip, server and policy times and the failures are kept for the run's report (``stats()``).

Query parameters override the config for one run: ``openpi:ws://gpu-box:8000?prompt=walk%20to%20the%20bed``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import difflib
import ipaddress
import logging
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import parse_qsl, urlsplit, urlunsplit

import numpy as np
from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidURI
from websockets.sync.client import ClientConnection, connect

from egohumanoid import spec
from egohumanoid.config import ConfigError, load_dataclass, load_yaml
from egohumanoid.paths import CONFIG_DIR
from egohumanoid.policy.base import Observation, PolicyUnavailable
from egohumanoid.policy.openpi.health import healthy
from egohumanoid.policy.openpi.observation import OpenpiKeys, to_openpi
from egohumanoid.policy.openpi.wire import WireError, packb, unpackb
from egohumanoid.policy_input import IMAGE_SIZE_PX

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RemoteConfig:
    image_key: str = "observation/image"  # observation key of the head image
    prompt_key: str = "prompt"  # observation key of the language instruction
    prompt: str = ""  # the instruction sent with every observation
    resize_image: bool = True  # resize (keeping the aspect, padded) to policy_input.IMAGE_SIZE_PX before sending
    send_state: bool = True  # add the project's fields (time, joints, palm poses) under state_prefix
    state_prefix: str = "egohumanoid/"
    connect_timeout_s: float = 1.0  # TCP + websocket handshake + metadata frame
    reply_timeout_s: float = 0.5  # wait this long for a reply, then drop it and reconnect; below the
    # controller's chunk.max_age_ms, so no late chunk is ever sent
    reconnect_interval_s: float = 0.5  # at most one connection attempt per this interval
    max_message_bytes: int = 64 * 2**20  # largest reply accepted

    def __post_init__(self):
        for f in ("connect_timeout_s", "reply_timeout_s", "reconnect_interval_s"):
            if not getattr(self, f) > 0:
                raise ConfigError(f"openpi.{f} must be > 0, got {getattr(self, f)}")
        if not self.state_prefix:
            raise ConfigError("openpi.state_prefix must not be empty (it separates the project's fields)")

    @property
    def keys(self) -> OpenpiKeys:
        return OpenpiKeys(image=self.image_key, prompt=self.prompt_key, state_prefix=self.state_prefix)


def _typed(cfg: RemoteConfig, key: str, raw: str):
    fields = {f.name: f for f in dataclasses.fields(cfg)}
    if key not in fields:
        close = difflib.get_close_matches(key, list(fields), n=1)
        raise ConfigError(
            f"openpi URL parameter '{key}' is not a setting"
            + (f" (did you mean '{close[0]}'?)" if close else f"; known: {', '.join(fields)}")
        )
    kind = type(getattr(cfg, key))
    try:
        if kind is bool:
            if raw.lower() not in ("1", "0", "true", "false", "yes", "no"):
                raise ValueError(raw)
            return raw.lower() in ("1", "true", "yes")
        return kind(raw)
    except ValueError:
        raise ConfigError(f"openpi URL parameter {key}={raw!r} is not a {kind.__name__}") from None


def parse_spec(arg: str, config_path: str | Path | None = None) -> tuple[str, RemoteConfig]:
    """``ws://HOST:PORT[/path][?key=value...]`` -> (the URL without the query, the config with the overrides)."""
    u = urlsplit(arg)
    if u.scheme not in ("ws", "wss") or not u.hostname:
        raise ValueError(f"openpi policy '{arg}': use openpi:ws://HOST:PORT (e.g. openpi:ws://127.0.0.1:8000)")
    try:
        u.port  # noqa: B018 - reading it validates the port
    except ValueError as e:
        raise ValueError(f"openpi policy '{arg}': {e}") from None
    cfg = load_yaml(RemoteConfig, config_path or CONFIG_DIR / "policy.yaml", "openpi")
    over = {k: _typed(cfg, k, v) for k, v in parse_qsl(u.query, keep_blank_values=True)}
    if over:
        cfg = load_dataclass(RemoteConfig, {**dataclasses.asdict(cfg), **over}, "openpi")
    return urlunsplit((u.scheme, u.netloc, u.path, "", "")), cfg


def _jsonable(v):
    """Server metadata for a JSON report: arrays as lists, bytes and other objects as strings."""
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return v.tolist() if v.size <= 64 else f"array {v.dtype} {v.shape}"
    if isinstance(v, np.generic):
        return v.item()
    return v if isinstance(v, (str, int, float, bool, type(None))) else str(v)


class _Series:
    def __init__(self):
        self.v: deque[float] = deque(maxlen=100_000)

    def add(self, x: float) -> None:
        self.v.append(float(x))

    def summary(self) -> dict:
        if not self.v:
            return {}
        a = np.asarray(self.v)
        return {
            "n": int(a.size),
            "mean": float(a.mean()),
            "p50": float(np.percentile(a, 50)),
            "p99": float(np.percentile(a, 99)),
            "max": float(a.max()),
        }


def check_server(url: str, in_private_netns: bool) -> str | None:
    """Before a run: a ValueError when the server cannot be reachable at all (another host, but the run's
    private network namespace reaches only loopback); a warning text when it does not answer GET /healthz
    now (the client keeps trying: the robot stays idle until it answers); None when it is up."""
    host, port = urlsplit(url).hostname, urlsplit(url).port or 80
    try:
        local = host == "localhost" or ipaddress.ip_address(host).is_loopback
    except ValueError:
        local = False
    if in_private_netns and not local:
        raise ValueError(
            f"{url} is not on this machine, but the run's private network namespace reaches only "
            "loopback: add --no-netns (LCM still stays on this host, ttl=0) or forward the port to "
            "127.0.0.1 (e.g. ssh -L)"
        )
    if not healthy(host, port):
        return (
            f"no policy server answers GET http://{host}:{port}/healthz yet; the client keeps trying "
            "(the controller stays idle until chunks arrive)"
        )
    return None


class OpenpiRemotePolicy:
    """A remote policy behind openpi's websocket protocol. One connection, one request at a time."""

    def __init__(self, url: str, cfg: RemoteConfig = RemoteConfig()):
        self.url, self.cfg = url, cfg
        self.name = f"openpi:{url}"
        self.metadata: dict | None = None
        self._ws: ClientConnection | None = None
        self._next_connect = 0.0
        self._episode_start = True
        self.counts = {
            "requests": 0,
            "replies": 0,
            "connects": 0,
            "connect_failures": 0,
            "timeouts": 0,
            "disconnects": 0,
            "server_errors": 0,
            "bad_replies": 0,
        }
        self.last_error = ""
        self.round_trip_ms, self.server_ms, self.policy_ms = _Series(), _Series(), _Series()

    # ---- connection --------------------------------------------------------------------------------
    def _fail(self, counter: str, why: str, close: bool) -> PolicyUnavailable:
        self.counts[counter] += 1
        self.last_error = why
        if close:
            self.close()
        return PolicyUnavailable(f"{self.name}: {why}")

    def _connect(self) -> ClientConnection:
        now = time.monotonic()
        if now < self._next_connect:
            raise PolicyUnavailable(
                f"{self.name}: not connected ({self.last_error}); next attempt in {self._next_connect - now:.2f} s"
            )
        self._next_connect = now + self.cfg.reconnect_interval_s
        try:
            ws = connect(
                self.url,
                open_timeout=self.cfg.connect_timeout_s,
                compression=None,
                proxy=None,
                legacy=True,
                max_size=self.cfg.max_message_bytes,
                close_timeout=0.2,
            )
        except (OSError, TimeoutError, InvalidHandshake, InvalidURI) as e:
            raise self._fail("connect_failures", f"cannot connect ({type(e).__name__}: {e})", False) from None
        try:
            meta = ws.recv(timeout=self.cfg.connect_timeout_s)
            self.metadata = unpackb(meta) if isinstance(meta, bytes) else None
        except (TimeoutError, ConnectionClosed, WireError) as e:
            ws.close()
            raise self._fail(
                "connect_failures", f"no metadata frame after connecting ({type(e).__name__}: {e})", False
            ) from None
        if not isinstance(self.metadata, dict):
            ws.close()
            raise self._fail(
                "connect_failures", "the first frame is not a msgpack map (is this an openpi server?)", False
            )
        self.counts["connects"] += 1
        log.info("connected to %s: %s", self.url, self.metadata)
        self._ws = ws
        return ws

    def close(self) -> None:
        if self._ws is not None:
            # a broken connection may fail to close cleanly; it is dropped anyway
            with contextlib.suppress(Exception):
                self._ws.close()
            self._ws = None

    # ---- Policy ------------------------------------------------------------------------------------
    def reset(self) -> None:
        self._episode_start = True  # the next observation tells a project server to reset its policy

    def infer(self, observation: Observation) -> np.ndarray:
        ws = self._ws or self._connect()
        c = self.cfg
        obs = to_openpi(
            observation, c.keys, c.prompt, (IMAGE_SIZE_PX, IMAGE_SIZE_PX) if c.resize_image else None, c.send_state
        )
        if c.send_state and self._episode_start:
            obs[c.state_prefix + "episode_start"] = True
        self.counts["requests"] += 1
        t0 = time.perf_counter()
        try:
            ws.send(packb(obs))
            reply = ws.recv(timeout=c.reply_timeout_s)
        except TimeoutError:
            raise self._fail(
                "timeouts", f"no reply within {c.reply_timeout_s * 1e3:.0f} ms (reply_timeout_s)", True
            ) from None
        except (ConnectionClosed, OSError) as e:
            raise self._fail("disconnects", f"connection lost ({type(e).__name__}: {e})", True) from None
        rt_ms = (time.perf_counter() - t0) * 1e3
        if isinstance(reply, str):
            raise self._fail("server_errors", f"the server refused the observation: {reply.strip()[-500:]}", False)
        try:
            d = unpackb(reply)
            actions = np.asarray(d["actions"], dtype=np.float32)
        except (WireError, KeyError, TypeError, ValueError) as e:
            raise self._fail(
                "bad_replies", f"reply is not a map with 'actions' ({type(e).__name__}: {e})", True
            ) from None
        if actions.shape != (spec.CHUNK_LENGTH, spec.ACTION_DIM) or not np.all(np.isfinite(actions)):
            raise self._fail(
                "bad_replies",
                f"reply actions of shape {actions.shape}, expected "
                f"({spec.CHUNK_LENGTH}, {spec.ACTION_DIM}) finite (check the server's output "
                f"transform: {spec.ACTION_DIM} dims, horizon {spec.CHUNK_LENGTH})",
                False,
            )
        self._episode_start = False
        self.counts["replies"] += 1
        self.round_trip_ms.add(rt_ms)
        for series, key in ((self.server_ms, "server_timing"), (self.policy_ms, "policy_timing")):
            t = d.get(key)
            if isinstance(t, dict) and isinstance(t.get("infer_ms"), (int, float)):
                series.add(t["infer_ms"])
        return actions

    def stats(self) -> dict:
        return {
            "url": self.url,
            "server_metadata": _jsonable(self.metadata),
            **self.counts,
            "last_error": self.last_error,
            "round_trip_ms": self.round_trip_ms.summary(),
            "server_infer_ms": self.server_ms.summary(),
            "policy_infer_ms": self.policy_ms.summary(),
        }
