"""``egohumanoid bench train --json``: what one training step of the local VLA costs on this machine,
per part, for the training step as ``egohumanoid train`` runs it (``fast_step``: learn/kernels.py in the
model, fused AdamW, foreach clipping and EMA) and for the reference code it replaced
(``fast_step=false``), measured in the same run.

The two paths train their own copy of the same initial model on the same batches, flow noise and
times (the config's ``seed``), one step each in turn (the first of the pair alternating), so a load
change on a shared machine hits both alike; their losses are reported step by step (they agree to
float rounding). Each step is timed in CPU seconds of this process (``time.process_time``): data
(sampler, ``TrainingData.batch``, tensors, noise), forward (the loss), backward, optimizer (clipping,
AdamW, EMA). With one torch thread (the config's ``threads``) CPU seconds are core seconds:
``samples_per_s_per_core`` = batch / CPU seconds per step. Medians over ``--steps`` steps after
``--warmup``.

Roofline: the step's FLOPs are counted by ``torch.utils.flop_counter.FlopCounterMode`` (matrix
products and convolutions, forward and backward; its count of a grouped convolution's backward
ignores the groups, so that op is counted here with the groups), and the achieved FLOP/s (FLOPs /
CPU seconds of forward + backward, and of the whole step) are set against two ceilings: the core's
nominal fp32 peak, FMA lanes x units x 2 x the frequency the CPU reports (the assumption is printed
with it), and the best FLOP/s a 3 x 3 convolution of the model's kind reaches on this core in the
same run (hot cache, oneDNN), which is what the step's kernels can reach at most. ``--compile``
adds a third path: the reference code with its loss under ``torch.compile`` (inductor fusing the
plain modules' ops instead of the hand-written kernels), with its compile time.
Without ``--dataset`` a small toy robot + human dataset is written to a temporary folder
(learn/toy.py), as the smoke run uses.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import os
import re
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

PARTS = ("data", "forward", "backward", "optimizer", "total")


def add_arguments(p) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--config", default="cotrain", help="training config (default cotrain: batch 32, 96 px)")
    p.add_argument("--dataset", action="append", default=[], metavar="DIR", help="LeRobot v2.1 dataset (repeatable)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides", help="config override")
    p.add_argument("--steps", type=int, default=20, help="timed steps per path (default 20)")
    p.add_argument("--warmup", type=int, default=3, help="untimed steps per path first (default 3)")
    p.add_argument("--no-profile", action="store_true", help="skip the per-op profile of one step per path")
    p.add_argument("--compile", action="store_true", help="also time the reference model under torch.compile (minutes)")


# -- the CPU's fp32 peak -------------------------------------------------------------------------


def _cpuinfo() -> dict:
    info: dict = {}
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return info
    for line in text.splitlines():
        if ":" not in line:
            if info:
                break  # the first processor's block is enough
            continue
        k, v = (s.strip() for s in line.split(":", 1))
        info.setdefault(k, v)
    return info


def _max_mhz() -> float | None:
    """lscpu's 'CPU max MHz' where the CPU reports one (VMs often do not)."""
    p = Path("/sys/devices/system/cpu/cpu0/cpufreq/cpuinfo_max_freq")
    try:
        return int(p.read_text()) / 1000.0
    except (OSError, ValueError):
        return None


