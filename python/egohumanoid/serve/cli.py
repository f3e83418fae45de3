"""``egohumanoid serve POLICY-SPEC [--host 127.0.0.1] [--port 8000]``: serve a project policy over
openpi's websocket protocol, so openpi's ``WebsocketClientPolicy`` (or ``--policy openpi:ws://...``
of another machine's ``egohumanoid run``) drives it.

POLICY-SPEC is any kind the stack knows: ``scripted:NAME``, ``replay:PATH``, ``python:MODULE:ATTR``.
Binds to loopback unless told otherwise (--host 0.0.0.0 exposes the policy to the network). Prints
``serving ... on ws://HOST:PORT`` once it accepts connections; SIGINT / SIGTERM stop it and print
its counters (requests, replies, rejected requests by kind) as JSON on stderr (and to --summary).
"""

from __future__ import annotations

import argparse
import ipaddress
import json
import logging
import signal
import sys
import threading
from pathlib import Path

from egohumanoid.policy.registry import make_policy

log = logging.getLogger(__name__)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("policy", metavar="POLICY-SPEC", help="scripted:NAME, replay:PATH or python:MODULE:ATTR")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default loopback only)")
    p.add_argument("--port", type=int, default=8000, help="TCP port (0: any free port, printed)")
    p.add_argument("--image-key", default="observation/image", help="observation key of the head image")
    p.add_argument("--prompt-key", default="prompt", help="observation key of the instruction")
    p.add_argument("--state-prefix", default="egohumanoid/", help="prefix of the project's state fields")
    p.add_argument("--max-message-mb", type=float, default=64.0, help="largest observation accepted [MiB]")
    p.add_argument("--summary", type=Path, default=None, help="write the server's counters here as JSON at exit")


def _loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def main(args: argparse.Namespace) -> int:
    from egohumanoid.policy.openpi.observation import OpenpiKeys
    from egohumanoid.serve.server import PolicyServer

    if not 0 <= args.port <= 65535:
        print(f"egohumanoid serve: --port {args.port} is not a TCP port (0-65535)", file=sys.stderr)
        return 2
    if not args.state_prefix:
        print("egohumanoid serve: --state-prefix must not be empty", file=sys.stderr)
        return 2
    try:
        policy = make_policy(args.policy)
    except (ValueError, FileNotFoundError) as e:
        print(f"egohumanoid serve: {e}", file=sys.stderr)
        return 2
    keys = OpenpiKeys(image=args.image_key, prompt=args.prompt_key, state_prefix=args.state_prefix)
    try:
        server = PolicyServer(policy, args.host, args.port, keys, max_message_bytes=int(args.max_message_mb * 2**20))
    except OSError as e:
        print(f"egohumanoid serve: cannot listen on {args.host}:{args.port} ({e})", file=sys.stderr)
        return 2
    if not _loopback(args.host):
        log.warning("serving on %s: reachable from the network, not only this machine", args.host)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    server.start()
    print(f"serving {policy.name} on {server.url} (openpi websocket protocol; GET /healthz)", flush=True)
    try:
        while not stop.wait(60.0):
            s = server.stats()
            log.info(
                "requests %d replies %d rejected %d open connections %d",
                s["requests"],
                s["replies"],
                s["errors_total"],
                s["open_connections"],
            )
    finally:
        server.shutdown()
        stats = json.dumps(server.stats())
        print(stats, file=sys.stderr)
        if args.summary:
            args.summary.parent.mkdir(parents=True, exist_ok=True)
            args.summary.write_text(stats)
    return 0
