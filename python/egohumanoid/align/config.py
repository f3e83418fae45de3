"""Alignment settings (config/align.yaml) as frozen dataclasses; every field documents its unit."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from egohumanoid.config import load_dataclass, load_yaml
from egohumanoid.paths import config_path


@dataclass(frozen=True)
class ResampleConfig:
    rate_hz: float = 100.0  # uniform grid [Hz]
    downsample: int = 5  # grid samples per action step (100 Hz -> 20 Hz)
    max_gap_s: float = 0.5  # a recording gap longer than this flags its frames [s]


@dataclass(frozen=True)
class UpperBodyConfig:
    sg_window: int = 11  # Savitzky-Golay window on translations and SO(3) tangent [samples]
    sg_order: int = 3  # polynomial order
    max_interp_gap_s: float = 1.0  # hand-tracking gaps up to this are interpolated, longer ones held [s]
    hand_frame: str = "rigid_fit"  # "rigid_fit" (palm template fitted to 10 palm joints) or "joints" (4 joints)


@dataclass(frozen=True)
class LocomotionConfig:
    sg_window: int = 11  # Savitzky-Golay window on the pelvis trajectory and heading [samples]
    sg_order: int = 3
    heading: str = "facing"  # "facing" (hip line) or "path_tangent" (the paper's variant)
    heading_sg_window: int = 31  # Savitzky-Golay on the facing heading (ours; the base frame's yaw) [samples]
    heading_sg_order: int = 5
    base_lowpass_hz: float = 4.0  # zero-phase low-pass on the pelvis position and heading after the SG; 0 disables [Hz]
    gait_lowpass_hz: float = 0.5  # zero-phase low-pass on vy and yaw rate within each piece of motion; 0 disables [Hz]
    motion_lowpass_hz: float = 2.0  # light low-pass that finds motion and gives vx [Hz]
    motion_off_fraction: float = 0.5  # motion (and the forward state) ends below this fraction of the bin threshold
    min_stand_s: float = 0.25  # shorter pauses in motion are closed [s]
    min_motion_s: float = 0.2  # shorter bursts of motion are dropped [s]
    path_tangent_min_speed_m_s: float = 0.05  # path_tangent: hold the heading below this speed [m/s]
    vx_threshold_m_s: float = 0.04  # bin thresholds
    vy_threshold_m_s: float = 0.04
    yaw_threshold_rad_s: float = 0.2
    discretisation: str = "displacement"  # "displacement" (ours: each run of a bin lasts as long as the measured
    # displacement needs at the bins' speeds) or "threshold" (the paper's rule)
    bin_margin_s: float = 0.5  # displacement: a run's displacement is measured up to this beyond it [s]
    max_stretch: float = 1.0  # displacement: a run lasts at most this times the human's motion
    pace_window_s: float = 1.0  # displacement: the human's pace is its velocity averaged over this (a stride) [s]
    core_speed_fraction: float = 0.5  # displacement (vx, vy): where the pace reaches this fraction of the bin's speed
    # the bin stays on
    min_turn_rad: float = 0.06  # displacement: a turn in place too short for the yaw low-pass turns at least this [rad]
    height_lowpass_hz: float = 0.6  # stand/squat: zero-phase low-pass on the pelvis height that finds where it moves,
    # below the step frequency's gait bob; 0: every step's change is a command [Hz]
    height_rate_m_s: float = 0.02  # stand/squat: the height moves where the low-passed rate exceeds this (hysteresis:
    # it stops below motion_off_fraction of it) [m/s]
    height_smooth_hz: float = 1.5  # stand/squat: the commands are the changes of the height low-passed at this;
    # 0: of the pelvis height itself [Hz]


@dataclass(frozen=True)
class GripperConfig:
    lowpass_hz: float = 6.0  # Butterworth low-pass on hand joint positions [Hz]
    sg_window: int = 11  # Savitzky-Golay window [samples]
    sg_order: int = 3
    fingers: tuple[str, ...] = ("thumb", "index", "middle", "ring", "little")
    close_above: float = 2.4  # mean bend [rad-like, dimensionless]: open -> closed above this
    open_below: float = 1.9  # closed -> open below this


@dataclass(frozen=True)
class RobotConfig:
    base_frame: str = "gravity_aligned"  # the action space's base frame; "pelvis_link" for diagnostics only
    gripper_source: str = "state"  # "state" (hand joint flexion) or "command"
    flexion_joints: tuple[int, ...] = (3, 4, 5, 6)
    flexion_full_rad: tuple[float, ...] = (1.5708, 1.74533, 1.5708, 1.74533)
    left_flexion_sign: float = -1.0
    right_flexion_sign: float = 1.0
    close_above: float = 0.5  # flexion fraction thresholds (hysteresis)
    open_below: float = 0.35
    loco_threshold_scale: float = 1.0
    loco_source: str = "executed"  # "executed" (the logged chunks through the controller's blender) or "command"
    controller_config: str = "config/controller.yaml"  # the blender rules of the recorded controller (repo-relative)


@dataclass(frozen=True)
class AlignConfig:
    resample: ResampleConfig = field(default_factory=ResampleConfig)
    upper_body: UpperBodyConfig = field(default_factory=UpperBodyConfig)
    locomotion: LocomotionConfig = field(default_factory=LocomotionConfig)
    gripper: GripperConfig = field(default_factory=GripperConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)

    def __post_init__(self):
        for name, c in (("upper_body", self.upper_body), ("locomotion", self.locomotion), ("gripper", self.gripper)):
            if c.sg_window % 2 != 1 or c.sg_window <= c.sg_order:
                raise ValueError(f"{name}.sg_window must be odd and larger than sg_order, got {c.sg_window}")
        lo = self.locomotion
        if lo.heading_sg_window % 2 != 1 or lo.heading_sg_window <= lo.heading_sg_order:
            raise ValueError(
                f"locomotion.heading_sg_window must be odd and larger than heading_sg_order, got {lo.heading_sg_window}"
            )
        if self.upper_body.hand_frame not in ("rigid_fit", "joints"):
            raise ValueError(
                f"upper_body.hand_frame must be 'rigid_fit' or 'joints', got '{self.upper_body.hand_frame}'"
            )
        if self.locomotion.heading not in ("facing", "path_tangent"):
            raise ValueError(f"locomotion.heading must be 'facing' or 'path_tangent', got '{self.locomotion.heading}'")
        if lo.discretisation not in ("displacement", "threshold"):
            raise ValueError(
                f"locomotion.discretisation must be 'displacement' or 'threshold', got '{lo.discretisation}'"
            )
        if lo.max_stretch < 1.0 or lo.bin_margin_s < 0:
            raise ValueError(
                f"locomotion.max_stretch must be >= 1 and bin_margin_s >= 0, got {lo.max_stretch}, {lo.bin_margin_s}"
            )
        if self.gripper.open_below > self.gripper.close_above:
            raise ValueError("gripper.open_below must not exceed gripper.close_above (hysteresis)")
        if self.robot.base_frame not in ("gravity_aligned", "pelvis_link"):
            raise ValueError(
                f"robot.base_frame must be 'gravity_aligned' or 'pelvis_link', got '{self.robot.base_frame}'"
            )
        if self.robot.gripper_source not in ("state", "command"):
            raise ValueError(f"robot.gripper_source must be 'state' or 'command', got '{self.robot.gripper_source}'")
        if self.robot.loco_source not in ("executed", "command"):
            raise ValueError(f"robot.loco_source must be 'executed' or 'command', got '{self.robot.loco_source}'")
        if self.resample.downsample < 1:
            raise ValueError("resample.downsample must be >= 1")

    @property
    def step_s(self) -> float:
        """Action step period [s]."""
        return self.resample.downsample / self.resample.rate_hz


def load_align_config(path: str | Path | None = None, overrides: dict | None = None) -> AlignConfig:
    """config/align.yaml (or ``path``), then ``overrides`` (a nested dict) on top."""
    cfg = load_yaml(AlignConfig, path or config_path("align.yaml"))
    if overrides:
        merged = {}
        for f in dataclasses.fields(cfg):
            sub = dataclasses.asdict(getattr(cfg, f.name))
            sub.update(overrides.get(f.name, {}))
            merged[f.name] = sub
        unknown = set(overrides) - set(merged)
        if unknown:
            raise ValueError(f"unknown config section(s) {sorted(unknown)}")
        cfg = load_dataclass(AlignConfig, merged)
    return cfg
