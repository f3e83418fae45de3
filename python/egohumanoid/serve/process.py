"""``egohumanoid serve`` as a child process: start it, wait until ``GET /healthz`` answers, stop it.

openpi's client connects once and gives up, so whoever starts a server waits on /healthz before
pointing a client at it (``wait_healthy``). Used by the tests and by anyone scripting a server.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from egohumanoid.paths import REPO_ROOT
from egohumanoid.policy.openpi.health import healthy, wait_healthy  # noqa: F401  (re-exported)


class ServerProcess:
    """``python -m egohumanoid.cli serve SPEC --port PORT`` with its output in ``log``. PORT 0 picks a
    free one; ``port`` is the one the server printed."""

    def __init__(self, policy: str, log: Path, port: int = 0, host: str = "127.0.0.1", extra: list[str] = ()):
        self.log, self.host, self.policy = Path(log), host, policy
        self.summary = self.log.with_suffix(".json")
        self._f = open(self.log, "w")  # noqa: SIM115 - a child process log, closed when the process is stopped
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "egohumanoid.cli",
                "serve",
                policy,
                "--host",
                host,
                "--port",
                str(port),
                "--summary",
                str(self.summary),
                *extra,
            ],
            stdout=self._f,
            stderr=subprocess.STDOUT,
            cwd=REPO_ROOT,
            env=dict(os.environ, PYTHONUNBUFFERED="1"),
        )
        try:
            self.port = self._read_port(port)
            wait_healthy(host, self.port, proc=self.proc)
        except BaseException:
            self.stop()
            raise

    def _read_port(self, port: int, timeout_s: float = 60.0) -> int:
        t_end = time.monotonic() + timeout_s
        while time.monotonic() < t_end:
            m = re.search(r"serving .* on ws://[^:]+:(\d+)", self.log.read_text(errors="replace"))
            if m:
                return int(m.group(1))
            if self.proc.poll() is not None:
                raise RuntimeError(
                    f"egohumanoid serve exited with status {self.proc.returncode}:\n"
                    f"{self.log.read_text(errors='replace')[-2000:]}"
                )
            time.sleep(0.05)
        raise TimeoutError(f"egohumanoid serve printed no address within {timeout_s} s")

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def signal(self, sig: int) -> None:
        if self.proc.poll() is None:
            os.kill(self.proc.pid, sig)

    def stop(self) -> int:
        """SIGTERM (the server writes its summary), SIGKILL after 10 s. Returns the exit status."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGCONT)
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
        self._f.close()
        return self.proc.returncode

    def __enter__(self) -> ServerProcess:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
