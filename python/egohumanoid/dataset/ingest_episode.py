"""One recorded episode of ``egohumanoid dataset ingest``: ``ingest_episode(job) -> EpisodeOutcome``.

A human take (``record human``) is copied (hard-linked where it can be) into ``out_dir/raw/``, QA-checked
(the take's ``qa_problems`` and ``interrupted``; its video; its length), aligned as ``align actions``
aligns it (``align_human_episode`` with the video beside it) and its frames

- view-aligned (``view="aligned"``, dataset/human.py ``view_align_episode``, the ``dataset build``
  path) to ``out_dir/views/<stem>.mp4``, one frame per step, with the take's own camera intrinsics,
  each frame's pitch from the headset pose and depth from MoGe or a depth folder beside the take
  (``take_NNNN.depth/<video frame:06d>.npy|.png``, what ``FileDepth`` reads); or
- left as recorded (``view="raw"``): the exporter resizes the take's own frames, no reprojection. The
  aligned meta and the dataset's episode row say which (``view``), so training and analysis can tell.

A robot episode (a teleop session's ``episodes/episode_NNNN.npz``, or an official-layout HDF5 aligned
as ``align actions`` does) gets its frames (from the session's LCM log, the file's JPEG rows or its
video: export_cli.py ``frame_provider``) written once to ``out_dir/frames.mp4``, one per step
(lossless), so the dataset does not depend on the recording staying where it was.

A take or episode that cannot be used gives ``ok=False`` with the reason (kept out, counted, listed in
the summary); a missing optional dependency or depth folder raises (an error: the next run tries again).
"""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from egohumanoid.dataset.jobs import VIDEO_FRAME_INDEX, VIDEO_STEPS, EpisodeOutcome
from egohumanoid.tasks.config import default_config

#: QA problems (capture/take.py, docs/capture.md "Live QA") that keep a take out unless ``--allow-qa``
#: names them: the ones the recording protocol says to re-take, and what leaves the take without
#: frames or rows. ``left/right_hand_inactive``, ``frame_drop`` and ``clock_skew`` (corrected) are kept.
REJECT_QA = (
    "stalled",
    "body_lost",
    "not_finite",
    "jump",
    "clock_back",
    "camera_stopped",
    "low_rate",
    "no_data",
    "interrupted",
)
VIEWS = ("aligned", "raw")
DEPTHS = ("moge", "file")
DEPTH_SUFFIX = ".depth"


@dataclass(frozen=True)
class IngestJob:
    task: str
    kind: str  # human | robot
    source: str  # take | teleop | official_hdf5 (dataset/ingest_sources.py Found.source)
    path: Path  # the episode's file in the recording
    style: str  # the recording's folder name
    trial_seed: int  # the take's / episode's number in it
    out_dir: Path
    view: str = "aligned"  # human: aligned (reprojected to the robot camera) | raw (resized only)
    depth: str = "moge"  # human, aligned view: moge | file (a depth folder beside the take)
    min_s: float = 2.0  # shorter aligned episodes are kept out [s]
    allow_qa: tuple[str, ...] = ()  # QA problems of REJECT_QA to accept

    def settings(self) -> dict:
        """What ``out_dir/ingest.json`` records: the source, and what changes the episode."""
        out = {
            "source": str(Path(self.path).resolve()),
            "source_kind": self.source,
            "min_s": self.min_s,
            "allow_qa": sorted(self.allow_qa),
        }
        if self.kind == "human":
            out.update(view=self.view, depth=self.depth if self.view == "aligned" else None)
        return out


def _outcome(job: IngestJob, ok: bool, reason: str | None, **kw) -> EpisodeOutcome:
    return EpisodeOutcome(
        kind=job.kind, task=job.task, style=job.style, trial_seed=int(job.trial_seed), ok=ok, reason=reason, **kw
    )


