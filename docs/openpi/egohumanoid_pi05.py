"""pi0.5 fine-tuning on EgoHumanoid's LeRobot datasets: a config file for an openpi checkout.

Copy this file into an openpi checkout as ``src/openpi/policies/egohumanoid_policy.py`` and add
``*egohumanoid_policy.TRAIN_CONFIGS`` to ``_CONFIGS`` in ``src/openpi/training/config.py``
(docs/openpi.md walks through it: norm stats, the co-training sampler, training, serving).

What it encodes, from the paper (appendix "Policy Architecture and Training", section
"Multi-source Data Sampling") and from this project's export (python/egohumanoid/formats/lerobot.py):

- one image, the head camera at 224 x 224; no proprioceptive state (the model's state input is
  all zeros); the language instruction from the dataset's task;
- 18-D actions (egohumanoid.spec), padded to openpi's 32 by its model transforms and cut back to
  18 on the way out; chunks of 50 steps at 20 Hz;
- per-task robot:human sampling ratios within each mini-batch (1:2 for the coarse-grasp pillow
  task, 2:1 for the fine-manipulation tasks);
- batch 256, AdamW, peak learning rate 5e-5, weight decay 1e-10, gradient clipping 1.0, cosine
  schedule with 10,000 warm-up steps, 20,000 steps, bfloat16;
- norm stats in openpi's format: the export writes ``norm_stats.json`` (quantiles too: pi0.5
  normalises with q01/q99); copy it to ``assets/<config name>/egohumanoid/norm_stats.json``.

The top half (constants, transforms, mixture weights, the norm-stats check) needs only numpy, so
the project's tests check it against the export without openpi; the TrainConfigs at the bottom
are built only where openpi imports.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
from collections.abc import Sequence

import numpy as np

# ---- the data contract: what the export writes and what the robot sends -------------------------------
DATASET_IMAGE_KEY = "observation.images.ego"  # LeRobot video feature written by `egohumanoid export lerobot`
DATASET_ACTION_KEY = "action"  # (18,) float32 per frame
DATASET_SOURCE_KEY = "source"  # "robot" or "human" per frame (a string column)
OBS_IMAGE_KEY = "observation/image"  # what the robot sends (config/policy.yaml openpi.image_key)
PROMPT_KEY = "prompt"  # the instruction (openpi.prompt_key; from the task in training)
IMAGE_SIZE = 224  # [px], square
ACTION_DIM = 18  # egohumanoid.spec.ACTION_DIM
MODEL_ACTION_DIM = 32  # openpi's pi0 / pi0.5 action width (actions are zero-padded)
ACTION_HORIZON = 50  # steps per chunk (egohumanoid.spec.CHUNK_LENGTH)
FPS = 20  # [Hz]


@dataclasses.dataclass(frozen=True)
class Hyperparameters:
    """The paper's training set-up (appendix "Policy Architecture and Training")."""

    batch_size: int = 256  # 8 x A100, 32 per GPU
    peak_lr: float = 5e-5  # AdamW
    weight_decay: float = 1e-10  # "effectively negligible"
    clip_gradient_norm: float = 1.0
    warmup_steps: int = 10_000  # cosine decay after a linear warm-up
    num_train_steps: int = 20_000
    dtype: str = "bfloat16"  # mixed precision throughout


PAPER = Hyperparameters()

#: robot:human frames per mini-batch, per task (paper, "Scaling" section: coarse grasping favours human
#: data, fine manipulation robot data). Trash disposal's best ratio is not stated in the text: 1:1.
MIXTURES: dict[str, tuple[int, int]] = {
    "pillow_placement": (1, 2),
    "trash_disposal": (1, 1),
    "toy_transfer": (2, 1),
    "cart_stowing": (2, 1),
}


# ---- transforms (openpi's DataTransformFn protocol: a callable dict -> dict) -------------------------
def _image_hwc_uint8(img) -> np.ndarray:
    """LeRobot yields float32 (3, H, W) in [0, 1]; the robot sends uint8 (H, W, 3). Both -> uint8 (H, W, 3)."""
    img = np.asarray(img)
    if np.issubdtype(img.dtype, np.floating):
        img = np.clip(np.round(img * 255.0), 0, 255).astype(np.uint8)
    if img.ndim == 3 and img.shape[0] == 3 and img.shape[2] != 3:
        img = np.transpose(img, (1, 2, 0))
    if img.shape != (IMAGE_SIZE, IMAGE_SIZE, 3) or img.dtype != np.uint8:
        raise ValueError(
            f"'{OBS_IMAGE_KEY}' must be a {IMAGE_SIZE}x{IMAGE_SIZE} RGB image, got {img.dtype} {img.shape}"
        )
    return np.ascontiguousarray(img)


