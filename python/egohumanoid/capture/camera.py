"""The head camera for ``record human``: OpenCV capture from a video file (``--camera FILE``, paced
by the take's clock, so a file works as a camera in lock-step) or a UVC device (``--camera N``, read
on a thread, each frame stamped with the PC clock when it arrives); a ZED Mini's side-by-side frame
is cut to its left image; frames are rectified when a calibration gives distortion (the view
alignment assumes a pinhole). Frames go to an mp4 as they come (:class:`Mp4Stream`).

Calibration YAML (``--camera-calib``): ``K: [[fx,0,cx],[0,fy,cy],[0,0,1]]``, ``dist: [k1,k2,p1,p2,k3]``,
``size: [w, h]``, ``T_headset_camera`` (4x4, the camera in the headset's frame, z-up axes as
capture/conventions.py). Without one, a pinhole of ``--camera-fov-deg`` vertical field of view is
assumed and the take says ``camera_calibrated = False``.
"""

from __future__ import annotations

import contextlib
import queue
import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml


class CameraError(RuntimeError):
    pass


@dataclass
class Calibration:
    K: np.ndarray
    size: tuple[int, int]  # (w, h) of the (left) image
    dist: np.ndarray = field(default_factory=lambda: np.zeros(5))
    T_headset_camera: np.ndarray = field(default_factory=lambda: np.eye(4))
    calibrated: bool = False

    @staticmethod
    def pinhole(size: tuple[int, int], fovy_deg: float) -> Calibration:
        w, h = size
        f = 0.5 * h / np.tan(np.radians(fovy_deg) / 2)
        return Calibration(np.array([[f, 0, w / 2], [0, f, h / 2], [0, 0, 1.0]]), (w, h))

    @staticmethod
    def load(path: str | Path) -> Calibration:
        d = yaml.safe_load(Path(path).read_text()) or {}
        unknown = set(d) - {"K", "dist", "size", "T_headset_camera"}
        if unknown or "K" not in d or "size" not in d:
            raise CameraError(
                f"{path}: a calibration needs K and size (and may give dist, T_headset_camera); got {sorted(d)}"
            )
        K = np.asarray(d["K"], float)
        T = np.asarray(d.get("T_headset_camera", np.eye(4)), float)
        if K.shape != (3, 3) or T.shape != (4, 4):
            raise CameraError(f"{path}: K must be 3x3 and T_headset_camera 4x4")
        return Calibration(K, tuple(int(v) for v in d["size"]), np.asarray(d.get("dist", np.zeros(5)), float), T, True)

    def as_dict(self, source: str, timestamps_ns) -> dict:
        return {
            "K": self.K,
            "size": self.size,
            "T_headset_camera": self.T_headset_camera,
            "calibrated": self.calibrated,
            "source": source,
            "timestamps_ns": timestamps_ns,
        }


