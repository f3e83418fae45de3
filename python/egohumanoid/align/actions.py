"""Action alignment, public entry points.

``align_human_episode(hdf5_path, video=None, config=None)``,
``align_robot_episode(log_path, config=None, fk=None)`` and ``align_robot_hdf5_episode(path)`` (the
official release's robot HDF5 layout, formats/robot_hdf5.py) return an
:class:`~egohumanoid.align.episode.AlignedEpisode` at the action rate (20 Hz).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from egohumanoid.align.config import AlignConfig, load_align_config
from egohumanoid.align.episode import AlignedEpisode
from egohumanoid.align.human_actions import align_human_recording
from egohumanoid.formats.robot_lcm import read_robot_log
from egohumanoid.formats.video import open_video


def _config(config: AlignConfig | str | Path | dict | None) -> AlignConfig:
    if config is None:
        return load_align_config()
    if isinstance(config, AlignConfig):
        return config
    if isinstance(config, dict):
        return load_align_config(overrides=config)
    return load_align_config(config)


def align_human_episode(
    hdf5_path: str | Path,
    video: str | Path | None = None,
    config: AlignConfig | str | Path | dict | None = None,
    timestamp_unit: str = "ns",
) -> AlignedEpisode:
    """Align one human episode (official HDF5) and, optionally, its ego video (mp4 or image folder).

    ``config``: an AlignConfig, a YAML path, or a dict of overrides on config/align.yaml.
    """
    from egohumanoid.formats.human_hdf5 import read_human_hdf5

    cfg = _config(config)
    rec = read_human_hdf5(hdf5_path, timestamp_unit=timestamp_unit)
    video_times = None
    if video is not None:
        with open_video(video, recording_t0_ns=rec.t0_ns) as v:
            video_times = v.timestamps_s
    ep = align_human_recording(rec, cfg, video_times)
    ep.meta["video"] = str(video) if video is not None else None
    return ep


def human_step_frames(
    hdf5_path: str | Path, frame_times_ns: np.ndarray, config: AlignConfig | str | Path | dict | None = None
) -> np.ndarray:
    """The video frame (an index into ``frame_times_ns``, the video's frame times on the file's clock
    [ns]) that ``align_human_episode`` gives each 20 Hz step of the episode, -1 where none is near:
    the frames the aligned episode uses, known before any is rendered or decoded. A video holding
    only these frames (with their times) gets the same frames from the aligner, re-indexed: each
    step's nearest frame is among them."""
    from egohumanoid.formats.human_hdf5 import read_human_hdf5

    rec = read_human_hdf5(hdf5_path)
    times = np.asarray(frame_times_ns, dtype=np.int64)
    if times.ndim != 1 or (len(times) > 1 and np.any(np.diff(times) <= 0)):
        raise ValueError("frame_times_ns must be one strictly increasing sequence of ns timestamps")
    return align_human_recording(rec, _config(config), times.astype(np.float64) * 1e-9).frame_index


def align_robot_episode(
    log_path: str | Path,
    config: AlignConfig | str | Path | dict | None = None,
    fk=None,
    channel_suffix: str | None = None,
) -> AlignedEpisode:
    """Align one robot episode recorded by ``egohumanoid run --record`` (an LCM log, or the run
    directory holding it). ``fk``: a callable (N, 29) joint positions -> (N, 2, 4, 4) EE poses in
    the pelvis link frame (default: the project's MuJoCo model, models/g1/)."""
    from egohumanoid.align.robot_actions import align_robot_recording

    cfg = _config(config)
    rec = read_robot_log(log_path, channel_suffix=channel_suffix)
    ep = align_robot_recording(rec, cfg, fk=fk)
    return ep


def align_robot_hdf5_episode(
    path: str | Path, video: str | Path | None = None, config: AlignConfig | str | Path | dict | None = None
) -> AlignedEpisode:
    """Align one robot episode in the official release's HDF5 layout (its teleop exporter's files)
    and, optionally, a video beside it whose ``.timestamps.txt`` is on the file's clock (ns)."""
    from egohumanoid.align.robot_hdf5_actions import align_official_robot
    from egohumanoid.formats.robot_hdf5 import read_robot_hdf5

    cfg = _config(config)
    rec = read_robot_hdf5(path)
    video_times = None
    if rec.image_rows is not None:  # frames in the file (the release's merged episodes), one per row
        video_times = rec.t_s
        video = None
    elif video is not None:
        with open_video(video, recording_t0_ns=int(round(rec.t_s[0] * 1e9))) as v:
            video_times = v.timestamps_s
    ep = align_official_robot(rec, cfg, video_times)
    ep.meta["video"] = str(video) if video is not None else None
    ep.meta["image_rows"] = rec.image_rows.tolist() if rec.image_rows is not None else None
    return ep