def fp32_peak() -> dict:
    """The nominal fp32 FLOP/s of one core: lanes x FMA units x 2 x GHz, from the flags and frequency."""
    info = _cpuinfo()
    flags = set(info.get("flags", "").split())
    vendor, family = info.get("vendor_id", ""), int(info.get("cpu family", "0") or 0)
    if "avx512f" in flags and vendor == "AuthenticAMD" and family == 25:
        per_cycle, why = 32, "AVX-512 on Zen 4 (family 25): 512-bit FMAs on two 256-bit pipes = 32 fp32 FLOP/cycle"
    elif "avx512f" in flags:
        per_cycle, why = (
            64,
            (
                "AVX-512: 2 FMA units x 16 fp32 lanes x 2 FLOP = 64 FLOP/cycle (Zen 5 (family 26) has two 512-bit "
                "FMA pipes; Intel cores with one 512-bit FMA port reach half)"
            ),
        )
    elif "avx2" in flags and "fma" in flags:
        per_cycle, why = 32, "AVX2 + FMA: 2 FMA units x 8 fp32 lanes x 2 FLOP = 32 FLOP/cycle"
    elif "avx" in flags:
        per_cycle, why = 16, "AVX without FMA: one 8-lane add and one 8-lane multiply per cycle = 16 FLOP/cycle"
    else:
        per_cycle, why = 8, "SSE: 4-lane add + 4-lane multiply per cycle = 8 FLOP/cycle"
    mhz_max = _max_mhz()
    mhz = mhz_max or float(info.get("cpu MHz", "0") or 0)
    source = "cpufreq max" if mhz_max else "/proc/cpuinfo 'cpu MHz' (in a VM: the nominal/TSC clock; boost unknown)"
    return {
        "model": info.get("model name", ""),
        "vendor": vendor,
        "family": family,
        "model_number": int(info.get("model", "0") or 0),
        "flop_per_cycle": per_cycle,
        "ghz": mhz / 1000.0,
        "ghz_source": source,
        "gflops": per_cycle * mhz / 1000.0,
        "assumption": why,
    }


def conv_ceiling(repeats: int = 15) -> dict:
    """The fp32 FLOP/s of a 3 x 3 convolution of the model's kind (batch 32, channels-last, oneDNN)
    on one core of this machine now, the best of ``repeats`` (``gflops``: the ceiling the step's
    kernels can reach) and their median (what such a kernel typically got on this shared machine
    meanwhile); MKL's sgemm beside them for reference."""
    import torch
    import torch.nn.functional as F

    best, median = {}, {}
    for c, s in ((64, 12), (128, 6)):
        x = torch.randn(32, c, s, s).contiguous(memory_format=torch.channels_last)
        w = torch.randn(c, c, 3, 3)
        flops = 2 * 32 * s * s * c * c * 9
        for _ in range(3):
            F.conv2d(x, w, padding=1)
        ts = [_timed(lambda: F.conv2d(x, w, padding=1)) for _ in range(repeats)]  # noqa: B023
        best[f"conv3x3_{c}ch_{s}px"] = flops / min(ts) / 1e9
        median[f"conv3x3_{c}ch_{s}px"] = flops / float(np.median(ts)) / 1e9
    a = torch.randn(1024, 1024)
    t = min(_timed(lambda: a @ a) for _ in range(5))
    best["mkl_sgemm_1024"] = 2 * 1024**3 / t / 1e9
    return {
        "gflops": max(best[k] for k in median),
        "gflops_median": max(median.values()),
        "kernels_gflops_best": best,
        "kernels_gflops_median": median,
    }


def _timed(fn) -> float:
    c0 = time.process_time()
    fn()
    return time.process_time() - c0


# -- FLOP count ----------------------------------------------------------------------------------


def _conv_backward_flops(
    grad_out_shape, x_shape, w_shape, bias, stride, padding, dilation, transposed, output_padding, groups,
    output_mask, out_shape=None, **kwargs,
) -> int:  # fmt: skip
    """Each requested gradient (input, weight) of a convolution costs its forward's FLOPs. torch's
    own formula ignores ``groups``: for the flow head's depthwise convolution it counts 128x too many."""
    from torch.utils.flop_counter import conv_flop_count

    n = conv_flop_count(list(x_shape), list(w_shape), list(grad_out_shape), transposed=bool(transposed))
    return n * int(bool(output_mask[0])) + n * int(bool(output_mask[1]))


def count_flops(arm: _Arm, batch: dict, noise, t) -> dict:
    """FLOPs of one forward + backward of ``arm``'s model on ``batch`` (nothing updated)."""
    import torch
    from torch.utils.flop_counter import FlopCounterMode

    fc = FlopCounterMode(display=False, custom_mapping={torch.ops.aten.convolution_backward: _conv_backward_flops})
    with fc:
        loss, _ = arm.model.loss(*_args(batch, noise, t))
        loss.backward()
    arm.model.zero_grad(set_to_none=True)
    per_op = {str(k).replace("aten.", ""): int(v) for k, v in fc.get_flop_counts()["Global"].items()}
    return {"total": int(fc.get_total_flops()), "per_op": per_op}


