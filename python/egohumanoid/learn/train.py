"""The training loop: co-training batches, AdamW + warmup/cosine + clipping + EMA, bf16 autocast,
CSV log + PNG loss curve, safetensors checkpoints with exact resume, DistributedDataParallel (the
step's parts in learn/optim.py, the process group in learn/distributed.py).

Everything random is a function of ``(seed, step)`` (the sampler's batches, the flow noise and
times, drawn for the whole global batch and sliced per process), so a resumed run reproduces the
uninterrupted one step for step, and ``torchrun --nproc_per_node N`` trains the same model as one
process with the same global batch (the per-sample losses are averaged; GroupNorm has no batch
statistics), up to floating-point summation order.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import logging
import math
import sys
import time
from pathlib import Path

import numpy as np
import torch

from egohumanoid import spec
from egohumanoid.learn import checkpoint
from egohumanoid.learn.augment import augment, generator
from egohumanoid.learn.configs import TrainConfig, to_dict
from egohumanoid.learn.data import TrainingData
from egohumanoid.learn.distributed import Dist, global_mean, init_distributed
from egohumanoid.learn.idle import IdleFilter
from egohumanoid.learn.model import VLA, sample_time
from egohumanoid.learn.norm import CONTINUOUS_DIMS, QuantileNorm
from egohumanoid.learn.optim import Ema, clip_gradients, lr_at, make_optimizer
from egohumanoid.learn.sampler import RatioSampler

log = logging.getLogger(__name__)

CSV_FIELDS = (
    "step",
    "loss",
    "flow",
    "bins",
    "gripper",
    "lr",
    "grad_norm",
    "samples_per_s",
    "robot_epochs",
    "human_epochs",
    "wall_s",
)


def resolve_steps(cfg: TrainConfig, robot_samples: int, human_samples: int) -> TrainConfig:
    """``cfg`` with ``steps`` fixed from ``epochs`` (when > 0): epochs of the robot pool (of the human pool
    for a human-only ratio) at that pool's exact share of each batch."""
    if cfg.epochs <= 0:
        return cfg
    r, h = cfg.ratio
    share, n, name = (r, robot_samples, "robot") if r > 0 else (h, human_samples, "human")
    per_batch = cfg.batch_size * share // (r + h)
    if n == 0 or per_batch == 0:
        raise ValueError(f"epochs={cfg.epochs}: the {name} pool has {n} samples and {per_batch} per batch")
    return dataclasses.replace(cfg, steps=int(math.ceil(cfg.epochs * n / per_batch)))


def bf16_supported(device: torch.device) -> bool:
    if device.type == "cuda":
        return torch.cuda.is_bf16_supported()
    fn = getattr(torch.cpu, "_is_avx512_bf16_supported", None)
    amx = getattr(torch.cpu, "_is_amx_tile_supported", None)
    return bool((fn and fn()) or (amx and amx()))


def resolve_precision(choice: str, device: torch.device) -> str:
    if choice not in ("auto", "bf16", "fp32"):
        raise ValueError(f"precision '{choice}': use auto, bf16 or fp32")
    if choice == "auto":
        return "bf16" if bf16_supported(device) else "fp32"
    if choice == "bf16" and not bf16_supported(device):
        raise ValueError(f"precision bf16: this {device.type} has no bf16 support; use fp32 or auto")
    return choice


def to_tensors(b: dict, norm: QuantileNorm, dev: torch.device) -> dict[str, torch.Tensor]:
    a = b["actions"]
    cont = norm.normalize(a[..., list(CONTINUOUS_DIMS)])
    return {
        "images": torch.from_numpy(b["images"]).to(dev),
        "tokens": torch.from_numpy(b["tokens"]).to(dev),
        "cont": torch.from_numpy(cont).to(dev),
        "bins_cls": torch.from_numpy((a[..., spec.LOCOMOTION] + 1).round().astype(np.int64)).to(dev),
        "grip": torch.from_numpy(a[..., spec.GRIPPER].astype(np.float32)).to(dev),
        "mask": torch.from_numpy(~b["action_is_pad"]).to(dev),
    }


