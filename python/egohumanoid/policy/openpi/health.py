"""Is an openpi-protocol server up: ``GET /healthz`` (openpi's own servers and ``egohumanoid serve``)."""

from __future__ import annotations

import subprocess
import time
import urllib.error
import urllib.request


def healthy(host: str, port: int, timeout_s: float = 1.0) -> bool:
    """True when ``GET http://host:port/healthz`` answers 200 (no proxy, whatever the environment says)."""
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    try:
        with opener.open(f"http://{host}:{port}/healthz", timeout=timeout_s) as r:
            return r.status == 200
    except (urllib.error.URLError, OSError):
        return False


def wait_healthy(host: str, port: int, timeout_s: float = 30.0, proc: subprocess.Popen | None = None) -> None:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if healthy(host, port):
            return
        if proc is not None and proc.poll() is not None:
            raise RuntimeError(f"the policy server exited with status {proc.returncode} before it was healthy")
        time.sleep(0.1)
    raise TimeoutError(f"no policy server answered GET http://{host}:{port}/healthz within {timeout_s} s")