# -- the two paths -------------------------------------------------------------------------------


@dataclasses.dataclass
class _Arm:
    name: str
    cfg: object
    model: object
    opt: object
    ema: object
    loss_fn: object
    times: dict = dataclasses.field(default_factory=lambda: {p: [] for p in PARTS})
    losses: list = dataclasses.field(default_factory=list)


def _args(b: dict, noise, t) -> tuple:
    return b["images"], b["tokens"], b["cont"], b["bins_cls"], b["grip"], b["mask"], noise, t


def _make_arm(name: str, cfg, init_state: dict, base_model, loss_fn=None) -> _Arm:
    from egohumanoid.learn.optim import Ema, make_optimizer

    model = copy.deepcopy(base_model)
    model.load_state_dict(init_state)
    model.set_fast(cfg.fast_step)
    model.train()
    opt = make_optimizer(cfg, model)
    ema = Ema(cfg, model) if cfg.ema_decay > 0 else None
    return _Arm(name, cfg, model, opt, ema, loss_fn or model.loss)


def _batch(shared: dict, cfg, step: int):
    import torch

    from egohumanoid.learn.train import flow_noise, to_tensors

    r_idx, h_idx = shared["sampler"].batch(step)
    b = to_tensors(shared["data"].batch([("robot", r_idx), ("human", h_idx)]), shared["norm"], torch.device("cpu"))
    noise, t = flow_noise(cfg, step, cfg.batch_size)
    return b, noise, t


def _step(arm: _Arm, shared: dict, step: int, record: bool) -> None:
    """One training step of ``arm`` as learn/train.py's loop runs it, timed per part."""
    from egohumanoid.learn.optim import clip_gradients, lr_at

    cfg = arm.cfg
    c0 = time.process_time()
    b, noise, t = _batch(shared, cfg, step)
    c1 = time.process_time()
    for g in arm.opt.param_groups:
        g["lr"] = lr_at(cfg, step)
    loss, _ = arm.loss_fn(*_args(b, noise, t))
    c2 = time.process_time()
    arm.opt.zero_grad(set_to_none=True)
    loss.backward()
    c3 = time.process_time()
    clip_gradients(cfg, arm.model)
    arm.opt.step()
    if arm.ema is not None:
        arm.ema.update(step)
    c4 = time.process_time()
    arm.losses.append(float(loss.detach()))
    if record:
        for p, v in zip(PARTS, (c1 - c0, c2 - c1, c3 - c2, c4 - c3, c4 - c0)):
            arm.times[p].append(v)


CONV_OPS = ("aten::mkldnn_convolution", "aten::convolution_backward")


def _profile(arm: _Arm, shared: dict, step: int, top: int = 10) -> dict:
    """One step of ``arm`` under torch.profiler: the ops with the most self CPU time, and the
    convolutions' share (oneDNN's forward and backward kernels)."""
    from torch.profiler import ProfilerActivity, profile

    with profile(activities=[ProfilerActivity.CPU]) as prof:
        _step(arm, shared, step, record=False)
    arm.losses.pop()  # an extra step under the profiler: not in the loss curve
    events = prof.key_averages()
    total = sum(e.self_cpu_time_total for e in events)
    conv = sum(e.self_cpu_time_total for e in events if e.key in CONV_OPS)
    rows = sorted(events, key=lambda e: e.self_cpu_time_total, reverse=True)[:top]
    return {
        "top_ops": [
            {
                "op": e.key,
                "self_cpu_ms": e.self_cpu_time_total / 1e3,
                "share": e.self_cpu_time_total / total,
                "calls": e.count,
            }
            for e in rows
        ],
        "total_self_cpu_ms": total / 1e3,
        "convolution_self_cpu_ms": conv / 1e3,
        "convolution_share": conv / total,
    }


def _summary(arm: _Arm, batch_size: int) -> dict:
    med = {p: float(np.median(arm.times[p])) for p in PARTS}
    tot = np.asarray(arm.times["total"])
    return {
        "cpu_s_per_step": med["total"],
        "cpu_s_per_step_p10_p90": [float(np.percentile(tot, 10)), float(np.percentile(tot, 90))],
        "cpu_s_per_step_min": float(tot.min()),
        "samples_per_s_per_core": batch_size / med["total"],
        "breakdown_cpu_s": {p: med[p] for p in PARTS[:-1]},
        "steps_timed": len(tot),
    }


