"""Storage of a robot episode's run (dataset/robot.py step 4): the raw LCM log made compact and lossless
(formats/lcm_compact.py: ``run/lcm.log.xz`` and its camera video ``run/lcm.log.camera.mp4``), the older
form (raw log plus ``ego.mp4``, one camera frame per aligned step) and the move from it to the compact
one, which a build reusing old episodes makes (``compact_episode``). Every step leaves the episode
readable: the outcome points at what is there before anything it replaces is removed.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from egohumanoid import spec
from egohumanoid.dataset.jobs import VIDEO_FRAME_INDEX, VIDEO_STEPS, EpisodeOutcome, Stages, load_outcome
from egohumanoid.formats.lcm_compact import camera_video_name, compact_log, fsync_path
from egohumanoid.formats.robot_lcm import read_robot_log
from egohumanoid.formats.video import write_mp4
from egohumanoid.transport.log import compressed_name


def write_step_video(rec, ep, path: Path) -> int:
    """The camera frame of every aligned step, as an mp4 at the action rate."""
    tmp = path.with_name(f".{path.name}.tmp.mp4")
    n = write_mp4(tmp, rec.camera_frames(ep.frame_index), spec.RATE_HZ)
    tmp.replace(path)
    return n


#: A run's raw LCM log, and the step video of an episode stored the older way (``compact`` False).
RUN_LOG, STEP_VIDEO = "lcm.log", "ego.mp4"


def run_log_files(run_dir: Path) -> list[Path]:
    """The run's log in both forms: the raw ``lcm.log``, ``lcm.log.xz`` and its camera video."""
    raw = Path(run_dir) / RUN_LOG
    return [raw, compressed_name(raw), camera_video_name(raw)]


def compact_run(run_dir: Path) -> tuple[Path, bool, dict]:
    """Make the compact form of the run's log beside its raw ``lcm.log`` (formats/lcm_compact.py; the raw
    log is left for the caller to remove). Returns (camera video, whether the video's frames are the
    reader's camera frames one for one, the figures of ``compact_log``). A run whose raw log is gone and
    whose compact form is there (a compaction that stopped after it) is taken as it is."""
    raw = Path(run_dir) / RUN_LOG
    video = camera_video_name(raw)
    if raw.exists():
        st = compact_log(raw)
        return video, bool(st["indexed"]) and st["frames"] > 0, st
    if not compressed_name(raw).exists():
        raise FileNotFoundError(f"{run_dir}: the run has no log ({RUN_LOG} or {compressed_name(raw).name})")
    rec = read_robot_log(run_dir)
    n = len(rec.camera_t_s)
    return video, n > 0 and rec.camera_video_frames == list(range(n)), {}


def store_compact(out: Path, run_dir: Path, outcome: EpisodeOutcome, ep=None) -> EpisodeOutcome:
    """Compact the run of a kept episode and point its outcome at the camera video (written last, flushed
    to the disk), then remove what the compact form replaces: the raw log and the step video. When the
    video is not the reader's frames one for one (a log with frames of another size), the episode's
    frames stay (or are written) in ``ego.mp4``, one per step."""
    st = Stages()
    video, indexed, _ = compact_run(run_dir)
    step_video = out / STEP_VIDEO
    if not indexed:
        if not step_video.exists():
            from egohumanoid.align.episode import AlignedEpisode

            ep = ep if ep is not None else AlignedEpisode.load(outcome.aligned_path)
            write_step_video(read_robot_log(compressed_name(run_dir / RUN_LOG)), ep, step_video)
        video = step_video
    st.done("compact")
    outcome = replace(
        outcome,
        video_path=video,
        video_index=VIDEO_FRAME_INDEX if indexed else VIDEO_STEPS,
        seconds_per_stage={**outcome.seconds_per_stage, **st.secs},
    )
    fsync_path(outcome.save(out))
    fsync_path(out)
    (run_dir / RUN_LOG).unlink(missing_ok=True)
    if indexed:
        step_video.unlink(missing_ok=True)
    return outcome


def drop_logs(run_dir: Path) -> None:
    for p in run_log_files(run_dir):
        p.unlink(missing_ok=True)


def compact_episode(out_dir: Path) -> EpisodeOutcome | None:
    """Store a finished robot episode of the older form compact, as ``build_robot_episode`` stores new
    ones (a build reusing it calls this): a kept one gets its run's compact log and camera video and
    loses its raw log, ``ego.mp4`` and its replay's raw log; a failed one loses its run's log. Nothing
    for an episode already stored so (idempotent), a human one, or one not finished; a crash part way
    leaves the episode readable, the outcome pointing at what is there. Returns the outcome as it is now."""
    out = Path(out_dir)
    outcome = load_outcome(out)
    if outcome is None or outcome.kind != "robot":
        return outcome
    run_dir = out / "run"
    if not outcome.ok:
        drop_logs(run_dir)
        return outcome
    raw, video = run_dir / RUN_LOG, camera_video_name(run_dir / RUN_LOG)
    done = outcome.video_index == VIDEO_FRAME_INDEX and outcome.video_path is not None
    # ... or compact with its frames in ego.mp4 (compact_run's video was not the reader's frames one for one)
    done = done or (outcome.video_index == VIDEO_STEPS and compressed_name(raw).exists() and not raw.exists())
    if not done:
        outcome = store_compact(out, run_dir, outcome)
    elif Path(outcome.video_path) == video:
        (out / STEP_VIDEO).unlink(missing_ok=True)
    (run_dir / RUN_LOG).unlink(missing_ok=True)  # after the outcome points at the compact form
    (out / "replay" / RUN_LOG).unlink(missing_ok=True)
    return outcome
