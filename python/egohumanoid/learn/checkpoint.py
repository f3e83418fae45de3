"""Checkpoints in safetensors, with the config and norm stats beside them.

One checkpoint is a folder ``<run>/checkpoints/step_NNNNNN/``::

    model.safetensors        weights for inference (the EMA when training kept one)
    train_state.safetensors  raw weights, EMA and AdamW moments (exact resume)
    config.json              the training config, model config included
    norm_stats.json          quantile stats of the continuous dims (learn.norm)
    meta.json                step, tasks seen in training, the default prompt, precision

It is written to a temporary sibling and renamed, so a crash leaves the previous one intact.
``vla:PATH`` accepts a checkpoint folder or a run folder (its newest checkpoint).
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import torch
from safetensors.torch import load_file, save_file

from egohumanoid.learn.configs import TrainConfig, from_dict, to_dict
from egohumanoid.learn.model import VLA
from egohumanoid.learn.norm import QuantileNorm

FORMAT = "egohumanoid-vla-1"


class CheckpointError(ValueError):
    """A checkpoint cannot be found or read; the message says what to do."""


def _plain(sd: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    return {k: v.detach().to("cpu").contiguous().clone() for k, v in sd.items()}


def save(
    run_dir: Path,
    step: int,
    cfg: TrainConfig,
    model: VLA,
    ema: dict | None,
    opt: torch.optim.Optimizer,
    norm: QuantileNorm,
    tasks: list[str],
    precision: str,
    keep: int = 2,
    training_starts: list | None = None,
) -> Path:
    """Write checkpoint ``step`` (EMA weights for inference, raw weights + EMA + AdamW moments for
    resuming); ``training_starts``: the (task, style, trial seed) of every training episode, kept in
    meta.json so an evaluation can refuse those starts wherever the checkpoint goes (eval/seeds.py)."""
    ck = Path(run_dir) / "checkpoints"
    ck.mkdir(parents=True, exist_ok=True)
    final = ck / f"step_{step:06d}"
    tmp = ck / f".step_{step:06d}.tmp{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    raw = _plain(model.state_dict())
    save_file(_plain(ema) if ema else raw, str(tmp / "model.safetensors"), metadata={"format": FORMAT})
    state = {f"param.{k}": v for k, v in raw.items()}
    if ema:
        state.update({f"ema.{k}": v for k, v in _plain(ema).items()})
    osd = opt.state_dict()
    for i, st in osd["state"].items():
        for k, v in st.items():
            state[f"opt.{i}.{k}"] = torch.as_tensor(v).detach().cpu().contiguous().clone()
    save_file(state, str(tmp / "train_state.safetensors"), metadata={"format": FORMAT})
    (tmp / "config.json").write_text(json.dumps(to_dict(cfg), indent=1))
    (tmp / "norm_stats.json").write_text(json.dumps({"norm_stats": {"actions": norm.to_dict()}}, indent=1))
    groups = [{k: v for k, v in g.items() if k != "params"} for g in osd["param_groups"]]
    (tmp / "meta.json").write_text(
        json.dumps(
            {
                "format": FORMAT,
                "step": step,
                "tasks": tasks,
                "default_prompt": tasks[0] if tasks else "",
                "precision": precision,
                "param_groups": groups,
                "training_starts": training_starts,
            },
            indent=1,
        )
    )
    if final.exists():
        shutil.rmtree(final)
    tmp.rename(final)
    for old in sorted(ck.glob("step_*"))[:-keep] if keep > 0 else []:
        shutil.rmtree(old)
    return final


def latest(path: str | Path) -> Path | None:
    """The checkpoint folder ``path`` names, or the newest one of the run folder ``path``."""
    p = Path(path).expanduser()
    if (p / "model.safetensors").exists():
        return p
    cks = sorted((p / "checkpoints").glob("step_*")) if (p / "checkpoints").is_dir() else []
    return cks[-1] if cks else None


def _read(path: str | Path) -> tuple[Path, TrainConfig, dict]:
    ck = latest(path)
    if ck is None:
        raise CheckpointError(
            f"{path}: no checkpoint (a folder with model.safetensors, or a training run folder "
            "with checkpoints/step_*); train one with `egohumanoid train`"
        )
    meta = json.loads((ck / "meta.json").read_text())
    if meta.get("format") != FORMAT:
        raise CheckpointError(f"{ck}: format {meta.get('format')}, this code reads {FORMAT}")
    return ck, from_dict(json.loads((ck / "config.json").read_text())), meta


def load_for_inference(path: str | Path) -> tuple[VLA, QuantileNorm, TrainConfig, dict]:
    ck, cfg, meta = _read(path)
    model = VLA(cfg.model)
    model.load_state_dict(load_file(str(ck / "model.safetensors")))
    model.eval()
    norm = QuantileNorm.from_dict(json.loads((ck / "norm_stats.json").read_text())["norm_stats"]["actions"])
    meta["path"] = str(ck)
    return model, norm, cfg, meta


def load_for_resume(path: Path, model: VLA, opt: torch.optim.Optimizer) -> tuple[int, dict | None]:
    """Restore raw weights and AdamW state into ``model`` / ``opt``; returns (step, ema or None)."""
    ck, _, meta = _read(path)
    st = load_file(str(ck / "train_state.safetensors"))
    model.load_state_dict({k[6:]: v for k, v in st.items() if k.startswith("param.")})
    ema = {k[4:]: v for k, v in st.items() if k.startswith("ema.")} or None
    state: dict[int, dict] = {}
    for k, v in st.items():
        if k.startswith("opt."):
            _, i, name = k.split(".", 2)
            state.setdefault(int(i), {})[name] = v
    groups = opt.state_dict()["param_groups"]
    for g, saved in zip(groups, meta["param_groups"]):
        g.update(saved)
    opt.load_state_dict({"state": state, "param_groups": groups})
    return int(meta["step"]), ema
