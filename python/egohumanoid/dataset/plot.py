"""The picture of one task's datasets: the distribution of every action dimension, human against
robot (density histograms over all kept episodes), and sample frames side by side: the human's raw
ego frame, the same frame view-aligned to the robot's camera, and a robot head-camera frame."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from egohumanoid import spec
from egohumanoid.formats.video import VideoFrames

_COLORS = {"robot": "tab:blue", "human": "tab:orange"}


def _actions(outcomes, kind: str) -> np.ndarray | None:
    from egohumanoid.align.episode import AlignedEpisode

    eps = [AlignedEpisode.load(o.aligned_path).actions for o in outcomes if o.ok and o.kind == kind]
    return np.concatenate(eps) if eps else None


def _frame(path, index: int) -> np.ndarray | None:
    try:
        v = VideoFrames(path, recording_t0_ns=0, fps=20.0)
        return next(iter(v.frames([min(int(index), len(v) - 1)])))
    except Exception:  # noqa: BLE001 - a missing picture leaves its panel empty, not the plot unwritten
        return None


def sample_frames(outcomes) -> dict[str, np.ndarray | None]:
    """{'human raw', 'human aligned', 'robot'} frames from the first kept episode of each kind (its middle step)."""
    from egohumanoid.align.episode import AlignedEpisode

    out: dict[str, np.ndarray | None] = {"human raw": None, "human aligned": None, "robot": None}
    for o in outcomes:
        if not o.ok:
            continue
        ep = AlignedEpisode.load(o.aligned_path)
        mid = len(ep) // 2
        if o.kind == "robot" and out["robot"] is None and o.video_path:
            out["robot"] = _frame(o.video_path, _step_frame(o, ep, mid))
        elif o.kind == "human" and out["human raw"] is None:
            src = ep.meta.get("video")
            if src and ep.frame_index[mid] >= 0:
                out["human raw"] = _frame(src, ep.frame_index[mid])
            if o.video_path:
                out["human aligned"] = _frame(o.video_path, _step_frame(o, ep, mid))
    return out


def _step_frame(o, ep, k: int) -> int:
    """The frame of step ``k`` in the outcome's video (jobs.py ``step_frames``; 0 when that cannot be told)."""
    from egohumanoid.dataset.jobs import step_frames

    try:
        return int(step_frames(o, ep, len(VideoFrames(o.video_path, recording_t0_ns=0, fps=20.0)))[k])
    except Exception:  # noqa: BLE001 - a missing picture leaves its panel empty, not the plot unwritten
        return 0


def plot_dataset(path: str | Path, task: str, outcomes) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    acts = {k: _actions(outcomes, k) for k in ("robot", "human")}
    fig = plt.figure(figsize=(18, 12))
    gs = fig.add_gridspec(4, 6, height_ratios=[1, 1, 1, 1.6])
    for d in range(spec.ACTION_DIM):
        ax = fig.add_subplot(gs[d // 6, d % 6])
        data = [a[:, d] for a in acts.values() if a is not None]
        discrete = spec.LOCOMOTION.start <= d < spec.GRIPPER.stop
        if data:
            if discrete:  # share of steps per allowed value (bins -1/0/+1, grippers 0/1)
                lo = -1 if d < spec.GRIPPER.start else 0
                bins = np.arange(lo - 0.5, 1.6, 1.0)
                ax.set_xticks(np.arange(lo, 2))
            else:
                lo, hi = min(float(x.min()) for x in data), max(float(x.max()) for x in data)
                bins = np.linspace(lo, hi if hi > lo else lo + 1e-6, 31)
            for kind, a in acts.items():
                if a is not None:
                    w = np.full(len(a), 1.0 / len(a)) if discrete else None
                    ax.hist(
                        a[:, d],
                        bins=bins,
                        density=not discrete,
                        weights=w,
                        alpha=0.55,
                        color=_COLORS[kind],
                        label=f"{kind} ({len(a)} steps)",
                        rwidth=0.8 if discrete else None,
                    )
        if data and not discrete:
            ax.set_yscale("log")  # most steps are still (zero deltas): a log scale shows the motions
        ax.set_title(spec.ACTION_NAMES[d], fontsize=8)
        ax.tick_params(labelsize=6)
        if d == 0:
            ax.legend(fontsize=6)
    for i, (name, img) in enumerate(sample_frames(outcomes).items()):
        ax = fig.add_subplot(gs[3, 2 * i : 2 * i + 2])
        if img is not None:
            ax.imshow(img)
        else:
            ax.text(0.5, 0.5, "(none)", ha="center", va="center")
        ax.set_title(name)
        ax.axis("off")
    n = {k: sum(1 for o in outcomes if o.ok and o.kind == k) for k in ("robot", "human")}
    fig.suptitle(f"{task}: action distributions, robot {n['robot']} vs human {n['human']} episodes; sample frames")
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=80)
    plt.close(fig)
    tmp.replace(path)
    return path
