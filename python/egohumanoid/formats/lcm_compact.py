"""A run's LCM log stored small and lossless: ``compact_log(lcm.log)`` -> ``lcm.log.xz`` + ``lcm.log.camera.mp4``.

Nearly all of a recorded run's log is its head-camera frames (a 26 s Pillow Placement episode: 75 of
109 MB, raw 224x224 RGB at 20 Hz); the rest (robot state and joint commands at 500 Hz, chunks ...)
is doubles that compress ~4x. The compact form keeps everything, bit for bit:

- ``<log>.camera.mp4``: the pixels of the rgb8 frames on the run's camera channel (``camera_rgb`` of
  the channel table, with the log's suffix), one video frame per frame time stamp (``timestamp_us``;
  a lock-step sim's re-sent frame is the same frame), in time order: the reader's camera frames
  (formats/robot_lcm.py), so an aligned episode's ``frame_index`` indexes the video. H.264 RGB at
  quantiser 0 (formats/video.py ``LOSSLESS``, with more reference frames and longer groups of pictures
  than the training videos', ~20 % smaller): the decoded frames are the logged pixels exactly, which
  ``compact_log`` checks before it renames anything;
- ``<log>.xz``: the log's event stream (lcm-logger's format, every event with its number, timestamp,
  channel and data), xz-compressed (the standard library's ``lzma``; ``xz -dc`` gives an LCM log),
  where each camera event whose pixels are in the video keeps its message without them: a
  ``camera_image_t`` with its timestamp, seq, width, height, encoding and intrinsics and ``size`` 0.
  Such an event's pixels are the video frame of its time stamp (its rank among those events' time
  stamps). A frame of another size or encoding, or a re-sent copy whose pixels differ, stays whole.

``restore_log`` writes the original log back, byte for byte; the readers (transport/log.py,
formats/robot_lcm.py) read the compact form as it is. ``compact_log`` leaves the raw log in place:
the caller removes it once the compact form is where it is wanted (dataset/robot_store.py).
"""

from __future__ import annotations

import hashlib
import lzma
import os
import struct
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from egohumanoid.transport.channels import Channels
from egohumanoid.transport.log import (
    COMPRESSED_SUFFIX,
    EVENT_HEADER,
    LCM_LOG_MAGIC,
    LogError,
    compressed_name,
    detect_suffix,
    is_compressed_log,
    iter_log_events,
)

#: The video of a compact log's camera frames: ``lcm.log`` -> ``lcm.log.camera.mp4``.
CAMERA_VIDEO_SUFFIX = ".camera.mp4"
#: xz preset of the event stream: 0 is ~3x faster than the default 6 for 3 % more bytes (a Pillow log's
#: stream without its pixels, 34.2 MB: 8.39 MB at 0, 8.13 MB at 6, 10.18 MB with zlib level 6).
XZ_PRESET = 0
#: x264 preset, key-frame interval and options of the camera video (the same lossless frames whatever
#: they are). 495 Pillow frames (one load-shared run each, CPU-s noisy by ~20 %): veryfast, 20 (the
#: training videos' setting) 7.55 MB in 1.0-1.3 CPU-s; faster, 250, ref=6: 6.33 MB in 1.1-1.3; the same
#: with partitions=all:mixed-refs=1: 5.91 MB in 1.8-1.9; medium, 250: 6.17 MB in 2.1-2.7 (a head camera
#: sees again what it saw a few frames before: reference frames are most of the gain).
VIDEO_PRESET, VIDEO_GOP, VIDEO_X264 = "faster", 250, "ref=6:partitions=all:mixed-refs=1"
#: Frame rate written into the camera video's container (the camera's; the log's timestamps are the times).
VIDEO_FPS = 20.0

_MAGIC = int.from_bytes(LCM_LOG_MAGIC, "big")


class CompactError(LogError):
    """The log cannot be compacted (it is left as it is); the message says why."""


def camera_video_name(log: str | Path) -> Path:
    """The camera video of a compact log (``lcm.log.xz`` or ``lcm.log`` -> ``lcm.log.camera.mp4``)."""
    p = Path(log)
    name = p.name[: -len(COMPRESSED_SUFFIX)] if p.name.endswith(COMPRESSED_SUFFIX) else p.name
    return p.with_name(name + CAMERA_VIDEO_SUFFIX)


def _camera_fingerprint() -> bytes:
    from egolcm import camera_image_t

    return camera_image_t._get_packed_fingerprint()


def _camera_fields(data: bytes, fingerprint: bytes) -> tuple[int, int, int, int, bytes, int] | None:
    """(length of the message before its pixels, timestamp_us, width, height, encoding, size) of an
    encoded camera_image_t, or None when ``data`` is not one."""
    if len(data) < 36 or data[:8] != fingerprint:
        return None
    (t,) = struct.unpack_from(">q", data, 8)
    w, h = struct.unpack_from(">ii", data, 24)
    (elen,) = struct.unpack_from(">I", data, 32)
    head = 36 + elen + 20
    if elen < 1 or head > len(data):
        return None
    (size,) = struct.unpack_from(">i", data, head - 4)
    return head, t, w, h, bytes(data[36 : 36 + elen - 1]), size