@dataclasses.dataclass(frozen=True)
class EgoHumanoidInputs:
    """Dataset sample or robot observation -> pi0.5 inputs: the head image as the base view, the two
    wrist views absent (zero images, masked out), no state (zeros), actions (training only), prompt."""

    mask_absent_views: bool = True  # pi0 / pi0.5 mask missing views; set False only for pi0-FAST

    def __call__(self, data: dict) -> dict:
        base = _image_hwc_uint8(data[OBS_IMAGE_KEY])
        absent = np.zeros_like(base)
        out = {
            "state": np.zeros(MODEL_ACTION_DIM, np.float32),  # no proprioception (paper): constant input
            "image": {"base_0_rgb": base, "left_wrist_0_rgb": absent, "right_wrist_0_rgb": absent},
            "image_mask": {
                "base_0_rgb": np.True_,
                "left_wrist_0_rgb": np.bool_(not self.mask_absent_views),
                "right_wrist_0_rgb": np.bool_(not self.mask_absent_views),
            },
        }
        if "actions" in data:
            a = np.asarray(data["actions"], np.float32)
            if a.shape[-1] != ACTION_DIM:
                raise ValueError(f"actions must have {ACTION_DIM} dims (egohumanoid.spec), got shape {a.shape}")
            out["actions"] = a
        if PROMPT_KEY in data:
            p = data[PROMPT_KEY]
            out["prompt"] = p.decode() if isinstance(p, bytes) else p
        return out


@dataclasses.dataclass(frozen=True)
class EgoHumanoidOutputs:
    """Model output -> the robot's (50, 18) chunk (drops openpi's padding dims)."""

    def __call__(self, data: dict) -> dict:
        a = np.asarray(data["actions"])
        if a.shape[-2] < ACTION_HORIZON or a.shape[-1] < ACTION_DIM:
            raise ValueError(f"model actions of shape {a.shape}: need at least ({ACTION_HORIZON}, {ACTION_DIM})")
        return {"actions": np.ascontiguousarray(a[..., :ACTION_HORIZON, :ACTION_DIM], dtype=np.float32)}


# ---- co-training mixture -----------------------------------------------------------------------------
def mixture_weights(sources: Sequence[str], robot_to_human: tuple[float, float]) -> np.ndarray:
    """Per-frame sampling probabilities (summing to 1) such that a mini-batch drawn with replacement holds
    robot and human frames in the ratio ``robot_to_human`` in expectation, whatever each source's size."""
    src = np.asarray(sources).astype(str)
    r, h = (float(x) for x in robot_to_human)
    if r < 0 or h < 0 or r + h == 0:
        raise ValueError(f"robot:human ratio {robot_to_human} must be non-negative and not both zero")
    unknown = sorted(set(src) - {"robot", "human"})
    if unknown:
        raise ValueError(f"source values must be 'robot' or 'human', found {unknown}")
    w = np.zeros(len(src))
    for name, share in (("robot", r / (r + h)), ("human", h / (r + h))):
        n = int((src == name).sum())
        if share > 0 and n == 0:
            raise ValueError(f"the ratio asks for {name} frames but the dataset has none")
        if n:
            w[src == name] = share / n
    return w