def flow_noise(cfg: TrainConfig, step: int, n: int) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(int(np.random.default_rng([cfg.seed, step, 7]).integers(2**62)))
    noise = torch.randn(n, cfg.model.chunk_length, len(CONTINUOUS_DIMS), generator=g)
    return noise, sample_time(g, n, cfg.model.time_beta)


class _Log:
    def __init__(self, run_dir: Path, resume_step: int, enabled: bool):
        self.path = run_dir / "train_log.csv"
        self.enabled = enabled
        if not enabled:
            return
        rows = []
        if self.path.exists() and resume_step > 0:  # keep the rows up to the resumed step
            with open(self.path) as f:
                rows = [r for r in csv.DictReader(f) if int(r["step"]) <= resume_step]
        self.f = open(self.path, "w", newline="")  # noqa: SIM115 - a child process log, closed when the process is stopped
        self.w = csv.DictWriter(self.f, fieldnames=CSV_FIELDS)
        self.w.writeheader()
        self.w.writerows(rows)

    def row(self, **kw) -> None:
        if self.enabled:
            self.w.writerow({k: kw[k] for k in CSV_FIELDS})
            self.f.flush()

    def close(self) -> None:
        if self.enabled:
            self.f.close()


def plot_loss(csv_path: Path, png: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(csv_path) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return
    st = np.array([int(r["step"]) for r in rows])
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for k in ("loss", "flow", "bins", "gripper"):
        ax.plot(st, [float(r[k]) for r in rows], label=k, lw=1.5 if k == "loss" else 0.8)
    ax.set_yscale("log")
    ax.set_ylabel("loss")
    ax.legend()
    ax.set_title(title)
    ax2.plot(st, [float(r["lr"]) for r in rows])
    ax2.set_ylabel("learning rate")
    ax2.set_xlabel("step")
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)


def train(
    cfg: TrainConfig, run_dir: str | Path, resume: bool = False, until: int | None = None, progress: bool = True
) -> dict:
    """Train ``cfg`` into ``run_dir``; ``until`` stops (with a checkpoint) at that step. Returns a summary."""
    run_dir = Path(run_dir).resolve()
    dd, dev = init_distributed()
    out = _train(cfg, run_dir, resume, until, progress, dd, dev)
    if dd.world > 1:
        # Every process past its last collective before any tears the group down (a process that
        # destroyed it while another was still reducing aborted in gloo's threads). On an exception
        # the group is left alone: destroying it while others wait in a collective would hang them.
        import torch.distributed as dist

        dist.barrier()
        dist.destroy_process_group()
    return out


