"""Robot episodes in the official EgoHumanoid release's HDF5 layout (what its teleoperation data
exporter, ``data_collection/robot_data/teleop/run_g1_data_exporter.py``, writes: one
``episode_<i>.hdf5`` per episode, sampled at the exporter's rate, 20 Hz by default).

Datasets (all at the file's root, gzip, one row per exporter tick):

=============================  ==========  =====================================================
``timestamp``                  (N,) f8     PC wall clock when the row was taken (``time.time()``) [s]
``observation_state``          (N, J) f8   measured joint positions [rad], order ``attrs['joint_names']``
``observation_eef_state``      (N, 14) f8  measured wrist poses: left ``x y z qw qx qy qz``, then right;
                                           positions [m] and scalar-first quaternions in the robot's
                                           pelvis frame (the frame the release's replay hands to its IK)
``action``                     (N, J) f8   commanded joint positions [rad]
``action_eef``                 (N, 14) f8  commanded wrist poses, as ``observation_eef_state``
``teleop_navigate_command``    (N, 3) f8   commanded base velocity ``vx vy yaw_rate`` [m/s, m/s, rad/s];
                                           discrete in the release (vx -0.1/0/0.2, vy -0.2/0/0.2,
                                           yaw -0.3/0/0.3: the paper's 3 bins per axis)
``teleop_base_height_command`` (N, 1) f8   commanded pelvis height [m] (0.74 standing)
``hand_status``                (N, 2) i4   trigger pressed (grasp closed), left then right, 0 / 1
=============================  ==========  =====================================================

Attributes: ``episode_index``, ``num_frames``, ``start_time``, ``end_time``, ``duration`` [s],
``task_prompt``, ``robot_id``, ``fps``, ``creation_time``, ``joint_names``. The head camera is not in
the exporter's file (the release records it apart, a ZED SVO per episode); its merge step
(``data_alignment/robot_data_process/merge_data.py``) adds ``observation_image_left`` /
``_right`` (N,) variable-length uint8: one JPEG per row, encoded by ``cv2.imencode`` from an RGB
array, so ``cv2.imdecode`` gives RGB back (:func:`read_robot_hdf5_frames`; the release's LeRobot
converter swaps the channels once more after decoding, which gives BGR). Frames are taken from there
when present, else from an ``<stem>.mp4`` with ``.timestamps.txt`` (ns, this file's clock) beside it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: The datasets :func:`read_robot_hdf5` needs (``action*`` and ``observation_state`` are optional).
REQUIRED = (
    "timestamp",
    "observation_eef_state",
    "teleop_navigate_command",
    "teleop_base_height_command",
    "hand_status",
)


IMAGE_DATASETS = ("observation_image_left", "observation_image_right")


class RobotHdf5Error(ValueError):
    """The file is not a usable official robot episode; the message says what is wrong."""


def is_official_robot_hdf5(path: str | Path) -> bool:
    """True when ``path`` is an HDF5 file holding the official robot layout's key datasets."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            return "observation_eef_state" in f and "teleop_navigate_command" in f
    except OSError:
        return False


@dataclass
class OfficialRobotEpisode:
    path: str
    t_s: np.ndarray  # (N,) [s], strictly increasing
    eef: np.ndarray  # (N, 2, 7) measured wrist poses in the pelvis frame: x y z qw qx qy qz
    eef_cmd: np.ndarray | None  # (N, 2, 7) commanded, same format
    navigate: np.ndarray  # (N, 3) vx [m/s], vy [m/s], yaw rate [rad/s]
    base_height: np.ndarray  # (N,) [m]
    hand_status: np.ndarray  # (N, 2) 0 / 1
    q: np.ndarray | None  # (N, J) [rad]
    joint_names: list
    attrs: dict
    dropped_samples: int = 0
    image_rows: np.ndarray | None = None  # rows of observation_image_left kept (one per t_s), when present


