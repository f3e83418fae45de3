"""A websocket server speaking openpi's policy protocol for any project Policy.

The protocol (openpi's ``serving/websocket_policy_server.py`` and ``openpi_client``):

- on connect the server sends one binary frame, the metadata (a msgpack map);
- then each binary frame from the client is one observation (openpi msgpack-numpy, see wire.py)
  and gets exactly one reply: ``{"actions": (50, 18) float32, "policy_timing": {"infer_ms"},
  "server_timing": {"infer_ms", "prev_total_ms"}}`` (``prev_total_ms``: receive to sent of the
  previous request on this connection, from the second reply on);
- ``GET /healthz`` answers ``200 OK`` (clients wait on it before connecting);
- a request that cannot be answered gets a text frame with the reason instead (openpi-client
  raises it as a RuntimeError); the connection stays open and the server keeps serving it and
  every other client. Errors are counted by kind (``stats()``).

Connections are served on threads of their own; the policy is shared and called under a lock, one
observation at a time. An observation with ``<state_prefix>episode_start`` true resets the policy
first (the project's client sends it on its first observation; openpi clients never reset).
"""

from __future__ import annotations

import http
import logging
import threading
import time
from collections import deque

import numpy as np
from websockets.exceptions import ConnectionClosed
from websockets.sync.server import Server, ServerConnection, serve

from egohumanoid import spec
from egohumanoid.policy.base import Policy
from egohumanoid.policy.openpi.observation import ObservationError, OpenpiKeys, from_openpi
from egohumanoid.policy.openpi.wire import WireError, packb, unpackb

log = logging.getLogger(__name__)

PROTOCOL = "openpi websocket (msgpack-numpy)"
DEFAULT_MAX_MESSAGE_BYTES = 64 * 2**20


