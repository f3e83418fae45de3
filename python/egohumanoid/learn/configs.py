"""Training configs: frozen dataclasses in a registry, as openpi keeps them.

``get_config(name)`` suggests the closest name on a typo; ``egohumanoid train --config NAME --set
key=value`` overrides any field (dotted for the model: ``--set model.image_size=64``). The paper's
recipe (pi0.5 fine-tuning on 8 x A100, batch 256, 20k steps, AdamW lr 5e-5, weight decay 1e-10,
clip 1.0, cosine with 10k warmup, bf16) is scaled to a from-scratch model on 2 CPU cores: a
larger learning rate (nothing pretrained to protect), short warmup, batch 32.
"""

from __future__ import annotations

import dataclasses
import difflib
from dataclasses import dataclass, field

from egohumanoid.config import load_dataclass
from egohumanoid.learn.augment import AugmentConfig
from egohumanoid.learn.model import ModelConfig
from egohumanoid.learn.subset import EpisodeSubset


@dataclass(frozen=True)
class TrainConfig:
    name: str  # registry name (reported in the run)
    datasets: tuple[str, ...] = ()  # LeRobot v2.1 folders; each frame's `source` column says robot/human
    subsets: tuple[EpisodeSubset, ...] = ()  # one per dataset: the episodes trained on, chosen at load time
    # (learn/subset.py: episodes, styles, actions_from); empty: every episode of every dataset
    ratio: tuple[int, int] = (1, 1)  # robot:human samples per batch, exact ((1, 0) robot-only)
    batch_size: int = 32  # global batch (split across processes under torchrun)
    steps: int = 2000  # optimizer steps (ignored when epochs > 0)
    epochs: float = 0.0  # > 0: train this many epochs of the robot pool's samples (of the human pool's when
    # ratio is (0, h)); steps = ceil(epochs * samples / samples of that pool per batch), fixed at the start
    lr: float = 3e-4  # peak learning rate (AdamW)
    warmup_steps: int = 100  # linear warmup, then cosine decay to lr * final_lr_ratio
    final_lr_ratio: float = 0.1  # lr at the last step / peak lr
    weight_decay: float = 1e-10  # AdamW weight decay (the paper's, effectively none)
    betas: tuple[float, float] = (0.9, 0.95)  # AdamW betas (openpi's)
    clip_grad_norm: float = 1.0  # global gradient-norm clip (the paper's)
    ema_decay: float = 0.999  # EMA of weights (warmed up: min(decay, (1+k)/(10+k))); 0 = off
    precision: str = "fp32"  # fp32 (default: the same numbers on every CPU), bf16 (autocast; where the CPU
    # has it), auto (bf16 where the CPU has it, else fp32: results then differ between machines)
    seed: int = 0  # data order, noise and flow times, init
    log_every: int = 10  # CSV rows every N steps
    save_every: int = 500  # checkpoint every N steps (and at the end)
    keep_checkpoints: int = 2  # newest checkpoints kept
    threads: int = 1  # torch intra-op threads per process (0: torch's default); on a
    # loaded shared 2-core machine 1 thread ran a step 10x faster than 2
    # (OpenMP barriers wait on descheduled threads); raise it on an idle one
    cache_dir: str = ""  # frame cache folder ("" = <dataset>/.egohumanoid_cache)
    idle_filter: bool = True  # leave the frames where a demonstration waits out of the samples
    # (learn/idle.py: a policy without memory cannot learn how long to wait)
    idle_eps: float = 1e-4  # a continuous dim within this "moves nothing" [m or rad per step]
    idle_keep_frames: int = 6  # frames kept at the start of an idle run after motion (coasting to rest)
    idle_compress: bool = True  # the dropped idle frames also leave the action windows: a window skips a
    # wait, so the frame where the robot has come to rest is labelled with what comes next (learn/idle.py)
    augment: AugmentConfig = field(default_factory=AugmentConfig)  # random shift + colour jitter (learn/augment.py)
    fast_step: bool = True  # the training step's fast path (learn/kernels.py in the model, fused AdamW, foreach
    # clipping and EMA); false: the reference code it replaced (`egohumanoid bench train` measures both)
    model: ModelConfig = field(default_factory=ModelConfig)  # the network


_REGISTRY: dict[str, TrainConfig] = {}


def register(cfg: TrainConfig) -> TrainConfig:
    if cfg.name in _REGISTRY:
        raise ValueError(f"training config '{cfg.name}' registered twice")
    _REGISTRY[cfg.name] = cfg
    return cfg


register(TrainConfig(name="cotrain", ratio=(1, 1)))  # the paper's co-training, 1:1
register(TrainConfig(name="cotrain_2to1", ratio=(2, 1), batch_size=30))  # more robot exposure
register(TrainConfig(name="cotrain_1to2", ratio=(1, 2), batch_size=30))
# the robot-only recipe of the per-task models (issue 23): 20 epochs of the task's lab robot episodes
# (~20k steps for 100 Pillow episodes), a checkpoint every 2,000 steps for the closed-loop selection
# (eval/select.py); `--set steps=N` trains N steps instead
register(TrainConfig(name="robot_only", ratio=(1, 0), epochs=20.0, save_every=2000, keep_checkpoints=12))
register(TrainConfig(name="human_only", ratio=(0, 1)))
# a 2,000-step smoke run of the full recipe (README: time on this machine)
register(TrainConfig(name="smoke", ratio=(1, 1), steps=2000, save_every=1000))
# overfit a few episodes (scripts/overfit_check.py: 3 Pillow Placement episodes, ~1,200 samples after the idle
# filter): ~13 epochs at batch 16, a short warmup, cosine to lr/10 (the boundaries of the stop and the turns sharpen
# at the low lr), no EMA lag. 300 steps at a constant lr (2.4 epochs) never learned the turns and strafes.
register(
    TrainConfig(
        name="overfit",
        ratio=(1, 0),
        batch_size=16,
        steps=1000,
        lr=1e-3,
        warmup_steps=50,
        final_lr_ratio=0.1,
        ema_decay=0.0,
        save_every=1000,
        log_every=10,
    )
)

# a model small enough for the tests on a loaded 2-core machine (seconds per run), same code paths
TINY_MODEL = ModelConfig(
    image_size=32,
    widths=(8, 16, 16, 16),
    blocks_per_stage=1,
    groups=4,
    text_buckets=512,
    text_dim=16,
    context_dim=64,
    flow_width=32,
    flow_hidden=64,
    flow_blocks=2,
    discrete_hidden=64,
)
register(
    TrainConfig(
        name="tiny",
        ratio=(1, 0),
        batch_size=8,
        steps=60,
        lr=2e-3,
        warmup_steps=5,
        final_lr_ratio=1.0,
        ema_decay=0.0,
        save_every=60,
        log_every=5,
        augment=AugmentConfig(shift_px=0, brightness=0.0, contrast=0.0, saturation=0.0),  # the tests' exact images
        model=TINY_MODEL,
    )
)


def names() -> list[str]:
    return sorted(_REGISTRY)


def get_config(name: str) -> TrainConfig:
    if name not in _REGISTRY:
        close = difflib.get_close_matches(name, names(), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ValueError(f"unknown training config '{name}'{hint}; known: {', '.join(names())}")
    return _REGISTRY[name]


def to_dict(cfg) -> dict:
    return dataclasses.asdict(cfg)


def from_dict(d: dict) -> TrainConfig:
    return load_dataclass(TrainConfig, d, "train config")
