"""Human episodes in the official release's HDF5 format, read with convention guards.

File layout (gzip datasets, about 100 Hz; every pose row is ``x y z qx qy qz qw``, scalar-last):
``body_pose`` (N, 24, 7), ``left_hand_pose`` / ``right_hand_pose`` (N, 26, 7),
``left_controller_pose`` / ``right_controller_pose`` (N, 7), ``left_hand_active`` /
``right_hand_active`` (N,), ``local_timestamps_ns`` (N,). Poses are in PICO's y-up headset world.

:func:`read_human_hdf5` returns a :class:`HumanRecording` in the project's conventions: seconds,
a z-up world (x forward, y left), quaternions w x y z. Each conversion is a named constant here
and has its own test (tests/python/formats/test_formats_conventions.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

#: PICO body tracking joint order (SMPL-like), index = position in ``body_pose``.
BODY_JOINTS: tuple[str, ...] = (
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hand",
    "right_hand",
)
BODY = {name: i for i, name in enumerate(BODY_JOINTS)}

#: OpenXR XR_EXT_hand_tracking joint order (26), index = position in ``*_hand_pose``.
HAND_JOINTS: tuple[str, ...] = (
    "palm",
    "wrist",
    "thumb_metacarpal",
    "thumb_proximal",
    "thumb_distal",
    "thumb_tip",
    "index_metacarpal",
    "index_proximal",
    "index_intermediate",
    "index_distal",
    "index_tip",
    "middle_metacarpal",
    "middle_proximal",
    "middle_intermediate",
    "middle_distal",
    "middle_tip",
    "ring_metacarpal",
    "ring_proximal",
    "ring_intermediate",
    "ring_distal",
    "ring_tip",
    "little_metacarpal",
    "little_proximal",
    "little_intermediate",
    "little_distal",
    "little_tip",
)
HAND = {name: i for i, name in enumerate(HAND_JOINTS)}
#: Joints of each finger's polyline, from the metacarpal to the tip.
FINGERS: dict[str, tuple[int, ...]] = {
    "thumb": (2, 3, 4, 5),
    "index": (6, 7, 8, 9, 10),
    "middle": (11, 12, 13, 14, 15),
    "ring": (16, 17, 18, 19, 20),
    "little": (21, 22, 23, 24, 25),
}

#: Rotation taking PICO's y-up headset world (x right, y up, -z forward) to the robot world
#: (x forward, y left, z up): p_robot = Y_UP_TO_Z_UP @ p_pico.
Y_UP_TO_Z_UP = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])

DATASETS = (
    "body_pose",
    "left_hand_pose",
    "right_hand_pose",
    "left_controller_pose",
    "right_controller_pose",
    "left_hand_active",
    "right_hand_active",
    "local_timestamps_ns",
)
_TIME_UNITS = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}


class HumanFormatError(ValueError):
    """The file does not follow the official format; the message says what is wrong."""


@dataclass
class HumanRecording:
    """One human episode in project conventions (z-up world [m], seconds, quaternions w x y z)."""

    path: str
    t_s: np.ndarray  # (N,) timestamps [s], strictly increasing, recording clock
    t0_ns: int  # first raw timestamp [ns], for lining up the video
    body_pos: np.ndarray  # (N, 24, 3) [m]
    body_quat: np.ndarray  # (N, 24, 4) w x y z (tracker axes: device-specific, not used for frames)
    hand_pos: np.ndarray  # (N, 2, 26, 3) [m], left then right; NaN where tracking was lost
    hand_valid: np.ndarray  # (N, 2) bool: active flag set and all joints finite
    controller_pose: np.ndarray  # (N, 2, 7) x y z qw qx qy qz
    dropped_samples: int = 0  # duplicate / out-of-order timestamps removed
    body_lost_samples: int = 0  # samples removed because body tracking was lost (NaN or collapsed rows)


def pose_row_to_matrix(row) -> np.ndarray:
    """One SDK pose row ``x y z qx qy qz qw`` (y-up tracking world) -> a 4x4 pose in the z-up world
    (x forward, y left, z up). Both the position and the device's axes are re-expressed
    (``C @ R @ C.T``, C = ``Y_UP_TO_Z_UP``), as XRoboToolkit's teleop sample does, so a device held
    level and pointing forward has x forward and z up (the PICO SDK's and the official recorder's
    rows: capture/conventions.py). Raises ValueError on a zero, non-finite or non-unit quaternion (a
    lost device)."""
    r = np.asarray(row, dtype=np.float64).reshape(-1)
    if r.shape != (7,):
        raise ValueError(f"a pose row has 7 values (x y z qx qy qz qw), got {r.shape}")
    if not np.all(np.isfinite(r)):
        raise ValueError(f"pose row is not finite: {r.tolist()}")
    n = float(np.linalg.norm(r[3:]))
    if abs(n - 1.0) > 0.05:
        raise ValueError(f"pose row's quaternion has norm {n:.3f} (a lost device reads as zeros)")
    C = Y_UP_TO_Z_UP
    T = np.eye(4)
    T[:3, :3] = C @ Rotation.from_quat(r[3:] / n).as_matrix() @ C.T
    T[:3, 3] = C @ r[:3]
    return T


def quat_xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    """Scalar-last (file) -> scalar-first (project)."""
    q = np.asarray(q)
    return np.concatenate([q[..., 3:4], q[..., 0:3]], axis=-1)


def quat_wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q)
    return np.concatenate([q[..., 1:4], q[..., 0:1]], axis=-1)


_Q_C = Rotation.from_matrix(Y_UP_TO_Z_UP).as_quat(scalar_first=True)  # w x y z of the world change


def poses_y_up_to_z_up(rows: np.ndarray, orientation: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """(..., 7) file rows ``x y z qx qy qz qw`` (y-up) -> positions (..., 3) and quaternions w x y z (z-up).

    A pose's orientation R (the tracker's axes in the y-up world) becomes Y_UP_TO_Z_UP @ R, i.e. the
    quaternion q_C * q (vectorised Hamilton product). Rows with a zero or non-finite quaternion give NaN.
    """
    rows = np.asarray(rows, dtype=np.float64)
    pos = rows[..., :3] @ Y_UP_TO_Z_UP.T
    if not orientation:
        return pos, None
    v2, w2 = rows[..., 3:6], rows[..., 6:7]
    norm = np.sqrt(np.sum(rows[..., 3:7] ** 2, axis=-1, keepdims=True))
    w1, v1 = _Q_C[0], _Q_C[1:]
    w = w1 * w2 - v2 @ v1[:, None]
    v = w1 * v2 + w2 * v1 + np.cross(np.broadcast_to(v1, v2.shape), v2)
    q = np.concatenate([w, v], axis=-1)
    ok = np.isfinite(norm) & (norm > 1e-9)
    with np.errstate(invalid="ignore", divide="ignore"):
        q = np.where(ok, q / np.where(ok, norm, 1.0), np.nan)
    return pos, q


#: A backward step of the clock larger than this is an error (a clock reset or two files
#: concatenated), not the small reordering real logs have (those samples are dropped) [s].
MAX_BACKWARD_S = 0.1


def _check_time(raw: np.ndarray, unit: str, path: str) -> np.ndarray:
    if unit not in _TIME_UNITS:
        raise HumanFormatError(f"{path}: unknown timestamp unit '{unit}' (use one of {list(_TIME_UNITS)})")
    t = raw.astype(np.float64)
    if len(t) < 2:
        raise HumanFormatError(f"{path}: needs at least 2 samples, local_timestamps_ns has {len(t)}")
    if not np.all(np.isfinite(t)):
        bad = int(np.flatnonzero(~np.isfinite(t))[0])
        raise HumanFormatError(f"{path}: local_timestamps_ns is not finite (first at sample {bad})")
    steps = np.diff(t)
    if not np.any(steps > 0):
        raise HumanFormatError(f"{path}: local_timestamps_ns never increases (all {len(t)} samples at {t[0]:g})")
    back = int(np.sum(steps < 0))
    if back > max(2, 0.01 * len(steps)):
        raise HumanFormatError(
            f"{path}: local_timestamps_ns is not monotonic ({back} of {len(steps)} steps go backwards); "
            f"the samples must be stored in time order"
        )
    median = float(np.median(steps[steps > 0]))
    rate = 1.0 / (median * _TIME_UNITS[unit])
    if not 20.0 <= rate <= 1000.0:
        guess = next((u for u, s in _TIME_UNITS.items() if 20.0 <= 1.0 / (median * s) <= 1000.0), None)
        hint = (
            (f"; the step looks like '{guess}': pass timestamp_unit='{guess}' (CLI: --timestamp-unit {guess})")
            if guess
            else ""
        )
        raise HumanFormatError(
            f"{path}: local_timestamps_ns has a median step of {median:g}, i.e. {rate:.3g} Hz if the unit is "
            f"'{unit}' (expected about 100 Hz){hint}"
        )
    t = t * _TIME_UNITS[unit]
    drop = np.maximum.accumulate(t)[:-1] - t[1:]
    if np.any(drop > MAX_BACKWARD_S):
        j = int(np.argmax(drop > MAX_BACKWARD_S)) + 1
        raise HumanFormatError(
            f"{path}: local_timestamps_ns jumps back by {drop[j - 1]:.3g} s at sample {j} (a clock reset or "
            f"concatenated recordings?); split the file there or fix the timestamps"
        )
    return t


#: A body_pose row whose joints all lie within this of each other is a tracking loss [m].
BODY_MIN_EXTENT_M = 0.05
#: Share of samples with body tracking an episode needs.
MIN_BODY_SHARE = 0.5

_NUMERIC = {
    "body_pose": "f",
    "left_hand_pose": "f",
    "right_hand_pose": "f",
    "left_controller_pose": "f",
    "right_controller_pose": "f",
    "left_hand_active": "biuf",
    "right_hand_active": "biuf",
    "local_timestamps_ns": "iuf",
}


def read_human_hdf5(path: str | Path, timestamp_unit: str = "ns", check_up_axis: bool = True) -> HumanRecording:
    """Read and validate one episode. Raises :class:`HumanFormatError` with what to fix."""
    import h5py

    path = str(path)
    if not Path(path).exists():
        raise HumanFormatError(f"{path}: file not found")
    if Path(path).is_file() and Path(path).stat().st_size == 0:
        raise HumanFormatError(f"{path}: empty file (0 bytes)")
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise HumanFormatError(f"{path}: not a readable HDF5 file ({e})") from e
    with f:
        missing = [d for d in DATASETS if d not in f]
        if missing:
            groups = [k for k in f if isinstance(f[k], h5py.Group)]
            hint = f" (the datasets must be at the file's root; groups found: {groups})" if groups else ""
            raise HumanFormatError(f"{path}: missing dataset(s) {missing}; present: {sorted(f.keys())}{hint}")
        data = {}
        for d in DATASETS:
            if not isinstance(f[d], h5py.Dataset):
                raise HumanFormatError(f"{path}: '{d}' is a {type(f[d]).__name__}, expected a dataset")
            try:
                data[d] = f[d][()]
            except (OSError, ValueError) as e:  # truncated / corrupt chunks
                raise HumanFormatError(f"{path}: dataset '{d}' cannot be read, the file is damaged ({e})") from e
            if np.asarray(data[d]).dtype.kind not in _NUMERIC[d]:
                raise HumanFormatError(
                    f"{path}: {d} has dtype {np.asarray(data[d]).dtype}, expected a numeric "
                    f"({'float' if _NUMERIC[d] == 'f' else 'integer, bool or float'}) array"
                )
    for d in ("local_timestamps_ns", "left_hand_active", "right_hand_active"):
        a = np.asarray(data[d])
        if a.ndim == 2 and a.shape[1] == 1:  # (N, 1) columns, as some writers store them
            data[d] = a[:, 0]
        elif a.ndim == 0:
            raise HumanFormatError(f"{path}: {d} is a scalar, expected one value per sample")
    n = len(data["local_timestamps_ns"])
    shapes = {
        "body_pose": (n, 24, 7),
        "left_hand_pose": (n, 26, 7),
        "right_hand_pose": (n, 26, 7),
        "left_controller_pose": (n, 7),
        "right_controller_pose": (n, 7),
        "left_hand_active": (n,),
        "right_hand_active": (n,),
    }
    for d, shape in shapes.items():
        if data[d].shape != shape:
            raise HumanFormatError(f"{path}: {d} has shape {data[d].shape}, expected {shape}")
    raw_t = np.asarray(data["local_timestamps_ns"])
    t = _check_time(raw_t, timestamp_unit, path)
    # Keep strictly increasing samples only (duplicates and reordering happen in real logs).
    keep = np.ones(n, dtype=bool)
    keep[1:] = t[1:] > np.maximum.accumulate(t)[:-1]
    dropped = int(n - keep.sum())
    if keep.sum() < 2:
        raise HumanFormatError(f"{path}: fewer than 2 increasing timestamps")

    # Body tracking loss (non-finite rows, or all joints collapsed onto one point as zero rows are):
    # those samples are removed from every stream, so the resampler bridges them and a gap longer
    # than resample.max_gap_s is flagged RECORDING_GAP. Mostly lost: the file is refused.
    bp = np.asarray(data["body_pose"][..., :3], dtype=np.float64)
    finite = np.all(np.isfinite(bp), axis=(1, 2))
    spread = np.where(finite, np.ptp(np.where(finite[:, None, None], bp, 0.0), axis=1).max(axis=1), 0.0)
    body_ok = finite & (spread > BODY_MIN_EXTENT_M)
    body_lost = int(np.sum(keep & ~body_ok))
    if np.sum(keep & body_ok) < max(2, MIN_BODY_SHARE * keep.sum()):
        first = int(np.flatnonzero(keep & ~body_ok)[0])
        raise HumanFormatError(
            f"{path}: body tracking is lost in {body_lost} of {int(keep.sum())} samples (non-finite or "
            f"collapsed body_pose rows, first at sample {first}); at least {MIN_BODY_SHARE:.0%} must be tracked"
        )
    keep &= body_ok
    body_rows = data["body_pose"][keep]
    body_pos, body_quat = poses_y_up_to_z_up(body_rows)
    if check_up_axis:
        # Head above pelvis in the converted world proves the file was y-up as the format says.
        up = np.median(body_pos[:, BODY["head"], 2] - body_pos[:, BODY["pelvis"], 2])
        if up < 0.2:
            raw_rel = np.median(body_rows[:, BODY["head"], :3] - body_rows[:, BODY["pelvis"], :3], axis=0)
            axis = "xyz"[int(np.argmax(np.abs(raw_rel)))]
            raise HumanFormatError(
                f"{path}: after the y-up -> z-up conversion the head is {up:.2f} m above the pelvis (expected "
                f"> 0.2 m); in the file the head is offset from the pelvis mostly along {axis}: the file is "
                f"probably not in PICO's y-up world"
            )
    hands = []
    valid = []
    for side in ("left", "right"):
        rows = data[f"{side}_hand_pose"][keep]
        pos, _ = poses_y_up_to_z_up(rows, orientation=False)  # frames come from positions
        finite = np.all(np.isfinite(pos), axis=(1, 2))
        # A collapsed hand (all joints within 1 cm, e.g. zero rows flagged active) is a loss too.
        extent = np.where(finite, np.ptp(np.where(finite[:, None, None], pos, 0.0), axis=1).max(axis=1), 0.0)
        ok = np.asarray(data[f"{side}_hand_active"][keep]).astype(bool) & finite & (extent > 0.01)
        pos[~ok] = np.nan
        hands.append(pos)
        valid.append(ok)
    ctrl = []
    for side in ("left", "right"):
        p, q = poses_y_up_to_z_up(data[f"{side}_controller_pose"][keep])
        ctrl.append(np.concatenate([p, q], axis=-1))
    return HumanRecording(
        path=path,
        t_s=t[keep],
        t0_ns=int(raw_t[keep][0]) if timestamp_unit == "ns" else int(round(t[keep][0] * 1e9)),
        body_pos=body_pos,
        body_quat=body_quat,
        hand_pos=np.stack(hands, axis=1),
        hand_valid=np.stack(valid, axis=1),
        controller_pose=np.stack(ctrl, axis=1),
        dropped_samples=dropped,
        body_lost_samples=body_lost,
    )


def write_human_hdf5(
    path: str | Path,
    timestamps_ns: np.ndarray,
    body_pose: np.ndarray,
    left_hand_pose: np.ndarray,
    right_hand_pose: np.ndarray,
    left_controller_pose: np.ndarray,
    right_controller_pose: np.ndarray,
    left_hand_active: np.ndarray,
    right_hand_active: np.ndarray,
) -> None:
    """Write arrays already in the file convention (y-up, x y z qx qy qz qw) as the official format."""
    import h5py

    with h5py.File(path, "w") as f:
        kw = {"compression": "gzip", "compression_opts": 4}
        f.create_dataset("local_timestamps_ns", data=np.asarray(timestamps_ns, dtype=np.int64))
        f.create_dataset("body_pose", data=np.asarray(body_pose, dtype=np.float32), **kw)
        f.create_dataset("left_hand_pose", data=np.asarray(left_hand_pose, dtype=np.float32), **kw)
        f.create_dataset("right_hand_pose", data=np.asarray(right_hand_pose, dtype=np.float32), **kw)
        f.create_dataset("left_controller_pose", data=np.asarray(left_controller_pose, dtype=np.float32), **kw)
        f.create_dataset("right_controller_pose", data=np.asarray(right_controller_pose, dtype=np.float32), **kw)
        f.create_dataset("left_hand_active", data=np.asarray(left_hand_active, dtype=np.uint8))
        f.create_dataset("right_hand_active", data=np.asarray(right_hand_active, dtype=np.uint8))
