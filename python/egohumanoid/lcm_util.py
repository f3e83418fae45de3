"""LCM plumbing shared by the Python processes and tests: URLs, channel names, message builders,
and a handle on the C++ controller process.

Channel names come from config/channels.yaml; a run appends a suffix to each (tests give every run
its own port and suffix so parallel runs never hear each other).
"""

from __future__ import annotations

import logging
import signal
import socket
import subprocess
import time
from pathlib import Path

import numpy as np
import yaml

from egohumanoid import spec
from egohumanoid.paths import REPO_ROOT, build_binary, config_path

log = logging.getLogger(__name__)

DEFAULT_GROUP = "239.255.76.67"
DEFAULT_PORT = 7667


def lcm_url(port: int = DEFAULT_PORT, group: str = DEFAULT_GROUP) -> str:
    """A udpm URL with ttl=0 (traffic never leaves the host)."""
    if not 1 <= int(port) <= 65535:
        raise ValueError(f"LCM port must be in 1..65535, got {port}")
    return f"udpm://{group}:{int(port)}?ttl=0"


def channels(suffix: str = "") -> dict[str, str]:
    """{key: channel name + suffix} for every channel of config/channels.yaml."""
    from egohumanoid.deploy.channels import Channels

    return Channels(suffix).all()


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
    return False, ("LCM multicast is not routed here: run inside a private network namespace "
                   "(scripts/netns.sh CMD, or `make test`)")


def now_us() -> int:
    """Wall-clock timestamp [us] (CLOCK_REALTIME), the clock base of a non-lock-step run."""
    return time.time_ns() // 1000


def chunk_message(actions: np.ndarray, seq: int, obs_timestamp_us: int, publish_timestamp_us: int | None = None,
                  step_period_s: float = spec.STEP_PERIOD_S, policy: str = "", inference_ms: float = 0.0):
    """An egolcm.action_chunk_t from a (T, 18) array (not validated: the controller does that)."""
    from egolcm import action_chunk_t

    a = np.asarray(actions, dtype=np.float32)
    if a.ndim != 2:
        raise ValueError(f"actions must be 2-D (T, {spec.ACTION_DIM}), got shape {a.shape}")
    m = action_chunk_t()
    m.seq = int(seq)
    m.obs_timestamp_us = int(obs_timestamp_us)
    m.publish_timestamp_us = int(publish_timestamp_us if publish_timestamp_us is not None else obs_timestamp_us)
    m.step_period_s = float(step_period_s)
    m.num_steps, m.action_dim = a.shape
    m.actions = a.tolist()
    m.inference_ms = float(inference_ms)
    m.policy = policy
    return m


class ControllerProcess:
    """Runs build/bin/ego_controller as a child process, its log in a file; a context manager.

    ``clock='sim'`` makes it follow EGO_SIM_CLOCK (lock-step); ``config_overrides`` are merged into
    config/controller.yaml section by section and written to a temporary file in ``log_dir``.
    """

    def __init__(self, url: str, suffix: str = "", clock: str = "wall", log_dir: str | Path | None = None,
                 config: str | Path | None = None, config_overrides: dict | None = None,
                 extra_args: list[str] | None = None):
        self.url, self.suffix, self.clock = url, suffix, clock
        self.log_dir = Path(log_dir or REPO_ROOT / "build" / "logs")
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.log_path = self.log_dir / f"ego_controller{suffix or ''}.log"
        cfg_path = Path(config or config_path("controller.yaml"))
        if config_overrides:
            with open(cfg_path) as f:
                cfg = yaml.safe_load(f) or {}
            for section, values in config_overrides.items():
                cfg.setdefault(section, {}).update(values)
            if not Path(cfg.get("model", {}).get("urdf", "")).is_absolute():
                cfg.setdefault("model", {})["urdf"] = str(REPO_ROOT / cfg.get("model", {}).get(
                    "urdf", "models/g1/g1_29dof_dex3.urdf"))
            cfg_path = self.log_dir / f"controller{suffix or ''}.yaml"
            with open(cfg_path, "w") as f:
                yaml.safe_dump(cfg, f)
        self.cmd = [str(build_binary("ego_controller")), "--config", str(cfg_path), "--lcm-url", url,
                    "--channel-suffix", suffix, "--clock", clock] + list(extra_args or [])
        self.proc: subprocess.Popen | None = None

    def start(self) -> ControllerProcess:
        self._log = open(self.log_path, "wb")
        self.proc = subprocess.Popen(self.cmd, stdout=self._log, stderr=subprocess.STDOUT, cwd=REPO_ROOT)
        return self

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self, timeout_s: float = 5.0) -> int | None:
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()
        return self.proc.returncode

    def log_tail(self, n: int = 40) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-n:])
        except OSError:
            return ""

    def __enter__(self) -> ControllerProcess:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def state_message(t_us: int, q=None, hand_q=None, base_pos=(0.0, 0.0, 0.75), base_quat=(1.0, 0.0, 0.0, 0.0), seq: int = 0):
    """An egolcm.robot_state_t (zeros where not given)."""
    from egolcm import robot_state_t

    m = robot_state_t()
    m.timestamp_us = int(t_us)
    m.seq = int(seq)
    m.q = list(np.zeros(29) if q is None else np.asarray(q, dtype=float))
    m.dq = [0.0] * 29
    m.tau = [0.0] * 29
    m.hand_q = list(np.zeros(14) if hand_q is None else np.asarray(hand_q, dtype=float))
    m.hand_dq = [0.0] * 14
    m.base_pos = list(base_pos)
    m.base_quat = list(base_quat)
    m.base_lin_vel = [0.0] * 3
    m.base_ang_vel = [0.0] * 3
    return m