def _cpu_self_children() -> float:
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def measure(cfg, steps: int, warmup: int, profile: bool = True, compile_arm: bool = False) -> dict:
    """Both paths (and the compiled one) on ``cfg`` (fp32), interleaved; the report as a dict."""
    import torch

    from egohumanoid.learn import kernels
    from egohumanoid.learn.data import TrainingData
    from egohumanoid.learn.idle import IdleFilter
    from egohumanoid.learn.model import VLA
    from egohumanoid.learn.norm import QuantileNorm
    from egohumanoid.learn.sampler import RatioSampler

    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    idle = IdleFilter(cfg.idle_eps, cfg.idle_keep_frames) if cfg.idle_filter else None
    m = cfg.model
    data = TrainingData(
        list(cfg.datasets), m.image_size, m.chunk_length, m.text_buckets, m.text_max_tokens, cfg.cache_dir or None, idle
    )
    shared = {
        "data": data,
        "sampler": RatioSampler(
            len(data.pools["robot"]), len(data.pools["human"]), cfg.batch_size, cfg.ratio, cfg.seed
        ),
        "norm": QuantileNorm.from_actions(data.all_actions()),
    }
    torch.manual_seed(cfg.seed)
    base = VLA(m)
    init = copy.deepcopy(base.state_dict())
    ref_cfg = dataclasses.replace(cfg, fast_step=False, precision="fp32")
    fast_cfg = dataclasses.replace(cfg, fast_step=True, precision="fp32")
    arms = [_make_arm("reference", ref_cfg, init, base), _make_arm("fast", fast_cfg, init, base)]
    compile_info = None
    if compile_arm:
        comp = _make_arm("compiled", ref_cfg, init, base)
        c0, w0 = _cpu_self_children(), time.monotonic()
        comp.loss_fn = torch.compile(comp.model.loss)
        _step(comp, shared, 0, record=False)  # compiles
        compile_info = {"first_step_cpu_s": _cpu_self_children() - c0, "first_step_wall_s": time.monotonic() - w0}
        arms.append(comp)
    ceiling_before = conv_ceiling()
    load_before = os.getloadavg()
    for k in range(warmup + steps):
        order = arms if k % 2 == 0 else arms[::-1]
        for arm in order:
            if arm.name == "compiled" and k == 0:
                continue  # its step 0 compiled it (and is in its loss list already)
            _step(arm, shared, k, record=k >= warmup)
    load_after = os.getloadavg()
    ref, fast = arms[0], arms[1]
    b, noise, t = _batch(shared, fast_cfg, warmup + steps)
    flops = {a.name: count_flops(a, b, noise, t) for a in (ref, fast)}
    peak, ceiling = fp32_peak(), conv_ceiling()
    ceiling["before_steps"] = {k: ceiling_before[k] for k in ("gflops", "gflops_median")}
    res = {a.name: _summary(a, cfg.batch_size) for a in arms}
    for a in arms:
        r, fl = res[a.name], flops["reference" if a.name == "compiled" else a.name]
        fb = r["breakdown_cpu_s"]["forward"] + r["breakdown_cpu_s"]["backward"]
        r["flops_per_step_by_op"] = fl["per_op"]
        r["gflops_achieved_step"] = fl["total"] / r["cpu_s_per_step"] / 1e9
        r["gflops_achieved_forward_backward"] = fl["total"] / fb / 1e9
        r["fraction_of_nominal_peak_step"] = r["gflops_achieved_step"] / peak["gflops"] if peak["gflops"] else None
        r["fraction_of_conv_ceiling_step"] = r["gflops_achieved_step"] / ceiling["gflops"]
        r["fraction_of_conv_median_step"] = r["gflops_achieved_step"] / ceiling["gflops_median"]
        if profile:
            pr = r["profile"] = _profile(a, shared, warmup + steps)
            conv_flops = fl["per_op"].get("convolution", 0) + fl["per_op"].get("convolution_backward", 0)
            pr["convolution_gflops_in_step"] = conv_flops / max(pr["convolution_self_cpu_ms"], 1e-9) / 1e6
    lr, lf = np.asarray(ref.losses), np.asarray(fast.losses)
    rel = np.abs(lf - lr) / np.maximum(np.abs(lr), 1e-12)
    paired = np.asarray(ref.times["total"]) / np.asarray(fast.times["total"])
    report = {
        "benchmark": "train",
        "config": cfg.name,
        "batch_size": cfg.batch_size,
        "image_size": m.image_size,
        "precision": "fp32",
        "torch_threads": torch.get_num_threads(),
        "torch": torch.__version__,
        "native_group_norm": kernels.native_available(),
        "parameters": int(sum(p.numel() for p in base.parameters())),
        "samples": {"robot": len(data.pools["robot"]), "human": len(data.pools["human"])},
        "cpu_count": os.cpu_count(),
        "load_average_before": load_before,
        "load_average_after": load_after,
        "paths": res,
        "speedup_cpu_s_per_step": res["reference"]["cpu_s_per_step"] / res["fast"]["cpu_s_per_step"],
        "speedup_paired_median": float(np.median(paired)),
        "losses": {a.name: list(a.losses) for a in arms},
        "loss_max_relative_difference": float(rel.max()),  # fast against reference, step by step
        "flops_per_step": flops["fast"]["total"],
        "flops_counted_equal": flops["fast"]["total"] == flops["reference"]["total"],
        "peak_fp32": peak,
        "conv_ceiling": ceiling,
        "compile": compile_info,
        "cpu_time": "time.process_time of this process (user + system), one torch thread: core seconds",
    }
    return report


