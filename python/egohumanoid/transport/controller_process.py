"""The one way to start the C++ controller (build/bin/ego_controller) as a child process: the launcher
of a run and the tests and benchmarks all use :class:`ControllerProcess`.

Its arguments: the run's LCM URL and channel suffix, the clock (``wall``, or ``sim`` to follow
EGO_SIM_CLOCK in lock-step) and config/controller.yaml (or another file), optionally with
``config_overrides`` merged in section by section (written next to the log). Output goes to one
log file.
"""

from __future__ import annotations

import logging
import signal
import subprocess
from pathlib import Path

import yaml

from egohumanoid.paths import BUILD_DIR, REPO_ROOT, config_path
from egohumanoid.transport.channels import check_url

log = logging.getLogger(__name__)

CLOCKS = ("wall", "sim")


def controller_binary() -> Path:
    """build/bin/ego_controller (EGOHUMANOID_BUILD_DIR overrides build/); it may not exist yet."""
    return BUILD_DIR / "bin" / "ego_controller"


class ControllerProcess:
    """ego_controller as a child process, its output in ``log_path``; a context manager.

    ``log_path`` defaults to ``log_dir/ego_controller<suffix>.log`` (``log_dir``: build/logs).
    """

    def __init__(
        self,
        url: str,
        suffix: str = "",
        clock: str = "wall",
        log_dir: str | Path | None = None,
        config: str | Path | None = None,
        config_overrides: dict | None = None,
        extra_args: list[str] | None = None,
        log_path: str | Path | None = None,
    ):
        if clock not in CLOCKS:
            raise ValueError(f"controller clock '{clock}' must be one of {CLOCKS}")
        self.url, self.suffix, self.clock = check_url(url), suffix, clock
        if log_path is None:
            log_path = Path(log_dir or BUILD_DIR / "logs") / f"ego_controller{suffix or ''}.log"
        self.log_path = Path(log_path).resolve()
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        cfg_path = Path(config or config_path("controller.yaml")).resolve()
        if config_overrides:
            cfg_path = self._write_overridden(cfg_path, config_overrides)
        self.config_path = cfg_path
        self.command = [
            str(controller_binary()),
            "--config",
            str(cfg_path),
            "--lcm-url",
            url,
            "--channel-suffix",
            suffix,
            "--clock",
            clock,
        ] + list(extra_args or [])
        self.proc: subprocess.Popen | None = None
        self._log = None

    def _write_overridden(self, cfg_path: Path, overrides: dict) -> Path:
        with open(cfg_path) as f:
            cfg = yaml.safe_load(f) or {}
        for section, values in overrides.items():
            cfg.setdefault(section, {}).update(values)
        model = cfg.setdefault("model", {})
        urdf = model.get("urdf", "models/g1/g1_29dof_dex3.urdf")
        if not Path(urdf).is_absolute():  # the file moves to the log folder: keep its paths
            model["urdf"] = str(REPO_ROOT / urdf)
        out = self.log_path.parent / f"controller{self.suffix or ''}.yaml"
        with open(out, "w") as f:
            yaml.safe_dump(cfg, f)
        return out

    def start(self, **popen_kwargs) -> subprocess.Popen:
        """Start it (in the repository root); ``popen_kwargs`` go to subprocess.Popen (env, session, ...)."""
        exe = controller_binary()
        if not exe.exists():
            raise FileNotFoundError(f"{exe} not found: build the C++ controller first (make build)")
        self._log = open(self.log_path, "wb")  # noqa: SIM115 - a child process log, closed when the process is stopped
        log.info("starting controller: %s", " ".join(self.command))
        self.proc = subprocess.Popen(
            self.command, stdout=self._log, stderr=subprocess.STDOUT, cwd=REPO_ROOT, **popen_kwargs
        )
        return self.proc

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def close_log(self) -> None:
        if self._log is not None:
            self._log.close()
            self._log = None

    def stop(self, timeout_s: float = 5.0) -> int | None:
        """SIGTERM, then SIGKILL after ``timeout_s``; returns the exit status."""
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.close_log()
        return self.proc.returncode

    def log_tail(self, n: int = 40) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-n:])
        except OSError:
            return ""

    def __enter__(self) -> ControllerProcess:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