def left_of_side_by_side(frame: np.ndarray, mode: str) -> np.ndarray:
    """A ZED's side-by-side frame (twice as wide as a 16:9 image) -> its left image. ``mode``:
    on, off, or auto (split when the frame is at least 3 times as wide as high)."""
    h, w = frame.shape[:2]
    split = mode == "on" or (mode == "auto" and w >= 3 * h)
    return frame[:, : w // 2] if split else frame


class _Base:
    period_s: float
    stopped: bool = False

    def __init__(self, sbs: str, calib: Calibration | None, fovy_deg: float):
        self.sbs, self._calib, self.fovy_deg = sbs, calib, fovy_deg
        self._maps = None
        self.calibration: Calibration | None = calib

    def _finish(self, bgr: np.ndarray) -> np.ndarray:
        import cv2

        img = left_of_side_by_side(bgr, self.sbs)
        if self.calibration is None:
            self.calibration = Calibration.pinhole((img.shape[1], img.shape[0]), self.fovy_deg)
        c = self.calibration
        if (img.shape[1], img.shape[0]) != tuple(c.size):
            raise CameraError(
                f"camera frame is {img.shape[1]}x{img.shape[0]}, the calibration is for {c.size[0]}x{c.size[1]}"
            )
        if np.any(c.dist != 0):
            if self._maps is None:
                self._maps = cv2.initUndistortRectifyMap(c.K, c.dist, None, c.K, tuple(c.size), cv2.CV_16SC2)
            img = cv2.remap(img, *self._maps, cv2.INTER_LINEAR)
        return np.ascontiguousarray(img[..., ::-1])  # BGR -> RGB


class FileCamera(_Base):
    """Frames of a video file at its own frame rate, from ``start(t_ns)`` on the take's clock."""

    def __init__(self, path: str | Path, sbs: str = "auto", calib: Calibration | None = None, fovy_deg: float = 60.0):
        import cv2

        super().__init__(sbs, calib, fovy_deg)
        self.source = str(path)
        if not Path(path).is_file():
            raise CameraError(f"--camera {path}: no such video file")
        self._cap = cv2.VideoCapture(str(path))
        if not self._cap.isOpened():
            raise CameraError(f"--camera {path}: OpenCV cannot open the video")
        fps = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.period_s = 1.0 / fps if fps > 0 else 1.0 / 30
        self._t0 = None
        self._n = 0

    def start(self, t_ns: int) -> None:
        self._t0 = int(t_ns)

    def poll(self, now_ns: int) -> list[tuple[int, np.ndarray]]:
        out = []
        while not self.stopped and self._t0 is not None:
            t = self._t0 + int(round(self._n * self.period_s * 1e9))
            if t > now_ns:
                break
            ok, bgr = self._cap.read()
            if not ok:
                self.stopped = True
                break
            self._n += 1
            out.append((t, self._finish(bgr)))
        return out

    def close(self) -> None:
        self._cap.release()


class DeviceCamera(_Base):
    """A UVC device (``cv2.VideoCapture(index)``) read on a thread; frames stamped with ``clock()``."""

    def __init__(self, index: int, clock, sbs: str = "auto", calib: Calibration | None = None, fovy_deg: float = 60.0):
        import cv2

        super().__init__(sbs, calib, fovy_deg)
        self.source = f"uvc:{index}"
        self._cap = cv2.VideoCapture(int(index))
        if not self._cap.isOpened():
            raise CameraError(f"--camera {index}: no camera at index {index} (OpenCV could not open it)")
        fps = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.period_s = 1.0 / fps if fps > 0 else 1.0 / 30
        self._clock = clock
        self._q: queue.Queue = queue.Queue(maxsize=240)
        self._run = True
        self._th = threading.Thread(target=self._loop, daemon=True, name="uvc-camera")
        self._th.start()

    def _loop(self) -> None:
        while self._run:
            ok, bgr = self._cap.read()
            t = int(self._clock())
            if not ok:
                self.stopped = True
                return
            # the recorder fell behind: the frame is lost, and the gap is counted as a drop
            with contextlib.suppress(queue.Full):
                self._q.put_nowait((t, bgr))

    def start(self, t_ns: int) -> None:  # noqa: ARG002 - a device runs on its own
        while not self._q.empty():
            self._q.get_nowait()

    def poll(self, now_ns: int) -> list[tuple[int, np.ndarray]]:  # noqa: ARG002
        out = []
        while not self._q.empty():
            t, bgr = self._q.get_nowait()
            out.append((t, self._finish(bgr)))
        return out

    def close(self) -> None:
        self._run = False
        self._th.join(timeout=1.0)
        self._cap.release()


def open_camera(spec: str, clock, sbs: str = "auto", calib: str | None = None, fovy_deg: float = 60.0):
    """``--camera``: a digit string is a UVC index, anything else a video file."""
    c = Calibration.load(calib) if calib else None
    if spec.isdigit():
        return DeviceCamera(int(spec), clock, sbs, c, fovy_deg)
    return FileCamera(spec, sbs, c, fovy_deg)


class Mp4Stream:
    """RGB frames appended to ``PATH.partial`` (H.264, crf 23), renamed to ``PATH`` by ``finish``."""

    def __init__(self, path: Path, fps: float):
        self.path = Path(path)
        self.tmp = self.path.with_name(self.path.name + ".partial")
        self.fps = fps
        self._c = None
        self._s = None
        self.count = 0

    def add(self, rgb: np.ndarray) -> None:
        import av

        if self._c is None:
            from fractions import Fraction

            self._c = av.open(str(self.tmp), mode="w", format="mp4")
            self._s = self._c.add_stream("libx264", rate=Fraction(self.fps).limit_denominator(1000))
            self._s.pix_fmt = "yuv420p"
            self._s.width, self._s.height = rgb.shape[1] // 2 * 2, rgb.shape[0] // 2 * 2
            self._s.options = {"crf": "23", "preset": "veryfast"}
        img = np.ascontiguousarray(rgb[: self._s.height, : self._s.width])
        for pkt in self._s.encode(av.VideoFrame.from_ndarray(img, format="rgb24")):
            self._c.mux(pkt)
        self.count += 1

    def finish(self) -> bool:
        """Close and rename; False if no frame was written."""
        if self._c is None:
            return False
        for pkt in self._s.encode():
            self._c.mux(pkt)
        self._c.close()
        self._c = None
        self.tmp.replace(self.path)
        return True

    def discard(self) -> None:
        if self._c is not None:
            self._c.close()
            self._c = None
        self.tmp.unlink(missing_ok=True)