def read_robot_hdf5(path: str | Path) -> OfficialRobotEpisode:
    import h5py

    path = str(path)
    if not Path(path).is_file():
        raise RobotHdf5Error(f"{path}: file not found")
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise RobotHdf5Error(f"{path}: not a readable HDF5 file ({e})") from e
    with f:
        missing = [k for k in REQUIRED if k not in f]
        if missing:
            raise RobotHdf5Error(
                f"{path}: missing dataset(s) {missing} of the official robot layout; present: {sorted(f)}"
            )
        d = {
            k: np.asarray(f[k][()])
            for k in f
            if isinstance(f[k], h5py.Dataset) and f[k].dtype.kind in "biuf" and k not in IMAGE_DATASETS
        }
        n_images = len(f["observation_image_left"]) if "observation_image_left" in f else None
        attrs = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in f.attrs.items()}
    n = len(d["timestamp"])
    t = d["timestamp"].astype(np.float64).reshape(-1)
    shapes = {
        "observation_eef_state": (n, 14),
        "teleop_navigate_command": (n, 3),
        "hand_status": (n, 2),
    }
    for k, s in shapes.items():
        if d[k].shape != s:
            raise RobotHdf5Error(f"{path}: {k} has shape {d[k].shape}, expected {s}")
    h = d["teleop_base_height_command"].reshape(n, -1)
    if h.shape[1] != 1:
        raise RobotHdf5Error(
            f"{path}: teleop_base_height_command has shape {d['teleop_base_height_command'].shape}, expected ({n}, 1)"
        )
    if n < 2:
        raise RobotHdf5Error(f"{path}: {n} row(s); an episode needs at least 2")
    for k in ("timestamp", "observation_eef_state", "teleop_navigate_command"):
        if not np.all(np.isfinite(d[k])):
            bad = int(np.flatnonzero(~np.all(np.isfinite(d[k].reshape(n, -1)), axis=1))[0])
            raise RobotHdf5Error(f"{path}: {k} is not finite (first at row {bad})")
    step = np.median(np.diff(t))
    if not 1e-3 < step < 1.0:
        raise RobotHdf5Error(f"{path}: timestamp's median step is {step:g}; expected seconds (time.time()) at ~20 Hz")
    keep = np.concatenate([[True], t[1:] > np.maximum.accumulate(t)[:-1]])
    eef = d["observation_eef_state"].reshape(n, 2, 7)[keep]
    norms = np.linalg.norm(eef[..., 3:], axis=-1)
    if np.any(np.abs(norms - 1.0) > 0.05):
        i = int(np.flatnonzero(np.any(np.abs(norms - 1.0) > 0.05, axis=1))[0])
        raise RobotHdf5Error(
            f"{path}: observation_eef_state row {i} has a quaternion of norm {norms[i][np.argmax(np.abs(norms[i] - 1.0))]:.3f} (qw qx qy qz expected)"
        )
    cmd = d["action_eef"].reshape(n, 2, 7)[keep] if "action_eef" in d and d["action_eef"].shape == (n, 14) else None
    q = d["observation_state"][keep] if "observation_state" in d else None
    return OfficialRobotEpisode(
        path=path,
        t_s=t[keep],
        eef=eef,
        eef_cmd=cmd,
        navigate=d["teleop_navigate_command"][keep].astype(np.float64),
        base_height=h[keep, 0].astype(np.float64),
        hand_status=d["hand_status"][keep].astype(np.float64),
        q=q,
        joint_names=list(attrs.get("joint_names", [])),
        attrs=attrs,
        dropped_samples=int(n - keep.sum()),
        image_rows=np.flatnonzero(keep) if n_images == n else None,
    )


def read_robot_hdf5_frames(path: str | Path, rows) -> list[np.ndarray]:
    """RGB uint8 frames of ``observation_image_left`` at file ``rows``."""
    import cv2
    import h5py

    out = []
    with h5py.File(path, "r") as f:
        ds = f["observation_image_left"]
        for r in rows:
            img = cv2.imdecode(np.asarray(ds[int(r)], np.uint8), cv2.IMREAD_COLOR)
            if img is None:
                raise RobotHdf5Error(f"{path}: observation_image_left row {int(r)} is not a decodable JPEG")
            out.append(img)
    return out


def write_robot_hdf5(
    path: str | Path,
    t_s: np.ndarray,
    eef: np.ndarray,
    navigate: np.ndarray,
    base_height: np.ndarray,
    hand_status: np.ndarray,
    q: np.ndarray | None = None,
    eef_cmd: np.ndarray | None = None,
    q_cmd: np.ndarray | None = None,
    joint_names: list | None = None,
    task_prompt: str = "",
    robot_id: str = "sim",
    fps: int = 20,
    episode_index: int = 0,
    images: list | None = None,
) -> None:
    """Write an episode in the official layout (arrays as :class:`OfficialRobotEpisode` holds them)."""
    import h5py

    n = len(t_s)
    eef = np.asarray(eef, np.float64).reshape(n, 14)
    q = np.zeros((n, len(joint_names or []))) if q is None else np.asarray(q, np.float64)
    with h5py.File(path, "w") as f:
        kw = {"compression": "gzip"}
        f.create_dataset("timestamp", data=np.asarray(t_s, np.float64), **kw)
        f.create_dataset("observation_state", data=q, **kw)
        f.create_dataset("observation_eef_state", data=eef, **kw)
        f.create_dataset("action", data=q if q_cmd is None else np.asarray(q_cmd, np.float64), **kw)
        f.create_dataset(
            "action_eef", data=eef if eef_cmd is None else np.asarray(eef_cmd, np.float64).reshape(n, 14), **kw
        )
        f.create_dataset("teleop_navigate_command", data=np.asarray(navigate, np.float64), **kw)
        f.create_dataset("teleop_base_height_command", data=np.asarray(base_height, np.float64).reshape(n, 1), **kw)
        f.create_dataset("hand_status", data=np.asarray(hand_status, np.int32), **kw)
        f.attrs.update(
            {
                "episode_index": episode_index,
                "num_frames": n,
                "start_time": float(t_s[0]),
                "end_time": float(t_s[-1]),
                "duration": float(t_s[-1] - t_s[0]),
                "task_prompt": task_prompt,
                "robot_id": robot_id,
                "fps": fps,
            }
        )
        if joint_names:
            f.attrs["joint_names"] = list(joint_names)
        if images is not None:  # as the release's merge step stores them (RGB arrays through cv2.imencode)
            import cv2

            ds = f.create_dataset("observation_image_left", shape=(n,), dtype=h5py.special_dtype(vlen=np.uint8))
            for k, img in enumerate(images):
                ds[k] = np.frombuffer(cv2.imencode(".jpg", np.asarray(img, np.uint8))[1].tobytes(), np.uint8)
