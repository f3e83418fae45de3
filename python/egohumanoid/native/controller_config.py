"""The C++ controller's config file (config/controller.yaml) for Python: one strict reader.

The controller (build/bin/ego_controller) reads the file with its own loader
(cpp/src/loop/controller_config.cpp); Python tools that need the same numbers (the chunk bounds of
the blender, the policy checks before a run, the teleop operator model) read it here, into frozen
dataclasses with the controller's defaults. Unknown keys and values of the wrong type are a
:class:`~egohumanoid.config.ConfigError` naming the file, the key and what to fix, as in the
controller; a section left empty (``chunk:``) keeps its defaults, as in the controller. The value
ranges are checked by the controller only. tests/python/native/test_controller_config.py checks the keys
against the C++ loader's.

    from egohumanoid.native.controller_config import load_controller_config
    cfg = load_controller_config()              # config/controller.yaml
    cfg.chunk.max_wrist_translation_m           # 0.05

It needs no native library (it reads YAML only); it sits in ``native`` beside the other Python
mirrors of the C++ configs, the lowest layer of its three readers (native.actions, deploy, demos).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

from egohumanoid.config import ConfigError, load_dataclass
from egohumanoid.paths import CONFIG_DIR

#: The committed controller config.
DEFAULT_PATH = CONFIG_DIR / "controller.yaml"

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class ModelSection:
    urdf: str = "models/g1/g1_29dof_dex3.urdf"  # relative to the repository root (or absolute)


@dataclass(frozen=True)
class LoopSection:
    rate_hz: float = 500.0  # control rate [Hz]
    realtime_priority: int = 80  # SCHED_FIFO priority to ask for (0: don't)
    require_realtime: bool = False  # refuse to run without SCHED_FIFO
    receive_priority: int = 0  # SCHED_FIFO priority of the LCM receive threads (0: don't)
    lock_memory: bool = False  # mlockall + prefault stack and heap
    status_rate_hz: float = 50.0  # status publish rate [Hz]


@dataclass(frozen=True)
class TimeoutsSection:
    chunk_timeout_ms: float = 90.0  # RUNNING -> HOLD without a fresh chunk for this long [ms]
    state_timeout_ms: float = 50.0  # robot state older than this is stale [ms]
    auto_start: bool = True  # IDLE -> RUNNING on the first valid chunk
    max_clock_jump_ms: float = 50.0  # sim clock ticks further ahead are rejected unless confirmed [ms]


@dataclass(frozen=True)
class ChunkSection:
    """Chunk acceptance and blending; the chunk length is config/action_space.yaml's chunk_length."""

    max_overlap: int = 10  # cap on the blended overlap m [steps]
    max_age_ms: float = 1000.0  # chunks from older observations are rejected [ms]
    max_future_ms: float = 50.0  # chunks stamped further in the future are rejected [ms]
    max_wrist_translation_m: float = 0.05  # per-step wrist delta bound |dx, dy, dz| [m]
    max_wrist_rotation_rad: float = 0.35  # per-step wrist rotation bound |rx, ry, rz| [rad]
    max_delta_height_m: float = 0.03  # per-step height change bound [m]


@dataclass(frozen=True)
class LocomotionSection:
    vx_forward_m_s: float = 0.2  # bin +1 of vx [m/s]
    vx_backward_m_s: float = 0.1  # bin -1 of vx (magnitude) [m/s]
    vy_m_s: float = 0.2  # bins +-1 of vy [m/s]
    yaw_rad_s: float = 0.3  # bins +-1 of yaw [rad/s]
    max_accel_m_s2: float = 1.0  # velocity command acceleration bound [m/s^2] (angular: [rad/s^2])
    max_jerk_m_s3: float = 5.0  # and jerk bound [m/s^3] (angular: [rad/s^3])
    base_height_m: float = 0.75  # nominal standing pelvis height [m]
    min_base_height_m: float = 0.45  # squat limit [m]
    max_base_height_m: float = 0.80  # [m]


@dataclass(frozen=True)
class WorkspaceSection:
    """Wrist target clamp in the base (pelvis) frame [m]."""

    left_min_m: Vec3 = (-0.10, -0.10, -0.45)
    left_max_m: Vec3 = (0.65, 0.75, 0.45)
    right_min_m: Vec3 = (-0.10, -0.75, -0.45)
    right_max_m: Vec3 = (0.65, 0.10, 0.45)


@dataclass(frozen=True)
class LimitsSection:
    """Joint-space smoothing (ruckig) of arms and hands."""

    arm_max_vel_rad_s: float = 3.0
    arm_max_acc_rad_s2: float = 20.0
    arm_max_jerk_rad_s3: float = 400.0
    hand_max_vel_rad_s: float = 5.0
    hand_max_acc_rad_s2: float = 50.0
    hand_max_jerk_rad_s3: float = 1000.0
    position_margin_rad: float = 0.01  # targets kept this far inside the URDF position limits [rad]


@dataclass(frozen=True)
class GainsSection:
    """PD gains sent with the joint command."""

    waist_kp: float = 200.0
    waist_kd: float = 5.0
    arm_kp: float = 80.0
    arm_kd: float = 3.0
    hand_kp: float = 5.0
    hand_kd: float = 0.2
    estop_kd: float = 3.0  # ESTOP: kp = 0, this damping only


