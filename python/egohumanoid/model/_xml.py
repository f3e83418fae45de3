"""Number formatting and XML serialisation shared by the MJCF and URDF writers (deterministic text)."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
from scipy.spatial.transform import Rotation


def num(x: float) -> str:
    """Shortest text that reads back as the same double; integers without '.0', no '-0'."""
    x = float(x)
    if x == 0.0:
        return "0"
    if x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    return repr(x)


def vec(v) -> str:
    return " ".join(num(x) for x in v)


def matrix_to_quat(R: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z, w >= 0) of a rotation matrix."""
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    q = np.array([w, x, y, z])
    if q[0] < 0:
        q = -q
    return tuple(float(c) for c in q)  # type: ignore[return-value]


def matrix_to_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (fixed axes x, y, z: R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation matrix.

    At pitch = +-90 deg (gimbal lock) yaw is set to 0 and roll carries the rest.
    """
    R = np.asarray(R, dtype=float)
    cp = math.hypot(R[0, 0], R[1, 0])
    pitch = math.atan2(-R[2, 0], cp)
    if cp > 1e-9:
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
    else:
        roll = math.atan2(-R[1, 2], R[1, 1])
        yaw = 0.0
    return (roll + 0.0, pitch + 0.0, yaw + 0.0)


def segment_frame(fromto) -> tuple[np.ndarray, np.ndarray, float]:
    """Centre, rotation (z along the segment) and length of a fromto segment."""
    a = np.asarray(fromto[:3], dtype=float)
    b = np.asarray(fromto[3:], dtype=float)
    d = b - a
    length = float(np.linalg.norm(d))
    z = d / length
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return (a + b) / 2, np.column_stack([x, y, z]), length


def to_text(root: ET.Element, header_comment: str) -> str:
    """Pretty-printed XML text with a leading comment, ending in a newline."""
    ET.indent(root, space="  ")
    body = ET.tostring(root, encoding="unicode")
    return f"<!-- {header_comment} -->\n{body}\n"
