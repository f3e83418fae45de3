"""Distributed training under torchrun: which process this is, the process group (gloo on CPU, NCCL
on GPUs), and the mean of the logged losses over the processes."""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch


@dataclass
class Dist:
    rank: int = 0
    world: int = 1
    local_rank: int = 0

    @property
    def main(self) -> bool:
        return self.rank == 0


def init_distributed() -> tuple[Dist, torch.device]:
    """torchrun sets WORLD_SIZE/RANK/LOCAL_RANK: gloo on CPU, NCCL on GPUs."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        dev = torch.device("cuda" if torch.cuda.is_available() else "cpu")
        return Dist(), dev
    import torch.distributed as dist

    local = int(os.environ.get("LOCAL_RANK", "0"))
    if torch.cuda.is_available():
        torch.cuda.set_device(local)
        dev, backend = torch.device("cuda", local), "nccl"
    else:
        dev, backend = torch.device("cpu"), "gloo"
    dist.init_process_group(backend)
    return Dist(dist.get_rank(), dist.get_world_size(), local), dev


def global_mean(loss: float, parts: dict, dd: Dist) -> tuple[float, dict]:
    """The loss and its parts averaged over the processes (as they are with one)."""
    if dd.world == 1:
        return loss, parts
    import torch.distributed as dist

    keys = sorted(parts)
    v = torch.tensor([loss] + [parts[k] for k in keys], dtype=torch.float64)
    dist.all_reduce(v)
    v /= dd.world
    return float(v[0]), {k: float(x) for k, x in zip(keys, v[1:])}