# ---- norm stats --------------------------------------------------------------------------------------
def check_norm_stats(path: str | pathlib.Path) -> dict:
    """Read an openpi ``norm_stats.json`` ({"norm_stats": {"actions": {mean, std, q01, q99}}}) and check it
    is what pi0.5's quantile normalisation needs; returns the actions' stats as arrays."""
    path = pathlib.Path(path)
    d = json.loads(path.read_text())
    if set(d) != {"norm_stats"} or not isinstance(d["norm_stats"], dict):
        raise ValueError(f"{path}: top level must be exactly {{'norm_stats': {{...}}}}, got keys {sorted(d)}")
    if "actions" not in d["norm_stats"]:
        raise ValueError(f"{path}: norm_stats has no 'actions' entry (keys {sorted(d['norm_stats'])})")
    out = {}
    for key, entry in d["norm_stats"].items():
        missing = {"mean", "std", "q01", "q99"} - set(entry)
        if missing:
            raise ValueError(f"{path}: norm_stats.{key} lacks {sorted(missing)} (pi0.5 normalises with q01/q99)")
        for k in ("mean", "std", "q01", "q99"):
            v = np.asarray(entry[k], dtype=float)
            if key == "actions" and v.shape != (ACTION_DIM,):
                raise ValueError(f"{path}: norm_stats.actions.{k} has shape {v.shape}, expected ({ACTION_DIM},)")
            if not np.all(np.isfinite(v)):
                raise ValueError(f"{path}: norm_stats.{key}.{k} holds non-finite values")
            out.setdefault(key, {})[k] = v
        s = out[key]
        if np.any(s["std"] <= 0) or np.any(s["q99"] - s["q01"] <= 0):
            raise ValueError(
                f"{path}: norm_stats.{key}: need std > 0 and q99 > q01 in every dimension "
                "(a zero spread divides by ~0 when normalising)"
            )
    return out["actions"]


# ---- openpi TrainConfigs (only where openpi imports) -------------------------------------------------
try:
    from openpi import transforms as _transforms
    from openpi.models import pi0_config as _pi0_config
    from openpi.training import config as _config
    from openpi.training import optimizer as _optimizer
    from openpi.training import weight_loaders as _weight_loaders
except ImportError:  # outside an openpi checkout: the checks above still work
    _config = None

TRAIN_CONFIGS: list = []

if _config is not None:

    @dataclasses.dataclass(frozen=True)
    class LeRobotEgoHumanoidDataConfig(_config.DataConfigFactory):
        """Our LeRobot v2.1 export -> pi0.5: dataset keys renamed to the robot's, the transforms above."""

        default_prompt: str | None = None  # used when a sample has no task / the robot sends no prompt

        def create(self, assets_dirs: pathlib.Path, model_config) -> _config.DataConfig:
            repack = _transforms.Group(
                inputs=[
                    _transforms.RepackTransform(
                        {OBS_IMAGE_KEY: DATASET_IMAGE_KEY, "actions": DATASET_ACTION_KEY, PROMPT_KEY: "prompt"}
                    )
                ]
            )
            data = _transforms.Group(inputs=[EgoHumanoidInputs()], outputs=[EgoHumanoidOutputs()])
            model = _config.ModelTransformFactory(default_prompt=self.default_prompt)(model_config)
            return dataclasses.replace(
                self.create_base_config(assets_dirs, model_config),
                repack_transforms=repack,
                data_transforms=data,
                model_transforms=model,
                action_sequence_keys=(DATASET_ACTION_KEY,),
            )

    def train_config(task: str, repo_id: str, hp: Hyperparameters = PAPER) -> _config.TrainConfig:
        """``pi05_egohumanoid_<task>``: the paper's set-up on the dataset ``repo_id`` (a local LeRobot root or
        a hub id); its robot:human ratio is ``MIXTURES[task]`` (docs/openpi.md: the sampler)."""
        return _config.TrainConfig(
            name=f"pi05_egohumanoid_{task}",
            model=_pi0_config.Pi0Config(
                pi05=True,
                action_dim=MODEL_ACTION_DIM,
                action_horizon=ACTION_HORIZON,
                discrete_state_input=False,
                dtype=hp.dtype,
            ),
            data=LeRobotEgoHumanoidDataConfig(
                repo_id=repo_id,
                assets=_config.AssetsConfig(asset_id="egohumanoid"),
                base_config=_config.DataConfig(prompt_from_task=True),
            ),
            batch_size=hp.batch_size,
            lr_schedule=_optimizer.CosineDecaySchedule(
                warmup_steps=hp.warmup_steps, peak_lr=hp.peak_lr, decay_steps=hp.num_train_steps
            ),
            optimizer=_optimizer.AdamW(weight_decay=hp.weight_decay, clip_gradient_norm=hp.clip_gradient_norm),
            weight_loader=_weight_loaders.CheckpointWeightLoader("gs://openpi-assets/checkpoints/pi05_base/params"),
            num_train_steps=hp.num_train_steps,
        )

    TRAIN_CONFIGS = [train_config(task, f"egohumanoid/{task}") for task in MIXTURES]
