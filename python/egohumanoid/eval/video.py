"""mp4 of a trial: the head camera and the third-person camera side by side, rendered from the
referee's re-simulation (tasks/referee.py ``on_frame``), so trials without a video pay nothing."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from egohumanoid.sim.camera import HeadCamera

THIRD_PERSON = "third_person"  # the camera every task scene has (tasks/scene.py)


class TrialVideo:
    """``add(robot)`` per camera frame; ``close()`` finishes the file. Frames are (size, 2 size, 3)."""

    def __init__(self, path: str | Path, head_camera: str, fps: float, size: int = 224, slices: int = 12):
        self.path, self.head_camera, self.fps, self.size, self.slices = Path(path), head_camera, fps, size, slices
        self.cams: list[HeadCamera] = []
        self.writer = None
        self.frames = 0

    def add(self, robot) -> None:
        import cv2

        if not self.cams:
            self.cams = [
                HeadCamera(robot.model, c, self.size, self.size, slices=self.slices)
                for c in (self.head_camera, THIRD_PERSON)
            ]
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.writer = cv2.VideoWriter(
                str(self.path), cv2.VideoWriter_fourcc(*"mp4v"), self.fps, (2 * self.size, self.size)
            )
            if not self.writer.isOpened():
                raise RuntimeError(f"cannot open an mp4v video writer for {self.path} (OpenCV without FFmpeg?)")
        img = np.concatenate([c.render(robot.data)[0] for c in self.cams], axis=1)
        self.writer.write(np.ascontiguousarray(img[:, :, ::-1]))
        self.frames += 1

    def close(self) -> None:
        if self.writer is not None:
            self.writer.release()
            self.writer = None
        for c in self.cams:
            c.close()
        self.cams = []
