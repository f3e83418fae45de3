"""Ego video: an mp4 (PyAV) or a folder of images, with per-frame timestamps in the recording clock.

Timestamps, in order of preference:
1. a sidecar next to the video, ``<video>.timestamps.txt`` (or ``.npy``; in a folder:
   ``timestamps.txt``): one integer per frame, nanoseconds in the HDF5's clock;
2. image file names that are integers (nanoseconds in the HDF5's clock);
3. the mp4's presentation timestamps, taken relative to the recording's first sample
   (``recording_t0_ns``), or, for a folder, ``fps`` from the first sample.
"""

from __future__ import annotations

from collections.abc import Iterator
from fractions import Fraction
from pathlib import Path

import numpy as np

IMAGE_EXTS = (".png", ".jpg", ".jpeg", ".bmp")


class VideoError(ValueError):
    """The video or its timestamps cannot be used; the message says why."""


def find_video(h5: str | Path) -> Path | None:
    """The ego video of a human episode: ``<stem>.mp4`` or an image folder ``<stem>/`` next to the HDF5."""
    h5 = Path(h5)
    for c in (h5.with_suffix(".mp4"), h5.with_suffix("")):
        if c.exists() and (c.is_file() or c.is_dir()):
            return c
    return None


def _sidecar(path: Path) -> np.ndarray | None:
    cands = (
        [path / "timestamps.txt", path / "timestamps.npy"]
        if path.is_dir()
        else [path.with_name(path.name + ".timestamps.txt"), path.with_name(path.name + ".timestamps.npy")]
    )
    for c in cands:
        if c.exists():
            ts = np.load(c) if c.suffix == ".npy" else np.loadtxt(c, dtype=np.int64, ndmin=1)
            return np.asarray(ts, dtype=np.int64)
    return None


class VideoFrames:
    """Random and sequential access to RGB frames (H, W, 3) uint8; use as a context manager."""

    def __init__(self, path: str | Path, recording_t0_ns: int | None = None, fps: float | None = None):
        self.path = Path(path)
        if not self.path.exists():
            raise VideoError(f"{self.path}: video not found")
        self._container = None
        side = _sidecar(self.path)
        if self.path.is_dir():
            self._files = sorted(p for p in self.path.iterdir() if p.suffix.lower() in IMAGE_EXTS)
            if not self._files:
                raise VideoError(f"{self.path}: no images ({', '.join(IMAGE_EXTS)}) in the folder")
            n = len(self._files)
            stems = [p.stem for p in self._files]
            if side is not None:
                ts_ns = side
            elif all(s.isdigit() for s in stems):
                self._files.sort(key=lambda p: int(p.stem))
                ts_ns = np.array([int(p.stem) for p in self._files], dtype=np.int64)
            elif fps and recording_t0_ns is not None:
                ts_ns = recording_t0_ns + np.round(np.arange(n) / fps * 1e9).astype(np.int64)
            else:
                raise VideoError(
                    f"{self.path}: no frame timestamps: add timestamps.txt (ns per line), name the "
                    f"images by their ns timestamps, or pass fps"
                )
        else:
            import av

            try:
                self._container = av.open(str(self.path))
            except Exception as e:  # av raises several error types
                raise VideoError(f"{self.path}: cannot open the video ({e})") from e
            stream = self._container.streams.video[0]
            pts = [f.pts for f in self._container.demux(stream) if f.pts is not None]
            pts = np.sort(np.asarray(pts, dtype=np.float64))
            n = len(pts)
            if side is not None:
                ts_ns = side
            else:
                if recording_t0_ns is None:
                    raise VideoError(f"{self.path}: no sidecar timestamps and no recording start to anchor pts to")
                rel = (pts - pts[0]) * float(stream.time_base)
                ts_ns = recording_t0_ns + np.round(rel * 1e9).astype(np.int64)
            self._files = None
        if len(ts_ns) != n:
            raise VideoError(f"{self.path}: {len(ts_ns)} timestamps for {n} frames")
        if n > 1 and np.any(np.diff(ts_ns) <= 0):
            raise VideoError(f"{self.path}: frame timestamps are not strictly increasing")
        self.timestamps_ns = ts_ns
        self.timestamps_s = ts_ns.astype(np.float64) * 1e-9

    def __len__(self) -> int:
        return len(self.timestamps_ns)

    def __enter__(self) -> VideoFrames:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._container is not None:
            self._container.close()
            self._container = None

    def frames(self, indices) -> Iterator[np.ndarray]:
        """Yield frames at ``indices`` (non-decreasing, repeats allowed), decoding sequentially."""
        indices = [int(i) for i in indices]
        if any(b < a for a, b in zip(indices, indices[1:])):
            raise ValueError("frame indices must be non-decreasing")
        if self._files is not None:
            import cv2

            for i in indices:
                img = cv2.imread(str(self._files[i]), cv2.IMREAD_COLOR)
                if img is None:
                    raise VideoError(f"{self._files[i]}: unreadable image")
                yield cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
            return
        import av

        with av.open(str(self.path)) as c:
            pos = -1
            frame = None
            it = c.decode(video=0)
            for i in indices:
                while pos < i:
                    try:
                        frame = next(it).to_ndarray(format="rgb24")
                    except StopIteration:
                        raise VideoError(f"{self.path}: frame {i} is past the end ({pos + 1} frames)") from None
                    pos += 1
                yield frame


