"""Builders of outgoing LCM messages and validators of incoming ones, shared by the Python processes.

A validator returns None for a good message or ``(reason, detail)``: ``reason`` is one of
``decode``, ``size``, ``nonfinite``, ``range``, ``encoding``, ``stale`` (the keys rejection counts
are reported under), ``detail`` says what was wrong. :class:`Rejections` counts them per channel.
"""

from __future__ import annotations

import logging
import struct
from collections import defaultdict

import numpy as np

from egohumanoid import spec

log = logging.getLogger(__name__)

#: |‖base_quat‖ - 1| above this rejects a robot state: the controller's rule too
#: (cpp/src/lcm_bridge/lcm_bridge.cpp, on_state).
QUAT_NORM_TOLERANCE = 1e-3
NUM_BODY = 29
NUM_HAND = 14
#: bytes per pixel of the image encodings the camera publishes
BYTES_PER_PIXEL = {"rgb8": 3, "depth32f": 4}


class Rejections:
    """Counts rejected messages per channel and reason; logs the first few of each kind."""

    def __init__(self, logger: logging.Logger | None = None):
        self.counts: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
        self.last_error = ""
        self._log = logger or log

    def reject(self, channel: str, reason: str, detail: str) -> None:
        n = self.counts[channel][reason] + 1
        self.counts[channel][reason] = n
        self.last_error = f"{channel}: {reason}: {detail}"
        if n <= 5 or n % 1000 == 0:
            self._log.warning("rejected message #%d on %s (%s): %s", n, channel, reason, detail)

    def total(self) -> int:
        return sum(sum(v.values()) for v in self.counts.values())

    def as_dict(self) -> dict:
        return {ch: dict(v) for ch, v in self.counts.items()}


def decode(msg_type, data: bytes):
    """``(message, None)`` or ``(None, ("decode", why))``."""
    try:
        return msg_type.decode(data), None
    except Exception as e:  # noqa: BLE001 - any decode failure is a malformed message
        return None, ("decode", f"not a {msg_type.__name__} of the expected size/type ({e})")


def check_unit_quaternion(q, what: str = "base_quat"):
    """A (w x y z) quaternion whose norm is 1 within QUAT_NORM_TOLERANCE."""
    qn = float(np.linalg.norm(np.asarray(q, dtype=float)))
    if not abs(qn - 1.0) <= QUAT_NORM_TOLERANCE:
        return "range", f"{what} {list(q)} is not a unit quaternion (w x y z; norm {qn:.6g})"
    return None


def check_robot_state(m):
    """A robot_state_t with finite joints and base pose, a unit base quaternion and a timestamp > 0."""
    vals = np.concatenate([m.q, m.hand_q, m.base_pos, m.base_quat]).astype(float)
    if not np.all(np.isfinite(vals)):
        return "nonfinite", "joint positions or base pose non-finite"
    bad = check_unit_quaternion(m.base_quat)
    if bad:
        return bad
    if m.timestamp_us <= 0:
        return "range", f"timestamp_us {m.timestamp_us} must be > 0"
    return None


#: The array fields of a joint_command_t.
JOINT_COMMAND_ARRAYS = ("q", "dq", "kp", "kd", "hand_q", "hand_kp", "hand_kd")
_JOINT_SHAPES = [(NUM_HAND,) if k.startswith("hand") else (NUM_BODY,) for k in JOINT_COMMAND_ARRAYS]


def joint_command_arrays(m):
    """The arrays of a joint_command_t as float vectors, checked for size and finiteness:
    ``(arrays, None)`` or ``(None, problem)``."""
    arrays = {k: np.asarray(getattr(m, k), dtype=float) for k in JOINT_COMMAND_ARRAYS}
    bad = check_joint_command_arrays(arrays)
    return (arrays, None) if bad is None else (None, bad)


def check_joint_command_arrays(arrays: dict):
    """None when each of a joint command's float arrays has its size and only finite values, else the problem."""
    vals = [arrays[k] for k in JOINT_COMMAND_ARRAYS]
    if [v.shape for v in vals] == _JOINT_SHAPES and np.isfinite(np.concatenate(vals)).all():
        return None  # one check of the whole command; a problem is named below
    for k in JOINT_COMMAND_ARRAYS:
        v = arrays[k]
        want = NUM_HAND if k.startswith("hand") else NUM_BODY
        if v.shape != (want,):
            return "size", f"{k} has {v.size} entries, expected {want}"
        if not np.isfinite(v).all():
            return "nonfinite", f"{k} has a non-finite value"
    return None


def check_image(m, encoding: str, width: int = 0, height: int = 0):
    """A camera_image_t with ``encoding``, of ``width`` x ``height`` (0: any) and as many data bytes
    as its size needs."""
    if m.encoding != encoding:
        return "encoding", f"encoding '{m.encoding}', expected '{encoding}'"
    if m.width <= 0 or m.height <= 0 or (width and m.width != width) or (height and m.height != height):
        return "size", f"{m.width}x{m.height}, expected {width}x{height}"
    need = m.width * m.height * BYTES_PER_PIXEL[encoding]
    if m.size != need or len(m.data) != m.size:
        return "size", (
            f"{len(m.data)} data bytes (size {m.size}) for a {m.width}x{m.height} {encoding} image; expected {need}"
        )
    return None