def _is_stripped(f) -> bool:
    return f is not None and f[4] == b"rgb8" and f[2] > 0 and f[3] > 0 and f[5] == 0


def stripped_frame(m) -> bool:
    """Whether a decoded camera_image_t of a compact log is one whose pixels are in the camera video."""
    return m.size == 0 and m.encoding == "rgb8" and m.width > 0 and m.height > 0


def camera_channel(channels: set[str]) -> str | None:
    """The camera channel whose frames a log's compaction moves to the video: ``camera_rgb`` with the
    log's one suffix (None: no camera channel, or several suffixes)."""
    try:
        return Channels(detect_suffix(channels, "camera_rgb")).camera_rgb
    except LogError:
        return None


def fsync_path(path: str | Path) -> None:
    """Flush a file's (or a directory's entries') writes to the disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _plan(events: list, cam: str | None, raw: Path) -> tuple[dict[int, int], list[int], bool]:
    """Which camera events give their pixels to the video: (event position -> its message's
    ``head`` length, the video's events in frame order, whether the video's frames are the reader's
    camera frames one for one). The video holds one frame per camera time stamp (the reader counts a
    re-sent frame once, formats/robot_lcm.py), in time order, from the first event with that time stamp
    whose pixels can move (rgb8, the first such frame's size); a later event with the same time stamp
    moves too when its pixels are the same, and stays whole in the log otherwise."""
    if cam is None:
        return {}, [], True
    fp = _camera_fingerprint()
    fields = {i: f for i, (_, num, ch, _, data) in enumerate(events) if ch == cam and (f := _camera_fields(data, fp))}
    for i, f in fields.items():
        if _is_stripped(f):
            raise CompactError(
                f"{raw}: a camera frame with no pixels (event {events[i][1]}) would read as one whose pixels "
                "are in the video"
            )
    movable = {i: f for i, f in fields.items() if f[4] == b"rgb8" and f[2] > 0 and f[3] > 0 and f[5] == f[2] * f[3] * 3}
    movable = {i: f for i, f in movable.items() if len(events[i][4]) == f[0] + f[5]}
    if movable:
        size = movable[min(movable)][2:4]
        movable = {i: f for i, f in movable.items() if f[2:4] == size}  # one video, one frame size
    first: dict[int, int] = {}
    for i, f in movable.items():  # dicts keep insertion (log) order
        first.setdefault(f[1], i)
    strip = {i: movable[i][0] for i in first.values()}
    for i, f in movable.items():
        j = first[f[1]]
        if i != j and events[i][4][f[0] :] == events[j][4][movable[j][0] :]:
            strip[i] = f[0]
    first_any: dict[int, int] = {}
    for i, f in fields.items():
        first_any.setdefault(f[1], i)
    indexed = all(first.get(t) == i for t, i in first_any.items())
    return strip, [first[t] for t in sorted(first)], indexed


def compact_log(path: str | Path, verify: bool = True) -> dict:
    """Write the compact form of the raw LCM log ``path`` beside it (``<log>.xz`` and, when it holds
    camera frames, ``<log>.camera.mp4``; each written under a temporary name, flushed to the disk and
    renamed when complete, the video first) and return its figures: ``raw_bytes``, ``log_bytes``,
    ``video_bytes``, ``frames`` (in the video), ``events``, ``indexed`` (the video's frame k is the
    reader's camera frame k, every one of them: ``RobotRecording.camera_frames`` indices index the video).
    ``verify``: decode the video and compare every frame with the logged pixels before renaming (a
    codec that is not lossless raises ``CompactError``). The raw log is left where it is."""
    raw = Path(path)
    if is_compressed_log(raw):
        raise CompactError(f"{raw}: already compressed")
    xz_path, video = compressed_name(raw), camera_video_name(raw)
    events = list(iter_log_events(raw))  # once, in memory (a 26 s Pillow episode's: 109 MB)
    strip, order, indexed = _plan(events, camera_channel({ch for _, _, ch, _, _ in events}), raw)
    tmp_xz, tmp_video = xz_path.with_name(f".{xz_path.name}.tmp"), video.with_name(f".{video.name}.tmp.mp4")
    digests = [hashlib.sha1(events[i][4][strip[i] :]).digest() for i in order]

    def frames() -> Iterator[np.ndarray]:
        for i in order:
            data = events[i][4]
            w, h = struct.unpack_from(">ii", data, 24)
            yield np.frombuffer(data, np.uint8, offset=strip[i]).reshape(h, w, 3)

    from egohumanoid.formats.video import write_mp4

    try:
        n = write_mp4(tmp_video, frames(), VIDEO_FPS, preset=VIDEO_PRESET, gop=VIDEO_GOP, x264_params=VIDEO_X264)
        if n != len(order):
            raise CompactError(f"{raw}: the camera video took {n} frames of {len(order)}")
        if verify and n:
            _check_video(tmp_video, digests, raw)
        comp = lzma.LZMACompressor(format=lzma.FORMAT_XZ, preset=XZ_PRESET)
        with open(tmp_xz, "wb") as fx:
            pending = bytearray()
            for i, (_, num, ch, ts, data) in enumerate(events):
                if i in strip:  # the message up to its pixels, its size 0
                    data = data[: strip[i] - 4] + b"\0\0\0\0"
                chb = ch.encode("utf-8")
                pending += EVENT_HEADER.pack(_MAGIC, num, ts, len(chb), len(data))
                pending += chb
                pending += data
                if len(pending) >= 1 << 20:  # the compressor in 1 MB pieces
                    fx.write(comp.compress(bytes(pending)))
                    pending.clear()
            fx.write(comp.compress(bytes(pending)))
            fx.write(comp.flush())
        for t in (tmp_video, tmp_xz):
            if t.exists():
                fsync_path(t)
        if n:
            tmp_video.replace(video)
        else:
            video.unlink(missing_ok=True)
        tmp_xz.replace(xz_path)
        fsync_path(raw.parent)
    finally:
        for t in (tmp_xz, tmp_video):
            t.unlink(missing_ok=True)
    return {
        "raw_bytes": raw.stat().st_size,
        "log_bytes": xz_path.stat().st_size,
        "video_bytes": video.stat().st_size if n else 0,
        "frames": n,
        "events": len(events),
        "indexed": indexed,
    }


def _check_video(video: Path, digests: list[bytes], raw: Path) -> None:
    k = 0
    for a in _decode(video, raw):
        if k >= len(digests) or hashlib.sha1(np.ascontiguousarray(a).tobytes()).digest() != digests[k]:
            raise CompactError(f"{raw}: camera frame {k} does not decode to its logged pixels from {video}")
        k += 1
    if k != len(digests):
        raise CompactError(f"{raw}: {video} decodes to {k} frames of {len(digests)}")


def video_frame_of(events: list, cam: str | None) -> dict[int, int]:
    """Event position -> camera video frame of every camera event of a compact log whose pixels are in the
    video (events: ``iter_log_events``' tuples): its time stamp's rank among theirs."""
    if cam is None:
        return {}
    fp = _camera_fingerprint()
    ts = {
        i: f[1]
        for i, (_, _, ch, _, data) in enumerate(events)
        if ch == cam and _is_stripped(f := _camera_fields(data, fp))
    }
    rank = {t: k for k, t in enumerate(sorted(set(ts.values())))}
    return {i: rank[t] for i, t in ts.items()}


class _Frames:
    """Frames of a video by number, decoded forward (a step back re-opens it); the last few kept."""

    def __init__(self, video: Path, log: Path, keep: int = 8):
        self.video, self.log, self.keep = video, log, keep
        self._it, self._pos, self._cache = None, -1, {}

    def __getitem__(self, k: int) -> np.ndarray:
        if k in self._cache:
            return self._cache[k]
        if self._it is None or k < self._pos:
            self._it, self._pos = _decode(self.video, self.log), -1
        while self._pos < k:
            img = next(self._it, None)
            if img is None:
                raise CompactError(f"{self.video}: no frame {k} (it has {self._pos + 1}) for {self.log}")
            self._pos += 1
            self._cache[self._pos] = img
            self._cache.pop(self._pos - self.keep, None)
        return self._cache[k]


def iter_restored_events(path: str | Path) -> Iterator[bytes]:
    """The events of the raw log whose compact form is ``path`` (``<log>.xz``), each as lcm-logger wrote it."""
    p = Path(path)
    if not is_compressed_log(p):
        raise CompactError(f"{p}: not a compressed LCM log")
    events = list(iter_log_events(p))
    where = video_frame_of(events, camera_channel({ch for _, _, ch, _, _ in events}))
    frames = _Frames(camera_video_name(p), p)
    for i, (_, num, ch, ts, data) in enumerate(events):
        if i in where:
            w, h = struct.unpack_from(">ii", data, 24)
            img = frames[where[i]]
            if img.shape != (h, w, 3):
                raise CompactError(f"{frames.video}: a {img.shape} frame for a {w}x{h} camera event of {p}")
            data = data[:-4] + struct.pack(">i", w * h * 3) + np.ascontiguousarray(img).tobytes()
        chb = ch.encode("utf-8")
        yield EVENT_HEADER.pack(_MAGIC, num, ts, len(chb), len(data)) + chb + data


def _decode(video: Path, log: Path) -> Iterator[np.ndarray]:
    import av

    if not video.exists():
        raise CompactError(f"{log}: its camera frames' video {video} is missing")
    with av.open(str(video)) as c:
        for frame in c.decode(video=0):
            yield frame.to_ndarray(format="rgb24")


def restore_log(path: str | Path, out: str | Path) -> Path:
    """Write the raw LCM log whose compact form is ``path`` to ``out``, byte for byte the original."""
    out = Path(out)
    tmp = out.with_name(f".{out.name}.tmp")
    with open(tmp, "wb") as f:
        for ev in iter_restored_events(path):
            f.write(ev)
    tmp.replace(out)
    return out
