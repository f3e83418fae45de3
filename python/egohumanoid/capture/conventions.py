"""The XRoboToolkit SDK's conventions, written down once (docs/capture.md, "Conventions").

What ``xrobotoolkit_sdk`` (PyPI ``xrobotoolkit-sdk`` 1.1.0) returns, as checked against its
documentation, XRoboToolkit's teleop sample and the official EgoHumanoid recorder:

- every pose is a row ``x y z qx qy qz qw`` (metres, scalar-last quaternion) in the VR app's
  tracking world: OpenXR axes, y up, x right, z backwards (the user looks along -z when the app
  starts); origin and heading are fixed when the app starts, so two sessions do not share a world;
- ``get_body_joints_pose()``: 24 rows in SMPL order (formats/human_hdf5.py ``BODY_JOINTS``);
  ``get_left/right_hand_tracking_state()``: 26 rows in OpenXR hand-joint order (``HAND_JOINTS``);
- ``get_*_hand_is_active()`` is a tracking quality (0 lost, > 0 tracked), not a boolean;
- ``get_body_timestamp_ns()`` and ``get_time_stamp_ns()`` are on the headset's clock, not the PC's;
- when the PC Service or a device drops, the binding returns zeros (poses, timestamps unchanged)
  rather than raising; ``is_body_data_available()`` stays true once body data was seen. So a
  stale sample is recognised by its body timestamp not advancing, a lost one by zero rows.

The recorder stores the rows as they come (the official HDF5 layout keeps this convention;
formats/human_hdf5.py converts when reading). Teleoperation converts here, once, with
:func:`pose_row_to_matrix` (to the project's z-up world: x forward, y left).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from egohumanoid.formats.human_hdf5 import BODY, HAND, Y_UP_TO_Z_UP, pose_row_to_matrix

__all__ = ["BODY", "HAND", "Y_UP_TO_Z_UP", "is_zero_row", "pose_row_to_matrix", "yaw_only"]

#: Rows of the SDK's pose calls.
BODY_JOINT_COUNT = 24
HAND_JOINT_COUNT = 26


def is_zero_row(rows: np.ndarray) -> np.ndarray:
    """(..., 7) -> (...) True where a row is all zeros: the binding's value for a lost device."""
    rows = np.asarray(rows, dtype=np.float64)
    return np.all(rows == 0.0, axis=-1)


def yaw_only(T: np.ndarray) -> np.ndarray:
    """The z-up pose ``T`` with its rotation reduced to the yaw of its x axis (the headset's
    heading frame: teleop wrist targets are expressed in it, so nodding does not move the arms)."""
    x = T[:3, 0]
    yaw = float(np.arctan2(x[1], x[0]))
    out = np.eye(4)
    out[:3, :3] = Rotation.from_rotvec([0.0, 0.0, yaw]).as_matrix()
    out[:3, 3] = T[:3, 3]
    return out
