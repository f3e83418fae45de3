"""``python -m egohumanoid.demos.sample_episode OUT.hdf5``: a human episode to try the pipeline on,
in the official HDF5 format with its ego video beside it (``OUT.mp4`` + frame timestamps), the way
a PICO + head-camera recording arrives. Then: ``egohumanoid align human OUT.hdf5 --out DIR`` (the
video is found next to the HDF5)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    from egohumanoid.demos.ego_video import EgoVideoConfig, write_ego_video
    from egohumanoid.formats.synthetic import SyntheticConfig, generate

    p = argparse.ArgumentParser(
        prog="python -m egohumanoid.demos.sample_episode",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("out", help="HDF5 file to write (the video goes beside it, same name, .mp4)")
    p.add_argument("--seed", type=int, default=0, help="motion and tracker-noise seed")
    p.add_argument("--room-seed", type=int, default=0, help="which generated room the video is filmed in")
    p.add_argument("--no-video", action="store_true", help="only the HDF5")
    args = p.parse_args(argv)
    out = Path(args.out)
    if out.suffix.lower() not in (".hdf5", ".h5"):
        p.error(f"OUT must end in .hdf5 or .h5, got '{out.name}'")
    out.parent.mkdir(parents=True, exist_ok=True)
    cfg = SyntheticConfig(seed=args.seed)
    truth = generate(out, cfg)
    print(f"wrote {out}: {truth.t_s[-1]:.1f} s of motion ({len(truth.script)} segments)")
    if not args.no_video:
        from tqdm import tqdm

        vcfg = EgoVideoConfig(room_seed=args.room_seed)
        with tqdm(total=1, desc="rendering the ego video", disable=not sys.stderr.isatty()) as bar:
            info = write_ego_video(truth, out.with_suffix(".mp4"), cfg.t0_ns, vcfg)
            bar.update(1)
        print(
            f"wrote {info['video']}: {info['frames']} frames at {info['fps']:.0f} fps "
            f"({info['size'][0]}x{info['size'][1]}, room {info['room_seed']})"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
