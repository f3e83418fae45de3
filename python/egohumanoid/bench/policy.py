"""``egohumanoid bench policy --json``: the local VLA's inference time per chunk, per part.

Times ``VlaPolicy.infer`` on 224x224 head-camera frames (what the sim publishes): preprocess
(resize to the model's input), vision + text (encoder, FiLM, fusion), flow (10 Euler steps of the
velocity network), discrete heads, postprocess (unnormalise, assemble the 50 x 18 chunk). Each
thread count is measured in its own process (torch fixes its thread pool at first use). Target:
<= 50 ms per chunk on 2 CPU cores. Baseline in the same run: the same network fed at the stored
224 px (no downsampling). The machine's load average is reported beside the figures: on a shared
machine they move with it, so the process's CPU time per chunk is reported too: on a machine
with a core to spare (a robot's computer running the policy) the wall time approaches it. Without ``--checkpoint`` an untrained model of the default config is
timed (the time does not depend on the weights).
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from egohumanoid import spec
from egohumanoid.learn.norm import QuantileNorm
from egohumanoid.policy.base import Observation
from egohumanoid.policy.vla import VlaPolicy
from egohumanoid.policy_input import IMAGE_SIZE_PX

TARGET_MS = 50.0
PARTS = ("preprocess", "vision_text", "flow", "discrete", "postprocess", "total")
#: + "cpu": the process's CPU time per chunk (all threads) [ms]: what the chunk costs, whatever the load
FIGURES = PARTS + ("cpu",)


def add_arguments(p) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--checkpoint", default=None, help="a vla checkpoint or training run (default: untrained default)")
    p.add_argument("--threads", default="1,2", help="torch thread counts to measure, comma-separated")
    p.add_argument("--iterations", type=int, default=40, help="timed chunks per setting (after 5 warm-up)")


def untrained_checkpoint(out: Path, image_size: int | None = None) -> Path:
    import torch

    from egohumanoid.learn import checkpoint
    from egohumanoid.learn.configs import get_config
    from egohumanoid.learn.model import VLA

    cfg = get_config("cotrain")
    if image_size:
        cfg = dataclasses.replace(cfg, model=dataclasses.replace(cfg.model, image_size=image_size))
    model = VLA(cfg.model)
    a = spec.empty_actions(100)
    a[:, :12] = np.random.default_rng(0).normal(0, 0.003, (100, 12))
    opt = torch.optim.AdamW(model.parameters())
    norm = QuantileNorm.from_actions(a)
    return checkpoint.save(out, 0, cfg, model, None, opt, norm, ["walk forward"], "fp32", training_starts=[])


def _measure(ckpt: str, threads: int, iterations: int) -> dict:
    """In this process: time infer() per part."""
    pol = VlaPolicy(ckpt, threads=threads)
    rng = np.random.default_rng(0)
    img = rng.integers(0, 255, (224, 224, 3), dtype=np.uint8)
    rows = []
    for k in range(5 + iterations):
        c0 = time.process_time()
        pol.infer(Observation(timestamp_us=1 + k, seq=k, image=img, instruction="walk forward"))
        if k >= 5:
            rows.append({**pol.last_timing_ms, "cpu": (time.process_time() - c0) * 1e3})
    out = {}
    for p in FIGURES:
        v = np.array([r[p] for r in rows])
        out[p] = {"mean": float(v.mean()), "p50": float(np.percentile(v, 50)), "p99": float(np.percentile(v, 99))}
    out["image_size"] = pol.cfg.model.image_size
    out["parameters"] = int(sum(x.numel() for x in pol.model.parameters()))
    return out


def _child(ckpt: str, threads: int, iterations: int) -> dict:
    r = subprocess.run(
        [
            sys.executable,
            "-c",
            "import json, sys; from egohumanoid.bench.policy import _measure; "
            f"print(json.dumps(_measure({ckpt!r}, {threads}, {iterations})))",
        ],
        capture_output=True,
        text=True,
        env={**os.environ, "OMP_NUM_THREADS": str(threads)},
    )
    if r.returncode != 0:
        raise RuntimeError(f"bench child failed: {r.stderr[-2000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main(args) -> int:
    threads = [int(t) for t in str(args.threads).split(",") if t.strip()]
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        ckpt = args.checkpoint or str(untrained_checkpoint(Path(tmp) / "default"))
        base = str(untrained_checkpoint(Path(tmp) / "full_res", image_size=IMAGE_SIZE_PX))
        res = {f"threads_{n}": _child(ckpt, n, args.iterations) for n in threads}
        baseline = {f"threads_{n}": _child(base, n, max(5, args.iterations // 4)) for n in threads}
    best = min(r["total"]["p50"] for r in res.values())
    best_cpu = min(r["cpu"]["p50"] for r in res.values())
    report = {
        "benchmark": "policy",
        "checkpoint": args.checkpoint or "untrained default config",
        "cpu_count": os.cpu_count(),
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
        "per_chunk_ms": res,
        "baseline_224px_ms": {k: v["total"] for k, v in baseline.items()},
        "target_ms": TARGET_MS,
        "best_p50_ms": best,
        "meets_target_p50": best <= TARGET_MS,
        "best_cpu_p50_ms": best_cpu,
        "cpu_meets_target_p50": best_cpu <= TARGET_MS,
        "speedup_vs_224px": {k: baseline[k]["total"]["p50"] / res[k]["total"]["p50"] for k in res},
    }
    if args.json:
        print(json.dumps(report))
    else:
        for k, r in res.items():
            print(
                f"{k}: total p50 {r['total']['p50']:.1f} ms p99 {r['total']['p99']:.1f} ms  ("
                + ", ".join(f"{p} {r[p]['p50']:.1f}" for p in PARTS[:-1])
                + f"; CPU {r['cpu']['p50']:.1f}); 224 px baseline {baseline[k]['total']['p50']:.1f} ms"
            )
        print(
            f"target <= {TARGET_MS:.0f} ms: {'met' if report['meets_target_p50'] else 'NOT met'} in wall time, "
            f"{'met' if report['cpu_meets_target_p50'] else 'NOT met'} in CPU time per chunk "
            f"(load average {load_before[0]:.1f} on {os.cpu_count()} cores)"
        )
    return 0
