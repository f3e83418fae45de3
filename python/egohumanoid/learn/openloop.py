"""Open loop: does a trained VLA reproduce its training episodes' actions on their own frames?

``python -m egohumanoid.learn.openloop CHECKPOINT DATASET [--json]`` runs the checkpoint on every
frame of a LeRobot v2.1 dataset (frames from the training cache, the task's instruction as the
prompt) and scores, per episode, **what the controller would execute**: the chunks of consecutive
frames go through the C++ chunk blender (native/actions.py ``Blender``, config/controller.yaml's
``chunk`` section) as a lock-step run submits them, one per frame, and the action it hands out at
each step is compared with the demonstration's action at that step. So the bins and grippers scored
are a chunk's step 5 (the blender switches discrete dims at the overlap's midpoint) and the
continuous dims the blend of steps 1-9 of the last nine chunks, not any chunk's step 0. Scores: the
locomotion bins (all three dims right) and grippers as exact-match rates, the continuous dims as a
mean absolute error in their own units (the flow is sampled with the frame's seeded noise, as
``vla:`` does), and the base path the executed bins would drive against the demonstration's: bins
integrated at the action space's nominal velocities (config/action_space.yaml), no lag, so it shows
where the two part, not where the robot goes. Frames the training left out (learn.idle) are scored
apart ("kept" vs "all"). ``step0`` keeps the older figure: each chunk's first action against the
frame's window.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from egohumanoid import spec
from egohumanoid.learn import text
from egohumanoid.learn.data import LeRobotSource
from egohumanoid.learn.idle import IdleFilter, sample_mask
from egohumanoid.learn.norm import CONTINUOUS_DIMS


def integrate_path(bins: np.ndarray) -> np.ndarray:
    """(N, 3) per-step bins -> (N + 1, 3) planar pose (x, y, yaw) from the origin, one 1/20 s step each."""
    v = spec.LocomotionVelocity().to_velocity(bins)
    dt = 1.0 / spec.RATE_HZ
    out = np.zeros((len(v) + 1, 3))
    for k, (vx, vy, w) in enumerate(v):
        x, y, th = out[k]
        out[k + 1] = (
            x + dt * (vx * np.cos(th) - vy * np.sin(th)),
            y + dt * (vx * np.sin(th) + vy * np.cos(th)),
            th + dt * w,
        )
    return out


def predict(
    checkpoint: str, src: LeRobotSource, batch: int = 32, seed: int = 0, frames: np.ndarray | None = None
) -> np.ndarray:
    """(N, chunk, 18) chunks of the checkpoint for every frame of ``src`` (in the model's units);
    ``frames``: only those frame indices (the other chunks stay zero)."""
    import torch

    from egohumanoid.learn.checkpoint import load_for_inference

    model, norm, cfg, _ = load_for_inference(checkpoint)
    m = cfg.model
    if src.image_size != m.image_size:
        raise ValueError(f"dataset opened at {src.image_size} px, the checkpoint's model reads {m.image_size} px")
    chunk_length, n = m.chunk_length, len(src)
    out = np.zeros((n, chunk_length, spec.ACTION_DIM), dtype=np.float32)
    toks = {t: torch.from_numpy(text.encode(task, m.text_buckets, m.text_max_tokens)) for t, task in src.tasks.items()}
    todo = np.arange(n) if frames is None else np.asarray(frames, dtype=np.int64)
    with torch.inference_mode():
        for s in range(0, len(todo), batch):
            idx = todo[s : s + batch]
            img = torch.from_numpy(np.ascontiguousarray(src.frames[idx]))
            tok = torch.stack([toks[int(src.task_index[i])] for i in idx])
            ctx = model.context(img, model.embed_text(tok))
            noise = torch.stack(
                [
                    torch.randn(
                        chunk_length,
                        len(CONTINUOUS_DIMS),
                        generator=torch.Generator().manual_seed(seed * 1_000_003 + int(i)),
                    )
                    for i in idx
                ]
            )
            cont = model.sample_continuous(ctx, noise)
            bins, grip = model.decode_discrete(*model.discrete_logits(ctx))
            chunk = np.zeros((len(idx), chunk_length, spec.ACTION_DIM), dtype=np.float32)
            chunk[:, :, list(CONTINUOUS_DIMS)] = norm.unnormalize(cont.numpy())
            chunk[:, :, spec.LOCOMOTION] = bins.numpy()
            chunk[:, :, spec.GRIPPER] = grip.numpy()
            out[idx] = chunk
    return out


def executed_actions(chunks: np.ndarray, blender_config=None, rejected: list | None = None) -> np.ndarray:
    """(n, 18) actions the controller executes at steps 0..n-1 of an episode when the policy's chunk
    ``chunks[t]`` (n, chunk, 18) arrives at step t (lock-step, no latency): the C++ blender, fed as the
    controller feeds it (the chunk, then the step's action). A chunk the blender rejects (a step beyond
    config/controller.yaml's chunk bounds, say) is dropped as the controller drops it: the plan before
    it goes on, and ``(t, reason)`` is appended to ``rejected``; a step no plan covers (the first chunks
    all rejected) is a hold: no motion, no bins, the grippers as they were."""
    from egohumanoid.native.actions import Blender, BlenderConfig
    from egohumanoid.paths import CONFIG_DIR

    cfg = blender_config or BlenderConfig.from_controller_yaml(CONFIG_DIR / "controller.yaml")
    period_us = int(round(cfg.step_period_s * 1e6))
    out = np.zeros((len(chunks), spec.ACTION_DIM), np.float32)
    grip = np.zeros(2, np.float32)
    with Blender(cfg) as b:
        for t, c in enumerate(chunks):
            now = t * period_us
            r = b.submit(c[: cfg.chunk_length], seq=t, t_obs_us=now, t_now_us=now)
            if not r.accepted and rejected is not None:
                rejected.append((t, r.reason))
            a = b.next_action(now)
            if a.available:
                out[t] = a.action
                grip = out[t, spec.GRIPPER]
            else:
                out[t, spec.GRIPPER] = grip
    return out


def _agreement(pw: np.ndarray, win: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per frame: bins all right, grippers all right, continuous MAE; (n, steps, 18) each."""
    bins_ok = np.all(pw[..., spec.LOCOMOTION] == win[..., spec.LOCOMOTION], axis=-1).all(-1)
    grip_ok = np.all(pw[..., spec.GRIPPER] == win[..., spec.GRIPPER], axis=-1).all(-1)
    cont_err = np.abs(pw[..., list(CONTINUOUS_DIMS)] - win[..., list(CONTINUOUS_DIMS)]).mean(axis=(1, 2))
    return bins_ok, grip_ok, cont_err


def compare(
    src: LeRobotSource,
    pred: np.ndarray,
    steps: int = 1,
    idle: IdleFilter | None = IdleFilter(),  # noqa: B008 - a frozen dataclass, never mutated
    episodes: list[int] | None = None,
) -> dict:
    """Per-episode agreement of what the blender executes from ``pred`` (N, chunk, 18) with the
    demonstration's actions; ``step0``: the chunks' first ``steps`` steps against the frames' windows;
    ``integrated``: the episode's summed wrist translations and delta height, demonstration against
    executed (a delta action space integrates every error). ``episodes``: only those (positions in
    ``src.episodes``)."""
    chunk_length = pred.shape[1]
    kept = sample_mask(src.actions, src.ep_start, src.ep_len, idle) if idle is not None else np.ones(len(src), bool)
    eps = []
    for e, ep in enumerate(src.episodes):
        if episodes is not None and e not in episodes:
            continue
        s, n = int(src.ep_start[e]), int(src.ep_len[e])
        win = np.stack([src.window(i, chunk_length)[0][:steps] for i in range(s, s + n)])  # (n, steps, 18)
        b0, g0, c0 = _agreement(pred[s : s + n, :steps], win)
        rejected: list = []
        run = executed_actions(pred[s : s + n], rejected=rejected)
        bins_ok, grip_ok, cont_err = _agreement(run[:, None], src.actions[s : s + n, None])
        k = kept[s : s + n]
        demo = integrate_path(src.actions[s : s + n, spec.LOCOMOTION])
        mine = integrate_path(run[:, spec.LOCOMOTION])
        wrong = np.flatnonzero(~bins_ok)
        eps.append(
            {
                "episode_index": int(ep["episode_index"]),
                "trial_seed": ep.get("trial_seed"),
                "frames": n,
                "kept_frames": int(k.sum()),
                "bins_exact": {"all": float(bins_ok.mean()), "kept": float(bins_ok[k].mean()) if k.any() else None},
                "gripper_exact": {"all": float(grip_ok.mean()), "kept": float(grip_ok[k].mean()) if k.any() else None},
                "continuous_mae": float(cont_err.mean()),
                "chunks_rejected": {
                    str(k): sum(1 for _, w in rejected if w == k) for k in sorted({w for _, w in rejected})
                },
                "integrated": _integrated(src.actions[s : s + n], run),
                "bins_wrong_frames": _ranges(wrong),
                "path_end_demo_xy_yaw": demo[-1].round(3).tolist(),
                "path_end_pred_xy_yaw": mine[-1].round(3).tolist(),
                "path_max_gap_m": float(np.linalg.norm(demo[:, :2] - mine[:, :2], axis=1).max()),
                "step0": {
                    "bins_exact_kept": float(b0[k].mean()) if k.any() else None,
                    "gripper_exact_kept": float(g0[k].mean()) if k.any() else None,
                    "continuous_mae": float(c0.mean()),
                },
            }
        )
    return {
        "scored": "executed",
        "steps": steps,
        "episodes": eps,
        "bins_exact_kept": float(np.mean([e["bins_exact"]["kept"] or 0.0 for e in eps])),
        "gripper_exact_kept": float(np.mean([e["gripper_exact"]["kept"] or 0.0 for e in eps])),
        "step0_bins_exact_kept": float(np.mean([e["step0"]["bins_exact_kept"] or 0.0 for e in eps])),
    }


def _integrated(demo: np.ndarray, run: np.ndarray) -> dict:
    """Summed translations of each wrist [m, xyz] and delta height [m]: [demonstration, executed]."""
    out = {}
    for name, sl in (("left_xyz_m", spec.LEFT_WRIST), ("right_xyz_m", spec.RIGHT_WRIST)):
        cols = slice(sl.start, sl.start + 3)
        out[name] = [demo[:, cols].sum(0).round(4).tolist(), run[:, cols].sum(0).round(4).tolist()]
    out["delta_height_m"] = [
        round(float(demo[:, spec.DELTA_HEIGHT].sum()), 4),
        round(float(run[:, spec.DELTA_HEIGHT].sum()), 4),
    ]
    return out


def _ranges(idx: np.ndarray) -> list[list[int]]:
    """Sorted frame indices -> [[first, last], ...] runs."""
    out: list[list[int]] = []
    for i in idx.tolist():
        if out and i == out[-1][1] + 1:
            out[-1][1] = i
        else:
            out.append([i, i])
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m egohumanoid.learn.openloop", description=__doc__.splitlines()[0])
    p.add_argument("checkpoint", help="a checkpoint folder or an `egohumanoid train` run folder")
    p.add_argument("dataset", help="a LeRobot v2.1 dataset folder (the training data)")
    p.add_argument("--steps", type=int, default=1, help="step0 figures: compare the first N actions of each chunk")
    p.add_argument("--cache-dir", default=None, help="frame cache folder (default: the dataset's)")
    p.add_argument("--threads", type=int, default=1, help="torch threads (1: see TrainConfig.threads)")
    p.add_argument("--episodes", default=None, help="only these episodes (comma-separated episode_index values)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    a = p.parse_args(argv)
    import torch

    torch.set_num_threads(a.threads)
    from egohumanoid.learn.checkpoint import load_for_inference

    _, _, cfg, _ = load_for_inference(a.checkpoint)
    src = LeRobotSource(a.dataset, cfg.model.image_size, a.cache_dir or cfg.cache_dir or None)
    idle = IdleFilter(cfg.idle_eps, cfg.idle_keep_frames) if cfg.idle_filter else None
    pick = None
    if a.episodes:
        want = {int(x) for x in a.episodes.split(",")}
        pick = [e for e, ep in enumerate(src.episodes) if int(ep["episode_index"]) in want]
        missing = want - {int(src.episodes[e]["episode_index"]) for e in pick}
        if missing:
            p.error(f"--episodes: {sorted(missing)} not in {a.dataset} ({len(src.episodes)} episodes)")
    frames = None
    if pick is not None:
        frames = np.concatenate([np.arange(src.ep_start[e], src.ep_start[e] + src.ep_len[e]) for e in pick])
    rep = compare(src, predict(a.checkpoint, src, frames=frames), a.steps, idle, pick)
    if a.json:
        print(json.dumps(rep))
    else:
        for e in rep["episodes"]:
            print(
                f"episode {e['episode_index']} (trial seed {e['trial_seed']}): executed bins {e['bins_exact']['kept']:.3f} "
                f"kept / {e['bins_exact']['all']:.3f} all, gripper {e['gripper_exact']['kept']:.3f}, continuous "
                f"MAE {e['continuous_mae']:.2e}; path end demo {e['path_end_demo_xy_yaw']} vs "
                f"{e['path_end_pred_xy_yaw']} (max gap {e['path_max_gap_m']:.2f} m); summed delta height "
                f"demo {e['integrated']['delta_height_m'][0]:+.3f} m vs executed {e['integrated']['delta_height_m'][1]:+.3f} m"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