def _train(cfg, run_dir, resume, until, progress, dd: Dist, dev) -> dict:
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    if cfg.batch_size % dd.world:
        raise ValueError(f"batch_size {cfg.batch_size} is not divisible by the {dd.world} processes")
    precision = resolve_precision(cfg.precision, dev)
    run_dir.mkdir(parents=True, exist_ok=True)
    idle = IdleFilter(cfg.idle_eps, cfg.idle_keep_frames) if cfg.idle_filter else None
    data = TrainingData(
        list(cfg.datasets),
        cfg.model.image_size,
        cfg.model.chunk_length,
        cfg.model.text_buckets,
        cfg.model.text_max_tokens,
        cfg.cache_dir or None,
        idle,
        cfg.idle_compress,
        cfg.subsets,
    )
    cfg = resolve_steps(cfg, len(data.pools["robot"]), len(data.pools["human"]))
    starts = data.training_starts()
    sampler = RatioSampler(len(data.pools["robot"]), len(data.pools["human"]), cfg.batch_size, cfg.ratio, cfg.seed)
    norm = QuantileNorm.from_actions(data.all_actions())
    torch.manual_seed(cfg.seed)
    model = VLA(cfg.model).to(dev).set_fast(cfg.fast_step)
    opt = make_optimizer(cfg, model)
    ema = None
    step = 0
    if resume:
        ck = checkpoint.latest(run_dir)
        if ck is None:
            raise ValueError(f"--resume: {run_dir} has no checkpoint yet; start without --resume")
        step, ema_saved = checkpoint.load_for_resume(ck, model, opt)
        if cfg.ema_decay > 0 and ema_saved is not None:
            ema = {k: v.to(dev) for k, v in ema_saved.items()}
        if dd.main:
            log.info("resumed %s at step %d", ck, step)
    averager = Ema(cfg, model, ema) if cfg.ema_decay > 0 else None
    ema = averager.ema if averager is not None else None
    net = model
    if dd.world > 1:
        from torch.nn.parallel import DistributedDataParallel

        net = DistributedDataParallel(model, device_ids=[dev.index] if dev.type == "cuda" else None)
    if dd.main:
        (run_dir / "config.json").write_text(json.dumps(to_dict(cfg), indent=1))
    end = cfg.steps if until is None else min(cfg.steps, until)
    nr, nh = sampler.per_batch
    if progress and dd.main and step < end:
        per_step = _time_one_step(model, data, norm, sampler, cfg, precision, dev)
        left = (end - step) * per_step
        eps = ", ".join(
            f"{sampler.epoch_of(k, end) - sampler.epoch_of(k, step):.1f} epochs of {len(data.pools[k])} {k} samples"
            for k, n in (("robot", nr), ("human", nh))
            if n
        )
        print(
            f"train: {end - step} steps ({eps}); one step took {per_step:.2f} s here, so expect "
            f"~{_duration(left)} of wall time ({dd.world} process(es), {cfg.threads or 'default'} thread(s) each)",
            file=sys.stderr,
            flush=True,
        )
    per = cfg.batch_size // dd.world
    logf = _Log(run_dir, step, dd.main)
    bar = None
    if progress and dd.main and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=cfg.steps, initial=step, unit="step", file=sys.stderr, mininterval=0.5)
    t_start, t_last, last_step = time.monotonic(), time.monotonic(), step
    loss_v, parts, gn = float("nan"), {}, 0.0
    model.train()
    try:
        while step < end:
            r_idx, h_idx = sampler.batch(step)
            picks = [("robot", j) for j in r_idx] + [("human", j) for j in h_idx]
            mine = picks[dd.rank * per : (dd.rank + 1) * per]
            groups = [
                (name, np.array([j for n, j in mine if n == name], dtype=np.int64)) for name in ("robot", "human")
            ]
            b = to_tensors(data.batch(groups), norm, dev)
            if cfg.augment.enabled:  # drawn for the global batch's samples of this process, from (seed, step)
                g = generator(cfg.seed, step)
                b["images"] = augment(b["images"].cpu(), cfg.augment, g, dd.rank * per, cfg.batch_size).to(dev)
            noise, t = flow_noise(cfg, step, cfg.batch_size)
            noise, t = (
                noise[dd.rank * per : (dd.rank + 1) * per].to(dev),
                t[dd.rank * per : (dd.rank + 1) * per].to(dev),
            )
            lr = lr_at(cfg, step)
            for g in opt.param_groups:
                g["lr"] = lr
            with torch.autocast(dev.type, dtype=torch.bfloat16, enabled=precision == "bf16"):
                loss, parts = net(b["images"], b["tokens"], b["cont"], b["bins_cls"], b["grip"], b["mask"], noise, t)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            gn = clip_gradients(cfg, model)
            opt.step()
            if averager is not None:
                averager.update(step)
            step += 1
            loss_v, parts = global_mean(float(loss.detach()), parts, dd)
            if step % cfg.log_every == 0 or step == cfg.steps:
                now = time.monotonic()
                sps = (step - last_step) * cfg.batch_size / max(now - t_last, 1e-9)
                t_last, last_step = now, step
                logf.row(
                    step=step,
                    loss=f"{loss_v:.6g}",
                    flow=f"{parts['flow']:.6g}",
                    bins=f"{parts['bins']:.6g}",
                    gripper=f"{parts['gripper']:.6g}",
                    lr=f"{lr:.6g}",
                    grad_norm=f"{gn:.4g}",
                    samples_per_s=f"{sps:.1f}",
                    robot_epochs=f"{sampler.epoch_of('robot', step):.3f}",
                    human_epochs=f"{sampler.epoch_of('human', step):.3f}",
                    wall_s=f"{now - t_start:.2f}",
                )
                if bar is not None:
                    bar.set_postfix_str(f"loss {loss_v:.4f} lr {lr:.2e} {sps:.0f} samples/s")
                elif progress and dd.main and step % (cfg.log_every * 10) == 0:
                    print(
                        f"train: step {step}/{cfg.steps} loss {loss_v:.4f} lr {lr:.2e} {sps:.0f} samples/s",
                        file=sys.stderr,
                        flush=True,
                    )
            if bar is not None:
                bar.update(1)
            if step % cfg.save_every == 0 or step == end:
                _save(run_dir, step, cfg, model, ema, opt, norm, data.tasks, precision, dd, starts)
    finally:
        logf.close()
        if bar is not None:
            bar.close()
    if dd.main and (run_dir / "train_log.csv").exists():
        plot_loss(
            run_dir / "train_log.csv",
            run_dir / "loss.png",
            f"{cfg.name} ({precision}, ratio "
            f"{cfg.ratio[0]}:{cfg.ratio[1]}, batch {cfg.batch_size}, {dd.world} process(es))",
        )
    cpu_all, _ = global_mean(time.process_time(), {}, dd)  # the processes' mean
    summary = {
        "config": cfg.name,
        "step": step,
        "loss": loss_v,
        **parts,
        "precision": precision,
        "processes": dd.world,
        "device": str(dev),
        "batch_robot_human": [nr, nh],
        "robot_frames": len(data.pools["robot"]),
        "human_frames": len(data.pools["human"]),
        "episodes_chosen": data.episodes_chosen(),
        "idle_frames_dropped": data.idle_dropped,
        "perturbed_frames_dropped": data.perturbed_dropped,
        "wall_s": time.monotonic() - t_start,
        # CPU seconds of all the processes together (of this run: a resumed run's own part)
        "cpu_s": cpu_all * dd.world,
        "run_dir": str(run_dir),
        "checkpoint": str(checkpoint.latest(run_dir)),
    }
    if dd.main:
        (run_dir / "summary.json").write_text(json.dumps(summary, indent=1))
    return summary