class PolicyServer:
    """Serves ``policy`` on ws://host:port (port 0: any free port, see ``port``). Context manager."""

    def __init__(
        self,
        policy: Policy,
        host: str = "127.0.0.1",
        port: int = 8000,
        keys: OpenpiKeys = OpenpiKeys(),  # noqa: B008 - a frozen dataclass, never mutated
        max_message_bytes: int = DEFAULT_MAX_MESSAGE_BYTES,
        metadata: dict | None = None,
    ):
        self.policy, self.keys = policy, keys
        self.metadata = {
            "policy": policy.name,
            "protocol": PROTOCOL,
            "action_horizon": spec.CHUNK_LENGTH,
            "action_dim": spec.ACTION_DIM,
            "step_period_s": spec.STEP_PERIOD_S,
            "image_key": keys.image,
            "prompt_key": keys.prompt,
            "state_prefix": keys.state_prefix,
            **(metadata or {}),
        }
        self._lock = threading.Lock()  # the policy: one observation at a time
        self._stats_lock = threading.Lock()
        self._errors: dict[str, int] = {}
        self._counts = {"connections": 0, "open_connections": 0, "requests": 0, "replies": 0, "resets": 0}
        self._infer_ms: deque[float] = deque(maxlen=100_000)
        self.last_error = ""
        self._thread: threading.Thread | None = None
        self._server: Server = serve(
            self._handle, host, port, compression=None, max_size=max_message_bytes, process_request=self._health
        )
        self.host = host
        self.port = int(self._server.socket.getsockname()[1])

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    # ---- lifecycle ---------------------------------------------------------------------------------
    def serve_forever(self) -> None:
        self._server.serve_forever()

    def start(self) -> PolicyServer:
        """Serve on a background thread (tests, benchmarks)."""
        self._thread = threading.Thread(target=self._server.serve_forever, name="policy-server", daemon=True)
        self._thread.start()
        return self

    def shutdown(self) -> None:
        self._server.shutdown()
        if self._thread is not None:
            self._thread.join(timeout=10)

    def __enter__(self) -> PolicyServer:
        return self

    def __exit__(self, *exc) -> None:
        self.shutdown()

    # ---- protocol ----------------------------------------------------------------------------------
    @staticmethod
    def _health(conn: ServerConnection, request):
        if request.path == "/healthz":
            return conn.respond(http.HTTPStatus.OK, "OK\n")
        return None

    def _count(self, key: str, n: int = 1) -> None:
        with self._stats_lock:
            self._counts[key] += n

    def _error(self, conn: ServerConnection, peer, kind: str, detail: str) -> None:
        with self._stats_lock:
            n = self._errors[kind] = self._errors.get(kind, 0) + 1
        self.last_error = f"{kind}: {detail}"
        if n <= 5 or n % 1000 == 0:
            log.warning("request #%d rejected (%s) from %s: %s", n, kind, peer, detail)
        conn.send(f"egohumanoid serve: {kind}: {detail}")

    def _infer(self, obs_dict) -> tuple[np.ndarray, float]:
        obs = from_openpi(obs_dict, self.keys)
        with self._lock:
            if obs_dict.get(self.keys.state_prefix + "episode_start"):
                self.policy.reset()
                self._count("resets")
            t0 = time.perf_counter()
            chunk = self.policy.infer(obs)
            ms = (time.perf_counter() - t0) * 1e3
        return chunk, ms

    def _handle(self, conn: ServerConnection) -> None:
        self._count("connections")
        self._count("open_connections")
        peer = conn.remote_address
        log.info("connection from %s", peer)
        prev_total_ms = None
        try:
            conn.send(packb(self.metadata))
            while True:
                msg = conn.recv()
                t_start = time.perf_counter()
                self._count("requests")
                if isinstance(msg, str):
                    self._error(conn, peer, "text_frame", "send each observation as a binary msgpack frame, not text")
                    continue
                try:
                    chunk, policy_ms = self._infer(unpackb(msg))
                except WireError as e:
                    self._error(conn, peer, "wire", str(e))
                    continue
                except ObservationError as e:
                    self._error(conn, peer, "observation", str(e))
                    continue
                except Exception as e:  # noqa: BLE001 - a policy failure is reported to the client, the server goes on
                    self._error(conn, peer, "policy", f"{self.policy.name}.infer raised {type(e).__name__}: {e}")
                    continue
                a = np.asarray(chunk)
                if a.shape != (spec.CHUNK_LENGTH, spec.ACTION_DIM) or not np.all(np.isfinite(a)):
                    self._error(
                        conn,
                        peer,
                        "policy_output",
                        f"{self.policy.name} returned actions of shape {a.shape} "
                        f"(expected ({spec.CHUNK_LENGTH}, {spec.ACTION_DIM}), finite)",
                    )
                    continue
                server_ms = (time.perf_counter() - t_start) * 1e3
                timing = {"infer_ms": server_ms}
                if prev_total_ms is not None:
                    timing["prev_total_ms"] = prev_total_ms
                conn.send(
                    packb(
                        {
                            "actions": np.ascontiguousarray(a, dtype=np.float32),
                            "policy_timing": {"infer_ms": policy_ms},
                            "server_timing": timing,
                        }
                    )
                )
                prev_total_ms = (time.perf_counter() - t_start) * 1e3
                self._count("replies")
                with self._stats_lock:
                    self._infer_ms.append(policy_ms)
        except ConnectionClosed:
            pass
        finally:
            self._count("open_connections", -1)
            log.info("connection from %s closed", peer)

    def stats(self) -> dict:
        with self._stats_lock:
            ms = np.asarray(self._infer_ms) if self._infer_ms else None
            out = {
                **self._counts,
                "errors": dict(self._errors),
                "errors_total": sum(self._errors.values()),
                "last_error": self.last_error,
                "policy": self.policy.name,
                "url": self.url,
            }
        if ms is not None:
            out["policy_infer_ms"] = {
                "n": int(ms.size),
                "p50": float(np.percentile(ms, 50)),
                "p99": float(np.percentile(ms, 99)),
                "max": float(ms.max()),
            }
        return out