@dataclass(frozen=True)
class IkSection:
    position_weight: float = 1.0  # weighted pose error [1/m]
    orientation_weight: float = 0.5  # and [1/rad]
    max_iterations: int = 150  # per solve
    max_attempts: int = 1  # 1: warm start only
    anti_windup: bool = True  # unreachable: re-anchor that wrist's target at the reached pose
    windup_position_m: float = 0.005  # when the closest solution misses by more than this [m]
    windup_rotation_rad: float = 0.05  # or this [rad]


@dataclass(frozen=True)
class ControllerConfig:
    """config/controller.yaml, section by section; defaults are the controller's
    (cpp/src/loop/controller_config.hpp)."""

    model: ModelSection = field(default_factory=ModelSection)
    loop: LoopSection = field(default_factory=LoopSection)
    timeouts: TimeoutsSection = field(default_factory=TimeoutsSection)
    chunk: ChunkSection = field(default_factory=ChunkSection)
    locomotion: LocomotionSection = field(default_factory=LocomotionSection)
    workspace: WorkspaceSection = field(default_factory=WorkspaceSection)
    limits: LimitsSection = field(default_factory=LimitsSection)
    gains: GainsSection = field(default_factory=GainsSection)
    ik: IkSection = field(default_factory=IkSection)


#: Keys the controller no longer reads, and where the value lives now.
_RETIRED = {("chunk", "num_steps"): "the chunk length is chunk_length in config/action_space.yaml"}


def parse_controller_config(data, where: str = "controller.yaml") -> ControllerConfig:
    """A loaded YAML tree -> ControllerConfig (ConfigError naming ``where`` and the key when wrong)."""
    if data is None:
        return ControllerConfig()
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: the top level must be a mapping of sections, got {type(data).__name__}")
    for (section, key), moved in _RETIRED.items():
        if isinstance(data.get(section), dict) and key in data[section]:
            raise ConfigError(f"{where}:{section}.{key} is no longer a controller setting: {moved}")
    # an empty section keeps its defaults, as in the controller
    data = {name: ({} if value is None else value) for name, value in data.items()}
    return load_dataclass(ControllerConfig, data, where)


def load_controller_config(path: str | Path = DEFAULT_PATH) -> ControllerConfig:
    """Read a controller config file (default config/controller.yaml)."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as e:
        raise ConfigError(f"cannot read the controller config {path}: {e.strerror}") from None
    except yaml.YAMLError as e:
        raise ConfigError(f"{path}: YAML syntax error: {e}") from None
    return parse_controller_config(data, path.name)


#: Camera frames come at the action rate (20 Hz); a policy that infers on every Nth frame sends a chunk
#: every N * 50 ms. The controller's chunk timeout must exceed that by this much (config/controller.yaml's
#: 90 ms default is one frame plus this), or it HOLDs between chunks.
CHUNK_TIMEOUT_MARGIN_MS = 40.0


def chunk_timeout_needed_ms(every: int) -> float:
    """The least ``timeouts.chunk_timeout_ms`` for chunks every ``every`` camera frames."""
    from egohumanoid import spec

    return round(int(every) * spec.STEP_PERIOD_S * 1000.0, 6) + CHUNK_TIMEOUT_MARGIN_MS


def check_chunk_timeout(cfg: ControllerConfig, every: int, where: str = "controller.yaml") -> None:
    """ValueError, saying what to change, when chunks every ``every`` frames would leave the controller
    without a fresh chunk for longer than its timeout (it would HOLD between them)."""
    need = chunk_timeout_needed_ms(every)
    if cfg.timeouts.chunk_timeout_ms < need:
        raise ValueError(
            f"chunks every {every} camera frames ({every * 50} ms apart) with {where} timeouts.chunk_timeout_ms "
            f"= {cfg.timeouts.chunk_timeout_ms:g}: the controller would HOLD between chunks; set it to at least "
            f"{need:g} ms, or infer more often"
        )


def config_for_chunk_every(every: int, out_dir: str | Path, base: str | Path = DEFAULT_PATH) -> Path:
    """``base`` when its chunk timeout suits chunks every ``every`` frames, else a copy in ``out_dir``
    (``controller.yaml``) with ``timeouts.chunk_timeout_ms`` raised to ``chunk_timeout_needed_ms(every)``,
    everything else as in ``base`` (what ``egohumanoid eval --chunk-every N`` runs the controller with)."""
    base = Path(base)
    if load_controller_config(base).timeouts.chunk_timeout_ms >= chunk_timeout_needed_ms(every):
        return base
    data = yaml.safe_load(base.read_text()) or {}
    data.setdefault("timeouts", {})
    if data["timeouts"] is None:
        data["timeouts"] = {}
    data["timeouts"]["chunk_timeout_ms"] = chunk_timeout_needed_ms(every)
    out = Path(out_dir) / "controller.yaml"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(
        f"# {base} with timeouts.chunk_timeout_ms raised for chunks every {every} frames "
        "(native/controller_config.py config_for_chunk_every)\n" + yaml.safe_dump(data, sort_keys=False)
    )
    load_controller_config(out)  # the copy reads as a controller config
    return out
