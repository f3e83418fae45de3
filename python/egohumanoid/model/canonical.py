"""Machine-independent numbers for the generated model files: one representation, one text.

The committed ``models/g1`` files and the C++ tables are checked byte for byte against what the
spec generates, so the generator must write the same text on every machine. Two things make
floating-point results machine-dependent: the code path (OpenBLAS picks its kernels by CPU,
numpy dispatches its loops on AVX2/AVX-512, glibc picks FMA variants of ``atan2``, ``sin``,
``cos``), which moves results in their last bits; and representations that are not unique (a
quaternion and its negative, a principal frame with its axes permuted or two of them flipped).
This module removes both:

- **Arithmetic** on the spec's numbers is plain Python floats (IEEE 754 double, correctly
  rounded ``+ - * /`` and ``math.sqrt``, ``math.fsum``), never BLAS, so normalising a quaternion,
  building a rotation matrix or a segment's frame gives the same bits everywhere. Only the
  trigonometric functions (``math.atan2``, ``sin``, ``cos``) may still differ by an ulp.
- **Representations** are canonical: unit quaternions with their first clearly non-zero
  component positive (w >= 0, and when w is 0 the next one), principal inertia frames with the
  moments sorted ascending, right-handed, each of the first two axes with its first clearly
  non-zero component positive.
- **Printing** rounds to :data:`SIGNIFICANT_DIGITS` significant digits and writes magnitudes
  below :data:`ZERO_BELOW` as 0. Why 10 is safe: the spec's inputs carry at most 9 significant
  digits (CAD exports: 6-9; ``0.7071067811865476`` is 1/sqrt(2) and is normalised anyway), so no
  input loses a digit and a derived number is off by at most 5e-11 of itself (a rotation by
  ~1e-10 rad, a position by ~1e-10 m: far below anything the physics or the tests resolve). A
  machine-dependent difference of a few ulps (~4e-16 relative) changes the printed text only
  when the value lies within those ulps of a rounding boundary at the 10th digit: a chance of
  ~1e-6 per trigonometric value, and the arithmetic values above do not differ at all.
  ``tests/python/model/test_model.py`` regenerates under another BLAS kernel, numpy without its
  AVX dispatch, glibc without FMA, and with every input moved by one ulp, and compares bytes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from egohumanoid.model.kinematics import quat_to_matrix

#: Significant digits of every printed float (see the module docstring for why 10).
SIGNIFICANT_DIGITS = 10
#: Magnitudes below this print as 0 (a derived zero such as cos(pi/2) = 6e-17 has an arbitrary sign).
ZERO_BELOW = 1e-12
#: A component smaller than this in magnitude never decides a sign (ulp noise lies far below it).
SIGN_TOLERANCE = 1e-9


def num(x: float) -> str:
    """The float as printed in a generated file: 10 significant digits, no '.0', no '-0', no 1e-17."""
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"cannot print a non-finite number ({x}) into a model file")
    if abs(x) < ZERO_BELOW:
        return "0"
    return f"{x:.{SIGNIFICANT_DIGITS}g}"


def vec(v) -> str:
    return " ".join(num(x) for x in v)


def cpp_double(x: float) -> str:
    """A C++ double literal of :func:`num`'s value (always with a '.' or an exponent)."""
    s = num(x)
    return s if ("." in s or "e" in s) else s + ".0"


def _sign_fixed(v: Sequence[float]) -> list[float]:
    """``v`` or ``-v``: the one whose first component of magnitude > SIGN_TOLERANCE is positive."""
    for c in v:
        if abs(c) > SIGN_TOLERANCE:
            return [float(x) for x in v] if c > 0 else [-float(x) for x in v]
    return [float(x) for x in v]


def norm(v: Sequence[float]) -> float:
    """Euclidean norm of a short vector, the same bits on every machine (no BLAS)."""
    return math.sqrt(math.fsum(float(x) * float(x) for x in v))