def _duration(seconds: float) -> str:
    return f"{seconds / 3600:.1f} h" if seconds >= 3600 else f"{max(1, round(seconds / 60))} min"


def _time_one_step(model, data, norm, sampler, cfg, precision, dev) -> float:
    """Wall seconds of one forward + backward on the first batch, on a copy of the model (the run's
    weights, optimizer and random streams are untouched): the basis of the expected wall time."""
    import copy

    m = copy.deepcopy(model)
    r_idx, h_idx = sampler.batch(0)
    b = to_tensors(data.batch([("robot", np.asarray(r_idx)), ("human", np.asarray(h_idx))]), norm, dev)
    noise, t = flow_noise(cfg, 0, cfg.batch_size)
    t0 = time.perf_counter()
    with torch.autocast(dev.type, dtype=torch.bfloat16, enabled=precision == "bf16"):
        loss, _ = m(b["images"], b["tokens"], b["cont"], b["bins_cls"], b["grip"], b["mask"], noise.to(dev), t.to(dev))
    loss.backward()
    return (time.perf_counter() - t0) * 1.15  # + the optimizer, EMA and batch assembly (~15 % here)


def _save(run_dir, step, cfg, model, ema, opt, norm, tasks, precision, dd: Dist, training_starts=None) -> None:
    if dd.main:
        checkpoint.save(
            run_dir, step, cfg, model, ema, opt, norm, tasks, precision, cfg.keep_checkpoints, training_starts
        )
    if dd.world > 1:
        import torch.distributed as dist

        dist.barrier()
