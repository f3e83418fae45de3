"""Palm-site poses in the base frame from joint positions: the project's FK (KDL through the C ABI).

A thin adapter kept for the policy client's ``poses(q, hand_q)`` call; the poses are the
controller's own (:class:`egohumanoid.native.kinematics.RobotModel`), not a MuJoCo re-computation.
"""

from __future__ import annotations

import numpy as np

from egohumanoid.native.kinematics import RobotModel


class EeKinematics:
    """``poses(q, hand_q) -> (2, 4, 4)`` left/right palm frames in the pelvis frame. One thread."""

    def __init__(self, cfg=None):
        del cfg  # the sim config named the MJCF sites; the URDF's ee links are the same frames
        self._robot = RobotModel()

    def poses(self, q: np.ndarray, hand_q: np.ndarray | None = None) -> np.ndarray:
        del hand_q  # the palm frames do not depend on the fingers
        p = self._robot.fk(np.asarray(q, dtype=np.float64))
        return np.stack([p["left_ee"], p["right_ee"]])

    def close(self) -> None:
        self._robot.close()
