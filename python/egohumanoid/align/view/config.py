"""View-alignment configuration (config/view.yaml) as frozen dataclasses."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

import egohumanoid.align.view.camera as cam
from egohumanoid.config import ConfigError, load_dataclass, load_yaml
from egohumanoid.paths import CONFIG_DIR
from egohumanoid.policy_input import IMAGE_SIZE_PX


@dataclasses.dataclass(frozen=True)
class CameraConfig:
    fovy_deg: float = 60.0  # source camera vertical field of view [deg]
    width_px: int = 640  # image size the intrinsics refer to
    height_px: int = 360
    height_m: float = 1.6  # source camera height above the floor [m]
    pitch_down_deg: float = 30.0  # source camera pitch below the horizon [deg]

    def K_for(self, hw: tuple[int, int]) -> np.ndarray:
        """Intrinsics for an image of size ``hw`` (rescaled from the configured size)."""
        K = cam.intrinsics_from_fovy(self.fovy_deg, self.width_px, self.height_px)
        if tuple(hw) != (self.height_px, self.width_px):
            K = cam.scale_intrinsics(K, (self.height_px, self.width_px), tuple(hw))
        return K


@dataclasses.dataclass(frozen=True)
class TargetConfig:
    drop_m: float = 0.25  # robot camera below the human camera [m]
    train_noise_m: float = 0.05  # +- uniform noise on drop_m at training time [m]
    noise_per_frame: bool = False  # one draw per frame instead of per episode
    along_gravity: bool = True  # drop along gravity (needs camera pitch) or camera +y
    extra_pitch_down_deg: float = 0.0  # extra downward pitch of the robot camera [deg]
    T_src_to_dst: tuple[float, ...] = ()  # calibrated 4x4 row-major; overrides the above


@dataclasses.dataclass(frozen=True)
class OutputConfig:
    height_px: int = IMAGE_SIZE_PX  # the policy's input (config/policy.yaml input.image_size_px)
    width_px: int = IMAGE_SIZE_PX


@dataclasses.dataclass(frozen=True)
class ReprojectConfig:
    supersample: str | int = "auto"  # integer factor or "auto"
    prefilter: bool = True  # anti-alias when downsampling
    decimate: bool = True  # subsample the low-passed source (2x faster, ~0.5 dB)
    fill_cracks: bool = True  # close one-pixel cracks
    near_m: float = 0.05  # near clip of the robot camera [m]


@dataclasses.dataclass(frozen=True)
class DepthConfig:
    provider: str = "file"  # sim | file | moge
    file_scale: float | None = None  # metres per stored unit (None: npy m, png mm)
    moge_weights: str = ""  # local MoGe weights
    moge_device: str = "cpu"
    scale_from_floor: bool = False  # rescale with the floor-plane method


@dataclasses.dataclass(frozen=True)
class InpaintConfig:
    provider: str = "opencv"  # opencv | sd2
    method: str = "telea"  # opencv method: telea | ns
    radius_px: float = 3.0  # opencv radius [px]
    pyramid_levels: int = 1  # opencv: fill at 1/2^L resolution (0: full; inpaint.py OpenCVInpainter)
    feather_px: float = 4.0  # paste-back feathering [px]
    sd2_model_path: str = ""  # local diffusers folder
    sd2_steps: int = 20
    sd2_guidance_scale: float = 7.5
    sd2_prompt: str = ""
    sd2_device: str = "cpu"
    seed: int = 0
    temporal: bool = False  # video consistency option
    temporal_alpha: float = 0.5  # current-frame weight in persistent holes


@dataclasses.dataclass(frozen=True)
class ViewConfig:
    camera: CameraConfig = CameraConfig()
    target: TargetConfig = TargetConfig()
    output: OutputConfig = OutputConfig()
    reproject: ReprojectConfig = ReprojectConfig()
    depth: DepthConfig = DepthConfig()
    inpaint: InpaintConfig = InpaintConfig()
    batch_size: int = 16  # frames per batch

    @property
    def out_hw(self) -> tuple[int, int]:
        return (self.output.height_px, self.output.width_px)

    def validate(self) -> ViewConfig:
        if self.depth.provider not in ("sim", "file", "moge"):
            raise ConfigError(f"depth.provider must be sim, file or moge, got '{self.depth.provider}'")
        if self.inpaint.provider not in ("opencv", "sd2"):
            raise ConfigError(f"inpaint.provider must be opencv or sd2, got '{self.inpaint.provider}'")
        if self.target.T_src_to_dst and len(self.target.T_src_to_dst) != 16:
            raise ConfigError(
                f"target.T_src_to_dst needs 16 numbers (4x4 row-major), got {len(self.target.T_src_to_dst)}"
            )
        if self.target.train_noise_m < 0 or self.target.train_noise_m >= abs(self.target.drop_m) + 1.0:
            raise ConfigError(f"target.train_noise_m must be >= 0 and small, got {self.target.train_noise_m}")
        if min(self.out_hw) <= 0 or self.batch_size <= 0:
            raise ConfigError("output size and batch_size must be positive")
        return self

    def target_transform(self, drop_m: float | None = None) -> np.ndarray:
        """``T_src_to_dst`` from the config (calibrated matrix if given, else the lowered camera)."""
        t = self.target
        if t.T_src_to_dst:
            return np.asarray(t.T_src_to_dst, dtype=np.float64).reshape(4, 4)
        pitch = math.radians(self.camera.pitch_down_deg) if t.along_gravity else None
        return cam.lowered_camera_transform(
            t.drop_m if drop_m is None else drop_m, pitch, math.radians(t.extra_pitch_down_deg)
        )

    def target_transforms(self, pitch_down_rad) -> np.ndarray:
        """(K, 4, 4) ``T_src_to_dst`` for frames whose camera is pitched ``pitch_down_rad`` (K,) below the
        horizon [rad] (the headset's IMU): the configured drop along gravity at each frame's own pitch; the
        fixed :meth:`target_transform` when ``along_gravity`` is off or a calibrated matrix is set."""
        t = self.target
        pitch = np.atleast_1d(np.asarray(pitch_down_rad, dtype=np.float64))
        if t.T_src_to_dst or not t.along_gravity:
            return np.repeat(self.target_transform()[None], len(pitch), axis=0)
        extra = math.radians(t.extra_pitch_down_deg)
        return np.stack([cam.lowered_camera_transform(t.drop_m, float(p), extra) for p in pitch])


DEFAULT_PATH = CONFIG_DIR / "view.yaml"


def load_view_config(path: str | Path | None = None, data: dict | None = None) -> ViewConfig:
    """From ``path`` (default config/view.yaml) or from a dict."""
    if data is not None:
        return load_dataclass(ViewConfig, data).validate()
    return load_yaml(ViewConfig, path or DEFAULT_PATH).validate()
