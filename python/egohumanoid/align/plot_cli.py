"""``egohumanoid align plot EPISODE``: wrist trajectories, commands and grippers over time -> PNG.

EPISODE is an ``.npz`` written by ``egohumanoid align actions`` or a raw episode (HDF5 / LCM log),
which is aligned first.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from egohumanoid import spec


def add_arguments(p) -> None:
    p.add_argument("episode", help="aligned .npz, or a human HDF5 / robot LCM log to align first")
    p.add_argument("--out", default=None, help="PNG path (default: <episode>.png)")
    p.add_argument("--config", default=None, help="alignment YAML for raw episodes")


def load_episode(path: str, config=None):
    from egohumanoid.align.episode import AlignedEpisode

    p = Path(path)
    if p.suffix == ".npz":
        return AlignedEpisode.load(p)
    if p.suffix.lower() in (".hdf5", ".h5"):
        from egohumanoid.align import align_human_episode

        return align_human_episode(p, config=config)
    from egohumanoid.align import align_robot_episode

    return align_robot_episode(p, config=config)


def plot_episode(ep, out: str | Path, title: str = "") -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from egohumanoid.align.episode import Flag

    t = ep.timestamps_s - ep.timestamps_s[0]
    fig, ax = plt.subplots(6, 1, figsize=(12, 14), sharex=True)
    for k, side in enumerate(("left", "right")):
        for j, (c, name) in enumerate(zip("rgb", "xyz")):
            ax[0].plot(t, ep.wrist_poses[:, k, j, 3], c, ls="-" if k == 0 else "--", lw=1, label=f"{side} {name}")
    ax[0].set_ylabel("wrist in base [m]")
    ax[0].legend(ncol=6, fontsize=7, loc="upper right")
    for j, name in enumerate(("dx", "dy", "dz")):
        ax[1].plot(t, ep.actions[:, spec.LEFT_WRIST.start + j], lw=0.8, label=f"L {name}")
        ax[1].plot(t, ep.actions[:, spec.RIGHT_WRIST.start + j], lw=0.8, ls="--", label=f"R {name}")
    ax[1].set_ylabel("wrist delta [m/step]")
    ax[1].legend(ncol=6, fontsize=7, loc="upper right")
    if ep.velocities is not None:
        for j, (c, name) in enumerate(zip("rgb", ("vx [m/s]", "vy [m/s]", "yaw [rad/s]"))):
            ax[2].plot(t, ep.velocities[:, j], c, lw=1, label=name)
    ax[2].set_ylabel("base velocity")
    ax[2].legend(fontsize=7, loc="upper right")
    for j, (c, name) in enumerate(zip("rgb", ("vx", "vy", "yaw"))):
        ax[3].step(t, ep.actions[:, spec.LOCOMOTION.start + j] + 0.06 * (j - 1), c, where="post", lw=1.2, label=name)
    ax[3].set_ylabel("locomotion bin\n(drawn offset by 0.06\nto stay apart)")
    ax[3].set_yticks([-1, 0, 1])
    ax[3].legend(fontsize=7, loc="upper right")
    for k, (c, side) in enumerate(zip("mc", ("left", "right"))):
        ax[4].step(t, ep.actions[:, spec.GRIPPER.start + k] + 0.03 * k, c, where="post", lw=1.5, label=f"{side} closed")
        if ep.grasp_signal is not None:
            # scaled so that the close threshold sits at 0.5 (the dotted line)
            close = float(ep.meta.get("grasp_close_above", 1.0))
            ax[4].plot(t, ep.grasp_signal[:, k] * 0.5 / close, c, lw=0.6, alpha=0.6, label=f"{side} signal")
    ax[4].axhline(0.5, color="k", ls=":", lw=0.6)
    ax[4].set_ylabel("gripper state\nsignal x 0.5 / close threshold\n(dotted: close threshold)")
    ax[4].legend(ncol=4, fontsize=7, loc="upper right")
    ax[5].plot(t, np.cumsum(ep.actions[:, spec.DELTA_HEIGHT]), "k", lw=1, label="cumulative delta height [m]")
    for bit, c in (
        (Flag.LEFT_HAND_LOST, "m"),
        (Flag.RIGHT_HAND_LOST, "c"),
        (Flag.RECORDING_GAP, "r"),
        (Flag.NO_VIDEO_FRAME, "y"),
    ):
        m = (ep.flags & np.uint8(bit)) != 0
        if m.any():
            ax[5].fill_between(t, -0.5, 0.5, where=m, color=c, alpha=0.25, step="post", label=bit.name.lower())
    ax[5].set_ylabel("height / flags")
    ax[5].set_xlabel("time [s]")
    ax[5].legend(ncol=5, fontsize=7, loc="upper right")
    video = ep.meta.get("video")
    fig.suptitle(
        f"{title + ': ' if title else ''}{ep.source} episode, {len(ep)} steps at 20 Hz "
        f"({len(ep) / 20.0:.1f} s), {100 * ep.flagged_share:.1f}% flagged, "
        f"video: {Path(video).name if video else 'none'}"
    )
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def main(args) -> int:
    try:
        ep = load_episode(args.episode, args.config)
    except (OSError, ValueError) as e:  # bad input: say which file and why, no traceback
        print(f"align plot: cannot load {args.episode}: {type(e).__name__}: {e}", file=sys.stderr)
        return 2
    out = args.out or str(Path(args.episode).with_suffix(".png"))
    plot_episode(ep, out, title=Path(args.episode).name)
    print(f"wrote {out}")
    return 0