def image_array(m) -> np.ndarray:
    """The pixels of a checked camera_image_t: (H, W, 3) uint8 for rgb8, (H, W) float32 [m] for depth32f."""
    if m.encoding == "rgb8":
        return np.frombuffer(bytes(m.data), dtype=np.uint8).reshape(m.height, m.width, 3)
    if m.encoding == "depth32f":
        return np.frombuffer(bytes(m.data), dtype="<f4").reshape(m.height, m.width)
    raise ValueError(f"image encoding '{m.encoding}' is not one of {sorted(BYTES_PER_PIXEL)}")


def image_message(ts_us: int, seq: int, pixels: np.ndarray, encoding: str, fx: float, fy: float, cx: float, cy: float):
    """An egolcm.camera_image_t from (H, W, 3) uint8 (rgb8) or (H, W) depth [m] (depth32f)."""
    from egolcm import camera_image_t

    if encoding not in BYTES_PER_PIXEL:
        raise ValueError(f"image encoding '{encoding}' is not one of {sorted(BYTES_PER_PIXEL)}")
    m = camera_image_t()
    m.timestamp_us, m.seq = int(ts_us), int(seq)
    m.height, m.width = pixels.shape[:2]
    m.encoding = encoding
    m.fx, m.fy, m.cx, m.cy = fx, fy, cx, cy
    raw = np.ascontiguousarray(pixels).astype("<f4" if encoding == "depth32f" else np.uint8).tobytes()
    m.size, m.data = len(raw), raw
    return m


def chunk_message(
    actions: np.ndarray,
    seq: int,
    obs_timestamp_us: int,
    publish_timestamp_us: int | None = None,
    step_period_s: float = spec.STEP_PERIOD_S,
    policy: str = "",
    inference_ms: float = 0.0,
):
    """An egolcm.action_chunk_t from a (T, 18) array (not validated: the controller does that)."""
    from egolcm import action_chunk_t

    a = np.asarray(actions, dtype=np.float32)
    if a.ndim != 2:
        raise ValueError(f"actions must be 2-D (T, {spec.ACTION_DIM}), got shape {a.shape}")
    m = action_chunk_t()
    m.seq = int(seq)
    m.obs_timestamp_us = int(obs_timestamp_us)
    m.publish_timestamp_us = int(publish_timestamp_us if publish_timestamp_us is not None else obs_timestamp_us)
    m.step_period_s = float(step_period_s)
    m.num_steps, m.action_dim = a.shape
    m.actions = a.tolist()
    m.inference_ms = float(inference_ms)
    m.policy = policy
    return m


#: Byte offset of action_chunk_t.publish_timestamp_us in an encoded chunk: the 8-byte type hash, then
#: seq and obs_timestamp_us (int64 each, big-endian), then publish_timestamp_us.
CHUNK_PUBLISH_STAMP_OFFSET = 24


def encode_chunk_at_send(msg, clock_us) -> bytes:
    """Encode an action_chunk_t and stamp ``publish_timestamp_us`` with ``clock_us()`` read after the
    encode, so the controller's chunk latency measures the transport, not Python's encoding (about
    0.1 ms for 50 x 18 floats)."""
    data = msg.encode()
    off = CHUNK_PUBLISH_STAMP_OFFSET
    return data[:off] + struct.pack(">q", int(clock_us())) + data[off + 8 :]


def state_message(
    t_us: int,
    q=None,
    hand_q=None,
    base_pos=(0.0, 0.0, 0.75),
    base_quat=(1.0, 0.0, 0.0, 0.0),
    seq: int = 0,
    dq=None,
    tau=None,
    hand_dq=None,
    base_lin_vel=(0.0, 0.0, 0.0),
    base_ang_vel=(0.0, 0.0, 0.0),
    out=None,
):
    """An egolcm.robot_state_t (zeros where not given); ``out``: a message to fill instead of a new one."""

    def vec(v, n):
        if v is None:
            return [0.0] * n
        if isinstance(v, np.ndarray) and v.dtype == np.float64:
            return v.tolist()  # the sim's 500 Hz path: no copy
        return np.asarray(v, dtype=float).tolist()

    if out is None:
        from egolcm import robot_state_t

        out = robot_state_t()
    m = out
    m.timestamp_us = int(t_us)
    m.seq = int(seq)
    m.q, m.dq, m.tau = vec(q, NUM_BODY), vec(dq, NUM_BODY), vec(tau, NUM_BODY)
    m.hand_q, m.hand_dq = vec(hand_q, NUM_HAND), vec(hand_dq, NUM_HAND)
    m.base_pos, m.base_quat = vec(base_pos, 3), vec(base_quat, 4)
    m.base_lin_vel, m.base_ang_vel = vec(base_lin_vel, 3), vec(base_ang_vel, 3)
    return m