def cross(a: Sequence[float], b: Sequence[float]) -> list[float]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def unit_quat(q: Sequence[float]) -> tuple[float, float, float, float]:
    """The canonical unit quaternion (w, x, y, z) of ``q``: normalised, first clear component > 0."""
    n = norm(q)
    if not (len(q) == 4 and math.isfinite(n) and n > 1e-9):
        raise ValueError(f"a quaternion needs 4 finite numbers, not all zero; got {list(q)}")
    return tuple(_sign_fixed([float(c) / n for c in q]))  # type: ignore[return-value]


def matrix_to_quat(R) -> tuple[float, float, float, float]:
    """Canonical unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method, plain floats)."""
    m = [[float(R[i][j]) for j in range(3)] for i in range(3)]
    tr = m[0][0] + m[1][1] + m[2][2]
    k = max(range(4), key=lambda i: (tr, m[0][0], m[1][1], m[2][2])[i])
    if k == 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [s / 4, (m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s]
    elif k == 1:
        s = 2.0 * math.sqrt(1.0 + m[0][0] - m[1][1] - m[2][2])
        q = [(m[2][1] - m[1][2]) / s, s / 4, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s]
    elif k == 2:
        s = 2.0 * math.sqrt(1.0 - m[0][0] + m[1][1] - m[2][2])
        q = [(m[0][2] - m[2][0]) / s, (m[0][1] + m[1][0]) / s, s / 4, (m[1][2] + m[2][1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 - m[0][0] - m[1][1] + m[2][2])
        q = [(m[1][0] - m[0][1]) / s, (m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, s / 4]
    return unit_quat(q)


def matrix_to_rpy(R) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (fixed axes x, y, z: R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation matrix.

    At pitch = +-90 deg (gimbal lock) yaw is set to 0 and roll carries the rest.
    """
    m = [[float(R[i][j]) for j in range(3)] for i in range(3)]
    cp = math.hypot(m[0][0], m[1][0])
    pitch = math.atan2(-m[2][0], cp)
    if cp > 1e-9:
        roll = math.atan2(m[2][1], m[2][2])
        yaw = math.atan2(m[1][0], m[0][0])
    else:
        roll = math.atan2(-m[1][2], m[1][1])
        yaw = 0.0
    return (roll + 0.0, pitch + 0.0, yaw + 0.0)


def canonical_inertial(
    diaginertia: Sequence[float], quat: Sequence[float]
) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """The one (principal moments, principal frame) of an inertia given by moments and a frame.

    An inertia tensor ``R diag(d) R^T`` has many (d, R): the axes in any order, any two flipped.
    Canonical: moments ascending (moments that print the same are equal and keep their given
    order, so a symmetric body keeps the frame it was given, even when one of them is an ulp off), axes permuted with them, each of the first two axes with its
    first clearly non-zero component positive, the third their cross product (right-handed),
    then the canonical quaternion of that frame. The tensor itself is unchanged.
    """
    d = [float(x) for x in diaginertia]
    R = quat_to_matrix(unit_quat(quat))
    order = sorted(range(3), key=lambda i: float(num(d[i])))  # stable: ties keep the given order
    e1 = _sign_fixed([R[r][order[0]] for r in range(3)])
    e2 = _sign_fixed([R[r][order[1]] for r in range(3)])
    e3 = cross(e1, e2)
    frame = [[e1[r], e2[r], e3[r]] for r in range(3)]
    return (d[order[0]], d[order[1]], d[order[2]]), matrix_to_quat(frame)


def segment_frame(fromto: Sequence[float]) -> tuple[list[float], np.ndarray, float]:
    """Centre, rotation (z along the segment) and length of a fromto segment (plain floats)."""
    a = [float(x) for x in fromto[:3]]
    b = [float(x) for x in fromto[3:]]
    d = [b[i] - a[i] for i in range(3)]
    length = norm(d)
    z = [c / length for c in d]
    helper = [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0]
    x = cross(helper, z)
    nx = norm(x)
    x = [c / nx for c in x]
    y = cross(z, x)
    centre = [(a[i] + b[i]) / 2 for i in range(3)]
    return centre, np.array([[x[r], y[r], z[r]] for r in range(3)]), length