def open_video(path: str | Path, recording_t0_ns: int | None = None, fps: float | None = None) -> VideoFrames:
    return VideoFrames(path, recording_t0_ns=recording_t0_ns, fps=fps)


#: The frame codec of every video the project writes for training or re-alignment: H.264 in RGB with
#: quantiser 0 (libx264rgb, High 4:4:4 Predictive), i.e. lossless: the decoded frames are the rendered
#: ones bit for bit, so a policy trains on exactly what it sees live (issue 23 item 1). A Pillow robot
#: episode's 476 frames at 224 px: 7.1 MB (the old yuv420p CRF 23: 0.22 MB, errors up to 105 levels).
LOSSLESS = "h264-lossless"
#: Codecs ``write_mp4`` takes: LOSSLESS, or an ffmpeg encoder name (libx264: yuv420p at ``crf``).
CODECS = (LOSSLESS, "libx264", "libsvtav1")


def codec_info(codec: str) -> tuple[str, str]:
    """(codec name as ffprobe reports it, pixel format) of what ``write_mp4(codec=codec)`` writes."""
    if codec == LOSSLESS:
        return "h264", "rgb24"
    return {"libx264": "h264", "libsvtav1": "av1"}.get(codec, codec), "yuv420p"


def write_mp4(
    path: str | Path,
    frames,
    fps: float,
    codec: str = LOSSLESS,
    crf: int = 23,
    preset: str = "veryfast",
    gop: int = 20,
    x264_params: str = "",
) -> int:
    """Encode RGB uint8 frames (iterable of (H, W, 3)) to an mp4. Returns the frame count (no file
    is written for none).

    ``codec``: LOSSLESS (default: exact frames) or an encoder (libx264 yuv420p at ``crf``: lossy, for
    videos people watch). ``preset``, ``gop`` (frames between key frames) and ``x264_params`` (x264's
    own ``key=value:...`` options, e.g. ``ref=6``): speed against size (the decoded frames of LOSSLESS
    are the same whatever they are; an archive takes more reference frames and longer groups for
    smaller files, formats/lcm_compact.py)."""
    import av

    if codec not in CODECS:
        raise VideoError(f"unknown video codec {codec!r}; one of {', '.join(CODECS)}")
    n = 0
    with av.open(str(path), mode="w") as c:
        stream = None
        for img in frames:
            if stream is None:
                rate = Fraction(fps).limit_denominator(1000)
                if codec == LOSSLESS:
                    stream = c.add_stream("libx264rgb", rate=rate)
                    stream.pix_fmt = "rgb24"
                    stream.options = {"qp": "0", "preset": preset, "g": str(gop)}
                    if x264_params:
                        stream.options = {**stream.options, "x264-params": x264_params}
                else:
                    stream = c.add_stream(codec, rate=rate)
                    stream.pix_fmt = "yuv420p"
                    if codec == "libx264":
                        stream.options = {"crf": str(crf), "preset": preset, "g": str(gop)}
                stream.width, stream.height = img.shape[1], img.shape[0]
            for pkt in stream.encode(av.VideoFrame.from_ndarray(np.ascontiguousarray(img), format="rgb24")):
                c.mux(pkt)
            n += 1
        if stream is not None:
            for pkt in stream.encode():
                c.mux(pkt)
    return n
