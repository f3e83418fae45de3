"""Configuration of the MuJoCo fake G1 (config/sim.yaml) as frozen dataclasses."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from egohumanoid.config import ConfigError, load_dataclass, override
from egohumanoid.model.parse import head_camera_size
from egohumanoid.paths import CONFIG_DIR


@dataclass(frozen=True)
class ModelConfig:
    robot_mjcf: str = "models/g1/g1_29dof_dex3.xml"  # robot MJCF, relative to the repo root or absolute
    head_camera: str = "head_camera"  # camera name
    left_ee_site: str = "left_ee"  # end-effector site names
    right_ee_site: str = "right_ee"


@dataclass(frozen=True)
class PhysicsConfig:
    timestep_s: float = 0.002  # physics step [s]
    state_every_n_steps: int = 1  # publish robot state every N steps


@dataclass(frozen=True)
class PDConfig:
    waist_kp: float = 200.0  # [N m / rad]
    waist_kd: float = 5.0  # [N m s / rad]
    arm_kp: float = 100.0
    arm_kd: float = 2.0
    wrist_kp: float = 40.0
    wrist_kd: float = 1.0
    hand_kp: float = 2.0
    hand_kd: float = 0.05
    max_kp: float = 1000.0  # commanded gains above these are rejected
    max_kd: float = 100.0
    max_dq: float = 30.0  # commanded velocity feed-forward beyond this [rad/s] is rejected
    torque_limit_scale: float = 1.0  # scale on the model's actuator force ranges


@dataclass(frozen=True)
class BaseConfig:
    standing_height_m: float = 0.75  # pelvis height standing [m]
    min_height_m: float = 0.45  # squat limit [m]
    max_height_m: float = 0.80
    vx_max_m_s: float = 0.6
    vy_max_m_s: float = 0.4
    yaw_rate_max_rad_s: float = 1.0
    lag_s: float = 0.15  # first-order time constant of vx, vy, yaw rate [s]
    height_lag_s: float = 0.25  # first-order time constant of the height [s]
    accel_max_m_s2: float = 1.5
    yaw_accel_max_rad_s2: float = 3.0
    height_rate_max_m_s: float = 0.3
    accept_speed_m_s: float = 3.0  # commands beyond these are rejected, not clamped
    accept_yaw_rate_rad_s: float = 5.0
    accept_height_range_m: tuple[float, float] = (0.2, 1.2)


@dataclass(frozen=True)
class GaitConfig:
    step_period_s: float = 0.8  # one full gait cycle [s]
    step_height_m: float = 0.06  # swing foot lift [m]
    speed_threshold_m_s: float = 0.02
    yaw_threshold_rad_s: float = 0.05
    blend_s: float = 0.2  # fade time constant of the gait [s]


@dataclass(frozen=True)
class GraspConfig:
    zone_radius_m: float = 0.07  # object centre within this of the palm site [m]
    close_threshold: float = 0.5  # commanded closure in [0, 1] that attaches
    open_threshold: float = 0.25  # closure below which the object detaches
    two_hand_margin_m: float = 0.04  # two-handed objects: each palm within the grip box grown by this [m]
    two_hand_face_depth_m: float = 0.04  # ... and at most this far inside the box from its own side's face [m]
    two_hand_release_m: float = 0.04  # ... detach when the palms move this much further apart than at the attach [m]


@dataclass(frozen=True)
class HandleConfig:
    margin_m: float = 0.06  # a closing palm takes a handle bar within its box grown by this [m]


@dataclass(frozen=True)
class CameraConfig:
    width: int = field(default_factory=lambda: head_camera_size()[0])  # [px]; default: the head camera's
    height: int = field(default_factory=lambda: head_camera_size()[1])  # (config/robot/g1.yaml camera)
    rate_hz: float = 20.0
    depth: bool = False  # also publish depth (float32 z-depth [m])
    slices: int = 12  # facets around rendered capsules/cylinders (MuJoCo default 28)


@dataclass(frozen=True)
class LockstepConfig:
    command_timeout_s: float = 2.0  # wall-clock wait for the controller's commands per step [s]
    chunk_timeout_s: float = 2.0  # wall-clock wait for a policy chunk on a policy frame [s]
    startup_timeout_s: float = 30.0  # the first waits (processes still starting) [s]
    retry_s: float = 0.05  # re-publish period while waiting [s]
    policy_latency_steps: int = 0  # chunk from frame k is due before the clock of step k + this
    start_time_us: int = 1_000_000  # simulated time of step 0 on the wire [us] (must be > 0)


@dataclass(frozen=True)
class RealtimeConfig:
    clock: str = "realtime"  # wire timestamps in real-time mode: realtime | monotonic


@dataclass(frozen=True)
class SimConfig:
    model: ModelConfig = field(default_factory=ModelConfig)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    pd: PDConfig = field(default_factory=PDConfig)
    base: BaseConfig = field(default_factory=BaseConfig)
    gait: GaitConfig = field(default_factory=GaitConfig)
    grasp: GraspConfig = field(default_factory=GraspConfig)
    handle: HandleConfig = field(default_factory=HandleConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    lockstep: LockstepConfig = field(default_factory=LockstepConfig)
    realtime: RealtimeConfig = field(default_factory=RealtimeConfig)

    def __post_init__(self) -> None:
        if self.realtime.clock not in ("monotonic", "realtime"):
            raise ConfigError(f"realtime.clock must be 'monotonic' or 'realtime', got '{self.realtime.clock}'")
        if self.camera.width <= 0 or self.camera.height <= 0 or self.camera.rate_hz <= 0:
            raise ConfigError("camera.width, camera.height and camera.rate_hz must be positive")
        steps = 1.0 / (self.camera.rate_hz * self.physics.timestep_s)
        if abs(steps - round(steps)) > 1e-6:
            raise ConfigError(
                f"camera.rate_hz ({self.camera.rate_hz}) must divide the physics rate "
                f"({1.0 / self.physics.timestep_s:g} Hz) into whole steps"
            )
        if not self.base.min_height_m < self.base.standing_height_m <= self.base.max_height_m:
            raise ConfigError("base: need min_height_m < standing_height_m <= max_height_m")

    @property
    def camera_every_n_steps(self) -> int:
        return int(round(1.0 / (self.camera.rate_hz * self.physics.timestep_s)))


DEFAULT_PATH = CONFIG_DIR / "sim.yaml"


def load_sim_config(path: str | Path | None = None, overrides: list[str] | tuple[str, ...] = ()) -> SimConfig:
    """Load config/sim.yaml (or ``path``) and apply ``section.key=value`` overrides."""
    path = Path(path) if path is not None else DEFAULT_PATH
    if not path.exists():
        raise ConfigError(f"sim config {path} does not exist")
    with open(path) as f:
        data = yaml.safe_load(f) or {}
    cfg = load_dataclass(SimConfig, data, where=path.name)
    for o in overrides:
        cfg = override(cfg, o)
    return dataclasses.replace(cfg)  # re-run __post_init__ checks after overrides