def _link(src: Path, dst: Path) -> Path:
    """``dst`` as a hard link to ``src`` (a copy across file systems)."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    dst.unlink(missing_ok=True)
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)
    return dst


def _meta(job: IngestJob, ep, **tags) -> None:
    ep.meta.update(
        {
            "task": job.task,
            "style": job.style,
            "trial_seed": int(job.trial_seed),
            "instruction": default_config().task(job.task).instruction,
            "recording": str(job.path),
            "episode_tags": {"recording": str(job.path), **tags},
            **tags,
        }
    )


def _short(job: IngestJob, ep) -> str | None:
    s = len(ep) / 20.0
    return None if s >= job.min_s else f"too short: {len(ep)} steps ({s:.2f} s) < --min-s {job.min_s:g}"


def _no_frames(ep) -> str | None:
    n = int(np.sum(np.asarray(ep.frame_index) < 0))
    return None if n == 0 else f"{n} of {len(ep)} steps have no video frame"


class TakeView:
    """What the view alignment needs of a recorded take: its video, its camera intrinsics and each
    frame's target transform from the headset's pitch (the pitch the headset's IMU gives, as the
    generated episodes' ``HumanEpisode.target_transforms`` does). The camera looks along the x axis
    of ``camera_T_headset_camera`` (the headset's z-up axes, capture/camera.py); a take without a
    calibration (identity) is taken to have the view config's mount pitch (``camera.pitch_down_deg``)
    below the headset's, and a frame whose headset row is lost has that pitch."""

    def __init__(self, hdf5: Path, video: Path, view_cfg):
        import h5py

        from egohumanoid.formats.video import open_video

        self.video = video
        with h5py.File(hdf5, "r") as f:
            t = f["local_timestamps_ns"][()].astype(np.int64)
            head = f["headset_pose"][()].astype(np.float64) if "headset_pose" in f else None
            a = f.attrs
            self.K = np.asarray(a["camera_intrinsics"], np.float64) if "camera_intrinsics" in a else None
            calibrated = bool(a.get("camera_calibrated", False))
            T = np.asarray(a.get("camera_T_headset_camera", np.eye(4)), np.float64)
        with open_video(video, recording_t0_ns=int(t[0])) as v:
            frame_t = v.timestamps_ns
        self.mount_rad = math.radians(view_cfg.camera.pitch_down_deg)
        self._pitch = np.full(len(frame_t), self.mount_rad)
        if head is not None and len(head):
            rows = head[np.clip(np.searchsorted(t, frame_t), 0, len(t) - 1)]
            self._pitch = np.array([self._row_pitch(r, T[:3, :3], calibrated) for r in rows])

    def _row_pitch(self, row: np.ndarray, R_hc: np.ndarray, calibrated: bool) -> float:
        from egohumanoid.formats.human_hdf5 import pose_row_to_matrix

        try:
            R = pose_row_to_matrix(row)[:3, :3]
        except ValueError:  # a lost headset row
            return self.mount_rad
        fwd = R @ R_hc @ np.array([1.0, 0.0, 0.0])
        return float(np.arcsin(np.clip(-fwd[2], -1.0, 1.0))) + (0.0 if calibrated else self.mount_rad)

    def pitch_down_rad(self, frame_ids) -> np.ndarray:
        return self._pitch[np.asarray(frame_ids, int)]

    def target_transforms(self, frame_ids, view_cfg) -> np.ndarray:
        return view_cfg.target_transforms(self.pitch_down_rad(frame_ids))


def _take_qa(path: Path) -> list[str]:
    import h5py

    with h5py.File(path, "r") as f:
        problems = [p for p in str(f.attrs.get("qa_problems", "")).split(",") if p]
        if bool(f.attrs.get("interrupted", False)):
            problems.append("interrupted")
    return problems


def ingest_take(job: IngestJob) -> EpisodeOutcome:
    """A ``record human`` take -> an aligned human episode (actions; frames view-aligned or raw)."""
    from egohumanoid.align import align_human_episode
    from egohumanoid.dataset.human import HUMAN_LABELS_VERSION, view_align_episode
    from egohumanoid.dataset.jobs import Stages
    from egohumanoid.formats.video import find_video

    src, out, st = Path(job.path), Path(job.out_dir), Stages()
    video = find_video(src)
    if video is None or not video.is_file():
        return _outcome(job, False, f"missing video: no {src.stem}.mp4 beside the take (recorded without --camera?)")
    bad = [p for p in _take_qa(src) if p in REJECT_QA and p not in job.allow_qa]
    if bad:
        return _outcome(
            job, False, f"QA problems: {', '.join(bad)} (re-take it, or pass --allow-qa {','.join(bad)} to keep it)"
        )
    raw = out / "raw"
    hdf5 = _link(src, raw / src.name)
    vid = _link(video, raw / video.name)
    for side in video.parent.glob(f"{video.name}.timestamps.*"):
        _link(side, raw / side.name)
    ep = align_human_episode(hdf5, video=vid)  # as `align actions` aligns the take
    st.done("align_actions")
    why = _short(job, ep) or _no_frames(ep)
    if why:
        return _outcome(job, False, why, frames=len(ep), seconds_per_stage=st.secs)
    depth = job.depth if job.view == "aligned" else None
    _meta(job, ep, view=job.view, depth=depth)
    ep.meta["labels_version"] = HUMAN_LABELS_VERSION
    if job.view == "raw":
        video_path, index = vid, VIDEO_FRAME_INDEX
    else:
        from egohumanoid.align.view import load_view_config

        vcfg = load_view_config()
        take = TakeView(hdf5, vid, vcfg)
        if job.depth == "file":
            d = src.parent / f"{src.stem}{DEPTH_SUFFIX}"
            if not d.is_dir():
                raise FileNotFoundError(
                    f"--depth file: no depth folder {d} (<video frame:06d>.npy in metres or "
                    "16-bit .png in mm per frame); record depth, use --depth moge, or --view raw"
                )
            spec = f"file:{d}"
        else:  # MoGe's floor-plane scale takes one pitch prior: the take's median
            import dataclasses

            spec = "moge"
            pitch = float(np.degrees(np.median(take.pitch_down_rad(ep.frame_index))))
            vcfg = dataclasses.replace(vcfg, camera=dataclasses.replace(vcfg.camera, pitch_down_deg=pitch))
        video_path, index = out / "views" / f"{src.stem}.mp4", VIDEO_STEPS
        n = view_align_episode(take, ep, spec, video_path, vcfg, K_src=take.K)
        st.done("align_view")
        if n != len(ep):
            return _outcome(
                job, False, f"view alignment wrote {n} frames for {len(ep)} steps", seconds_per_stage=st.secs
            )
    path = ep.save(out / f"{src.stem}.npz")
    return _outcome(
        job,
        True,
        None,
        aligned_path=path,
        video_path=video_path,
        frames=len(ep),
        seconds_per_stage=st.secs,
        video_index=index,
    )


def ingest_robot(job: IngestJob) -> EpisodeOutcome:
    """A teleop session's saved episode or an official-layout robot HDF5 -> an aligned robot episode."""
    from egohumanoid.align.episode import AlignedEpisode
    from egohumanoid.dataset.export_cli import frame_provider
    from egohumanoid.dataset.jobs import Stages
    from egohumanoid.formats.video import find_video, write_mp4

    src, out, st = Path(job.path), Path(job.out_dir), Stages()
    if job.source == "teleop":
        ep = AlignedEpisode.load(src)  # aligned by `teleop` from its run's log
        log = str(ep.meta.get("path", ""))
        if not (Path(log).exists() or Path(log + ".xz").exists()):  # the session moved: its own run/
            ep.meta["path"] = str(src.parent.parent / "run")
    else:
        from egohumanoid.align.actions import align_robot_hdf5_episode
        from egohumanoid.formats.robot_hdf5 import RobotHdf5Error

        try:
            ep = align_robot_hdf5_episode(src, video=find_video(src))  # as `align actions` aligns it
        except RobotHdf5Error as e:
            return _outcome(job, False, f"bad file: {e}")
    st.done("align_actions")
    why = _short(job, ep) or _no_frames(ep)
    if why and job.source == "teleop" and why.endswith("no video frame"):
        why += " (its run's log holds no head-camera frames: a session recorded before `teleop` always logged them)"
    if why:
        return _outcome(job, False, why, frames=len(ep), seconds_per_stage=st.secs)
    video = out / "frames.mp4"
    tmp = video.with_name(".frames.tmp.mp4")
    n = write_mp4(tmp, frame_provider(ep, src.stem, None, src)(), 20.0)
    if n != len(ep):
        return _outcome(job, False, f"{n} frames for {len(ep)} steps", seconds_per_stage=st.secs)
    tmp.replace(video)
    st.done("frames")
    _meta(job, ep)
    path = ep.save(out / "aligned.npz")
    return _outcome(
        job,
        True,
        None,
        aligned_path=path,
        video_path=video,
        frames=len(ep),
        seconds_per_stage=st.secs,
        video_index=VIDEO_STEPS,
    )


def ingest_episode(job: IngestJob) -> EpisodeOutcome:
    return ingest_take(job) if job.kind == "human" else ingest_robot(job)
