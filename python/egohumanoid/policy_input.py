"""The policy's image input size: one definition, ``input.image_size_px`` in config/policy.yaml.

Every frame a policy is trained on or sent has this size: the LeRobot export's
``observation.image`` (formats/lerobot_core.py), the view-aligned human frames (align/view), and
what an ``openpi:`` client sends a remote policy (policy/openpi/remote.py; openpi's pi0.5 reads
224 x 224). The robot's head camera renders at its own size (config/robot/g1.yaml ``camera``),
which may differ: frames are resized to this one on export.
"""

from __future__ import annotations

from dataclasses import dataclass

from egohumanoid.config import ConfigError, load_yaml
from egohumanoid.paths import CONFIG_DIR


@dataclass(frozen=True)
class InputConfig:
    image_size_px: int = 224  # side of the square image every policy reads [px]

    def __post_init__(self):
        if not 16 <= self.image_size_px <= 4096:
            raise ConfigError(f"policy.yaml:input.image_size_px must be in [16, 4096], got {self.image_size_px}")


def load_input_config(path=None) -> InputConfig:
    return load_yaml(InputConfig, path or CONFIG_DIR / "policy.yaml", "input")


#: Side of the square policy image [px] (config/policy.yaml ``input.image_size_px``).
IMAGE_SIZE_PX: int = load_input_config().image_size_px