def _toy_datasets(root: Path) -> list[str]:
    from egohumanoid.learn.toy import BEHAVIOURS, write_toy_dataset

    tasks = list(BEHAVIOURS)
    return [
        str(write_toy_dataset(root / "robot", "robot", tasks, 1, 60, seed=0)),
        str(write_toy_dataset(root / "human", "human", tasks, 1, 60, seed=1)),
    ]


def _print(r: dict) -> None:
    for name, p in r["paths"].items():
        bd = ", ".join(f"{k} {v * 1e3:.1f}" for k, v in p["breakdown_cpu_s"].items())
        conv = f", convolutions {100 * p['profile']['convolution_share']:.0f} % of it" if "profile" in p else ""
        print(
            f"{name}: {p['cpu_s_per_step']:.3f} CPU-s/step ({bd} ms), {p['samples_per_s_per_core']:.0f} samples/s "
            f"per core, {p['gflops_achieved_step']:.0f} GFLOP/s{conv}"
        )
    pk, ce = r["peak_fp32"], r["conv_ceiling"]
    print(
        f"speedup {r['speedup_cpu_s_per_step']:.2f}x (paired {r['speedup_paired_median']:.2f}x); "
        f"{r['flops_per_step'] / 1e9:.1f} GFLOP/step; nominal peak {pk['gflops']:.0f} GFLOP/s "
        f"({pk['flop_per_cycle']} FLOP/cycle x {pk['ghz']:.2f} GHz), conv ceiling {ce['gflops']:.0f} GFLOP/s "
        f"(median {ce['gflops_median']:.0f}); "
        f"losses agree to {r['loss_max_relative_difference']:.1e} (relative); load {r['load_average_before'][0]:.1f}"
    )


def main(args) -> int:
    from egohumanoid.learn.train_cli import build_config

    if args.steps < 1 or args.warmup < 0:
        print("bench train: --steps must be >= 1 and --warmup >= 0", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        datasets = args.dataset or _toy_datasets(Path(tmp))
        overrides = list(args.overrides)
        if not any(re.match(r"\s*cache_dir\s*=", o) for o in overrides) and not args.dataset:
            overrides.append(f"cache_dir={Path(tmp) / 'cache'}")
        cfg = build_config(args.config, overrides, datasets)
        report = measure(cfg, args.steps, args.warmup, profile=not args.no_profile, compile_arm=args.compile)
    if args.json:
        print(json.dumps(report))
    else:
        _print(report)
    return 0
