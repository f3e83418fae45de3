"""Starts and watches the processes of one closed-loop run: lcm-logger, the C++ controller, the
policy client and the robot's processes (egohumanoid.robot: the MuJoCo fake, and for ``dds`` the
bridge in front of it).

Each process gets its own log file in the run directory. ``wait()`` returns when the simulator has
finished its duration; if any process dies before that, ``ProcessDied`` names it and carries the
tail of its log. ``stop()`` (also on leaving the context manager) ends every process still
running: SIGTERM, then SIGKILL after a grace period. Must run inside a network namespace where
LCM multicast works (see deploy/netns.py).
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from egohumanoid.deploy.policy_client import load_client_config
from egohumanoid.paths import CONFIG_DIR, REPO_ROOT
from egohumanoid.robot.base import Process
from egohumanoid.robot.registry import get_robot
from egohumanoid.transport.channels import check_url
from egohumanoid.transport.controller_process import ControllerProcess
from egohumanoid.transport.recorder import READY_LINE

log = logging.getLogger(__name__)


def _signal_name(n: int) -> str:
    try:
        return f"signal {n} ({signal.Signals(n).name})"
    except ValueError:
        return f"signal {n}"


class ProcessDied(RuntimeError):
    def __init__(self, name: str, rc: int, tail: str):
        how = f"was killed by {_signal_name(-rc)}" if rc < 0 else f"exited with status {rc}"
        super().__init__(
            f"{name} {how} before the run ended; the other processes were stopped. Last lines of its log:\n{tail}"
        )
        self.name, self.rc, self.tail = name, rc, tail


_PR_SET_PDEATHSIG = 1


def die_with_parent() -> bool:
    """In the child before exec (``preexec_fn``): SIGTERM it when its parent dies, even by SIGKILL
    (Linux prctl), so no process of a run outlives its launcher, nor a trial its eval. Children run in
    their own session (a terminal's Ctrl-C reaches only the launcher, which stops them in order).
    Returns whether the signal is set (False without prctl)."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):
        return False
    return True


def absolute_policy_spec(policy: str) -> str:
    """``replay:rel/path.npy`` -> ``replay:/abs/rel/path.npy`` (relative to this process's working directory);
    the same for ``vla:CHECKPOINT``."""
    kind, sep, arg = policy.partition(":")
    if kind in ("replay", "vla") and sep and arg:
        return f"{kind}:{Path(arg).expanduser().resolve()}"
    return policy


def lcm_logger_binary() -> str:
    venv = Path(sys.executable).parent / "lcm-logger"
    for c in (venv, REPO_ROOT / ".venv" / "bin" / "lcm-logger", shutil.which("lcm-logger")):
        if c and Path(c).exists():
            return str(c)
    raise FileNotFoundError("lcm-logger not found (pip package lcm in .venv, or apt liblcm-bin)")


def tail(path: Path, lines: int = 20) -> str:
    try:
        text = path.read_text(errors="replace").splitlines()
    except FileNotFoundError:
        return "(no log)"
    return "\n".join(text[-lines:]) or "(empty log)"


@dataclass
class RunSpec:
    """What to run. Timestamps and channels are private to the run (its own port and suffix)."""

    run_dir: Path
    lcm_url: str
    suffix: str = ""
    scene: str = "empty"
    policy: str = "scripted:demo"
    duration_s: float = 10.0
    lockstep: bool = False
    record: bool = True
    controller_config: Path = CONFIG_DIR / "controller.yaml"
    sim_overrides: list[str] = field(default_factory=list)
    chunk_every_n_frames: int | None = None  # None: config/policy.yaml
    depth: bool = False
    logger: str = "recorder"  # "recorder" (transport/recorder.py) or "lcm-logger"
    viewer: bool = False  # MuJoCo viewer on the sim (needs a display)
    prompt: str | None = None  # task instruction for the policy (None: the policy's default)
    robot: str = "sim"  # egohumanoid.robot.registry: "sim" (the fake on LCM) or "dds"
    # (ego_dds_bridge + the fake's DDS face)
    bridge_config: Path = CONFIG_DIR / "dds_bridge.yaml"
    dds_faults: list[str] = field(default_factory=list)  # robot = dds: faults the fake injects (KIND@T_S)
    monitor: str | None = None  # sim --monitor MODULE:ATTR (e.g. the task tracker; may end the run)
    monitor_args: list[str] = field(default_factory=list)  # its --monitor-arg KEY=VALUE
    env: dict = field(default_factory=dict)  # extra environment for every process (e.g. EGOHUMANOID_TASK_SCENE)


class Launcher:
    """Owns the run's processes. Use as a context manager; one thread."""

    GRACE_S = 3.0

    def __init__(self, spec: RunSpec):
        # the children run in the repository root: every path they get must be absolute
        spec.run_dir = Path(spec.run_dir).resolve()
        spec.controller_config = Path(spec.controller_config).resolve()
        spec.bridge_config = Path(spec.bridge_config).resolve()
        self.robot = get_robot(spec.robot)
        spec.policy = absolute_policy_spec(spec.policy)
        self.spec = spec
        check_url(spec.lcm_url)
        spec.run_dir.mkdir(parents=True, exist_ok=True)
        if spec.policy:  # the controller must not HOLD between the client's chunks
            self._pair_chunk_timeout(spec)
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, Path] = {}
        self._files = []
        self._controller: ControllerProcess | None = None
        self.client_generation = 0
        self.killed: set[str] = set()  # stopped on purpose (kill()): not reported as died
        self.env = dict(os.environ, PYTHONUNBUFFERED="1", MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"), **spec.env)

    @staticmethod
    def _pair_chunk_timeout(spec: RunSpec) -> None:
        """How often the client infers (``--every``, else the checkpoint's deploy.json, else
        config/policy.yaml), and a controller whose chunk timeout suits it
        (deploy/settings.py ``paired_controller_config``)."""
        from egohumanoid.config import ConfigError
        from egohumanoid.deploy.settings import chunk_every_for, paired_controller_config

        try:
            every, spec.controller_config, note = paired_controller_config(
                spec.policy, spec.chunk_every_n_frames, spec.controller_config, spec.run_dir
            )
        except ConfigError:  # the controller reports its own config's errors when it starts (its log's tail)
            every, note = chunk_every_for(spec.policy, spec.chunk_every_n_frames)[0], None
        spec.chunk_every_n_frames = every  # the client is told (--every)
        if note:
            print(f"egohumanoid run: {note}", file=sys.stderr)

    # ---- process management ------------------------------------------------------------------
    def _spawn(self, name: str, argv: list[str], log_name: str | None = None) -> subprocess.Popen:
        path = self.spec.run_dir / f"{log_name or name}.log"
        f = open(path, "w")  # noqa: SIM115 - a child process log, closed when the process is stopped
        self._files.append(f)
        log.info("starting %s: %s", name, " ".join(argv))
        p = subprocess.Popen(
            argv,
            stdout=f,
            stderr=subprocess.STDOUT,
            env=self.env,
            cwd=REPO_ROOT,
            start_new_session=True,
            preexec_fn=die_with_parent,
        )
        self.procs[name], self.logs[name] = p, path
        return p

    def _common(self) -> list[str]:
        return ["--lcm-url", self.spec.lcm_url, "--channel-suffix", self.spec.suffix]

    def start_logger(self) -> None:
        """Record all traffic of the run into lcm.log (lcm-logger's format). ``spec.logger``:
        "recorder" (default, transport/recorder.py: a deep subscription queue, no drops) or
        "lcm-logger" (LCM's own tool; keeps LCM's 30-message queue and drops under load)."""
        if self.spec.logger == "lcm-logger":
            argv = [lcm_logger_binary(), "-f", "-q", f"--lcm-url={self.spec.lcm_url}", str(self.lcm_log)]
        else:
            argv = [
                sys.executable,
                "-m",
                "egohumanoid.transport.recorder",
                "--lcm-url",
                self.spec.lcm_url,
                str(self.lcm_log),
            ]
        p = self._spawn("lcm-logger", argv)
        try:  # a recorder that is descheduled falls behind; keep it scheduled where permitted
            os.setpriority(os.PRIO_PGRP, p.pid, -10)
        except (PermissionError, ProcessLookupError) as e:
            log.info("cannot raise the recorder's priority (%s)", e)
        t0 = time.monotonic()
        while self.spec.logger != "lcm-logger" and time.monotonic() - t0 < 20:
            if READY_LINE in self.logs["lcm-logger"].read_text(errors="replace"):
                break
            if p.poll() is not None:
                raise ProcessDied("lcm-logger", p.returncode, tail(self.logs["lcm-logger"]))
            time.sleep(0.05)

    def start_controller(self) -> None:
        """The controller through transport.ControllerProcess (the one way to start it), watched like the others."""
        ctl = ControllerProcess(
            self.spec.lcm_url,
            self.spec.suffix,
            clock="sim" if self.spec.lockstep else "wall",
            config=self.spec.controller_config,
            log_path=self.spec.run_dir / "controller.log",
        )
        p = ctl.start(env=self.env, start_new_session=True, preexec_fn=die_with_parent)
        self.procs["controller"], self.logs["controller"] = p, ctl.log_path
        self._controller = ctl

    def _spawn_ready(self, proc: Process, log_name: str | None = None) -> None:
        """Start ``proc`` and wait until its log shows its ready line; ProcessDied if it exits first,
        TimeoutError if it is not ready within ``proc.ready_s``."""
        p = self._spawn(proc.name, list(proc.argv), log_name)
        t0 = time.monotonic()
        while time.monotonic() - t0 < proc.ready_s:
            if proc.ready_line in self.logs[proc.name].read_text(errors="replace"):
                return
            if p.poll() is not None:
                raise ProcessDied(proc.name, p.returncode, tail(self.logs[proc.name]))
            time.sleep(0.05)
        raise TimeoutError(f"{proc.what} not ready within {proc.ready_s} s; log:\n{tail(self.logs[proc.name])}")

    def start_links(self) -> None:
        """The robot's processes between the controller and the robot (robot = dds: ego_dds_bridge)."""
        for proc in self.robot.links(self.spec):
            self._spawn_ready(proc)

    def client_argv(self, policy: str | None = None) -> list[str]:
        argv = [
            sys.executable,
            "-m",
            "egohumanoid.deploy.policy_client",
            "--policy",
            policy or self.spec.policy,
            *self._common(),
            "--summary",
            str(self.spec.run_dir / f"client_summary{self._gen_suffix()}.json"),
        ]
        if self.spec.lockstep:
            argv.append("--lockstep")
        if self.spec.chunk_every_n_frames is not None:
            argv += ["--every", str(self.spec.chunk_every_n_frames)]
        if self.spec.prompt:
            argv += ["--prompt", self.spec.prompt]
        return argv

    def _gen_suffix(self) -> str:
        return "" if self.client_generation == 0 else f"_{self.client_generation}"

    def start_client(self, policy: str | None = None, wait_ready_s: float = 60.0) -> None:
        self._spawn_ready(
            Process(
                "client",
                tuple(self.client_argv(policy)),
                ready_line="policy client ready",
                what="policy client",
                ready_s=wait_ready_s,
            ),
            log_name=f"client{self._gen_suffix()}",
        )

    def kill(self, name: str, sig: int = signal.SIGKILL) -> None:
        """Kill one process now (tests use it to drop the policy client mid-run)."""
        p = self.procs[name]
        self.killed.add(name)
        if p.poll() is None:
            os.killpg(p.pid, sig)
            p.wait(timeout=10)

    def restart_client(self, policy: str | None = None) -> None:
        if "client" in self.procs and self.procs["client"].poll() is None:
            self.kill("client", signal.SIGTERM)
        self.client_generation += 1
        self.start_client(policy)
        self.killed.discard("client")

    def start_sim(self) -> None:
        s = self.spec
        argv = [
            sys.executable,
            "-m",
            self.robot.body_module,
            "--scene",
            s.scene,
            *self._common(),
            "--duration",
            str(s.duration_s),
            "--summary",
            str(self.sim_summary),
            "--trajectory",
            str(s.run_dir / "trajectory.npy"),
        ]
        if s.lockstep:
            argv.append("--lockstep")
            every = s.chunk_every_n_frames or load_client_config().chunk_every_n_frames
            argv += ["--await-chunk-every", str(every)]
        if s.depth:
            argv.append("--depth")
        if s.viewer:
            argv.append("--viewer")
        for o in s.sim_overrides:
            argv += ["--set", o]
        for f in s.dds_faults:
            argv += ["--fault", f]
        if s.monitor:
            argv += ["--monitor", s.monitor]
            for a in s.monitor_args:
                argv += ["--monitor-arg", a]
        self._spawn("sim", argv)

    @property
    def lcm_log(self) -> Path:
        return self.spec.run_dir / "lcm.log"

    @property
    def sim_summary(self) -> Path:
        return self.spec.run_dir / "sim_summary.json"

    def start(self) -> None:
        """Logger, controller, the robot's links (dds: the bridge), policy client (waits until each is
        ready), then the robot's body (the simulator)."""
        if self.spec.record:
            self.start_logger()
        self.start_controller()
        self.start_links()
        self.start_client()
        time.sleep(0.2)
        self.check()
        self.start_sim()

    def check(self, ignore: tuple[str, ...] = ()) -> None:
        """Raise ProcessDied if a process other than a finished simulator has exited."""
        for name, p in self.procs.items():
            if name in ignore or name in self.killed:
                continue
            rc = p.poll()
            if rc is not None and not (name == "sim" and rc == 0):
                raise ProcessDied(name, rc, tail(self.logs[name]))

    def sim_done(self) -> bool:
        p = self.procs.get("sim")
        return p is not None and p.poll() == 0

    def stop(self) -> dict[str, int | None]:
        """Stop everything still running: the simulator, the client, the controller, the robot's links,
        the logger last (so it records the end). Returns exit codes."""
        first = [n for n in ("sim", "client", "controller") if n in self.procs]
        order = (
            first
            + [n for n in self.procs if n not in first and n != "lcm-logger"]
            + (["lcm-logger"] if "lcm-logger" in self.procs else [])
        )
        for name in order:
            p = self.procs[name]
            if p.poll() is None:
                if name == "lcm-logger":
                    time.sleep(0.3)  # let it write the last messages
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGTERM)
        deadline = time.monotonic() + self.GRACE_S
        for name in order:
            p = self.procs[name]
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                log.warning("%s did not stop on SIGTERM: killing it", name)
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=5)
        for f in self._files:
            f.close()
        self._files.clear()
        if self._controller is not None:
            self._controller.close_log()
        return {n: p.returncode for n, p in self.procs.items()}

    def __enter__(self) -> Launcher:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
