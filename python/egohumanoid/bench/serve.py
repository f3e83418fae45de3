"""``egohumanoid bench serve [--json]``: what openpi's websocket protocol costs per chunk.

A policy server (``egohumanoid serve scripted:demo``, its own process, as deployed) on loopback in a
private network namespace; the robot side sends the paper's observation (one 224 x 224 RGB image,
the prompt, the project's state fields) and gets a 50 x 18 chunk back. Reported:

- ``round_trip_ms`` p50/p99 through the project's client (``openpi:ws://...``) and, when installed,
  openpi's stock ``WebsocketClientPolicy``;
- ``server_infer_ms`` (the server's receive-to-reply time) and the policy's own time on the server;
- baseline in the same run: ``local_infer_ms``, the same policy called in-process on the same
  observations; ``overhead_ms_p50`` = round trip - local call (encoding, loopback TCP, decoding);
- ``encode_decode_ms`` p50: msgpack-numpy pack + unpack of one observation and one reply, no
  network; ``observation_bytes`` and ``reply_bytes``.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from egohumanoid.deploy import netns
from egohumanoid.policy.base import Observation
from egohumanoid.policy.registry import make_policy
from egohumanoid.serve.process import ServerProcess


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("-n", type=int, default=500, help="requests per measurement")
    p.add_argument("--no-netns", action="store_true")


def _pct(ms: list[float]) -> dict:
    a = np.asarray(ms)
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99))}


def _observations(n: int):
    rng = np.random.default_rng(0)
    ee = np.stack([np.eye(4)] * 2)
    img = rng.integers(0, 255, (224, 224, 3), dtype=np.uint8)  # not compressible, like a camera frame
    return [
        Observation(
            timestamp_us=1_000_000 + i * 50_000,
            seq=i,
            image=img,
            q=np.zeros(29),
            hand_q=np.zeros(14),
            base_pos=np.zeros(3),
            base_quat=np.array([1.0, 0, 0, 0]),
            ee_poses_base=ee,
        )
        for i in range(n)
    ]


def _timed(fn, items) -> list[float]:
    out = []
    for x in items:
        t0 = time.perf_counter()
        fn(x)
        out.append((time.perf_counter() - t0) * 1e3)
    return out


def main(args: argparse.Namespace) -> int:
    if (rc := netns.cli_enter(args.no_netns)) is not None:
        return rc
    from egohumanoid.policy.openpi.observation import OpenpiKeys, to_openpi
    from egohumanoid.policy.openpi.remote import OpenpiRemotePolicy, RemoteConfig
    from egohumanoid.policy.openpi.wire import packb, unpackb

    n, warm = max(10, args.n), 20
    obs = _observations(n + warm)
    spec = "scripted:demo"
    local = make_policy(spec)
    local_ms = _timed(local.infer, obs)[warm:]
    cfg = RemoteConfig(prompt="walk to the table and pick up the box", reply_timeout_s=5.0)
    d = to_openpi(obs[0], OpenpiKeys(), cfg.prompt, (224, 224))
    reply = {"actions": local.infer(obs[0]), "policy_timing": {"infer_ms": 0.1}, "server_timing": {"infer_ms": 0.1}}
    codec_ms = _timed(lambda _: (unpackb(packb(d)), unpackb(packb(reply))), range(n))
    out: dict = {}
    with (
        tempfile.TemporaryDirectory(prefix="bench_serve_") as tmp,
        ServerProcess(spec, Path(tmp) / "serve.log") as server,
    ):
        remote = OpenpiRemotePolicy(server.url, cfg)
        _timed(remote.infer, obs[:warm])
        rt = _timed(remote.infer, obs[warm:])
        st = remote.stats()
        remote.close()
        out["round_trip_ms"] = _pct(rt)
        out["server_infer_ms"] = {k: st["server_infer_ms"][k] for k in ("p50", "p99")}
        out["server_policy_infer_ms"] = {k: st["policy_infer_ms"][k] for k in ("p50", "p99")}
        try:
            from openpi_client.websocket_client_policy import WebsocketClientPolicy
        except ImportError:
            out["stock_client_round_trip_ms"] = None
        else:
            stock = WebsocketClientPolicy(host=server.host, port=server.port)
            dicts = [to_openpi(o, OpenpiKeys(), cfg.prompt, (224, 224)) for o in obs]
            _timed(stock.infer, dicts[:warm])
            out["stock_client_round_trip_ms"] = _pct(_timed(stock.infer, dicts[warm:]))
    out = {
        **out,
        "local_infer_ms": _pct(local_ms),
        "overhead_ms_p50": out["round_trip_ms"]["p50"] - float(np.percentile(local_ms, 50)),
        "encode_decode_ms_p50": float(np.percentile(codec_ms, 50)),
        "observation_bytes": len(packb(d)),
        "reply_bytes": len(packb(reply)),
        "requests": n,
        "policy": spec,
        "cpus": os.cpu_count(),
    }
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k}: {v}")
    return 0
