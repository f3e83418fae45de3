"""A simulated PICO headset serving ``xrobotoolkit_sdk``'s calls (capture/source.py ``XrSource``)
from a recorded stream: an episode in the official HDF5 layout, or the project's synthetic human
(formats/synthetic.py) generated on the fly.

It reproduces what the real binding does (capture/conventions.py): the stream's own sample rate
(~100 Hz, jittered) with a transport latency, so a poller sees each sample late and, polling faster
than the stream, the same sample twice; the headset's clock offset from the PC's (and a drift);
zero-filled values while the service or device is dropped, with the timestamps frozen;
``is_body_data_available()`` true from the first body sample on, whatever follows; a stream that
has ended keeps serving its last sample (stale: its timestamp no longer advances). Lost hands in
the file (NaN or zero rows, active flag 0) are served as zeros with the flag 0, as the binding does.

Time comes from an injected clock (:class:`VirtualClock` in tests and ``--clock virtual``,
:class:`WallClock` live), so a take is deterministic. Controller inputs (sticks, buttons, triggers,
grips, poses) can be scripted with ``controls(t_s) -> dict`` for teleoperation tests.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from egohumanoid.capture.conventions import BODY, Y_UP_TO_Z_UP


class VirtualClock:
    """PC clock [ns] that moves only when slept on: lock-step takes, deterministic tests."""

    def __init__(self, start_ns: int = 1_000_000_000_000):
        self.t_ns = int(start_ns)

    def __call__(self) -> int:
        return self.t_ns

    def sleep(self, seconds: float) -> None:
        self.t_ns += max(int(round(seconds * 1e9)), 1)


class WallClock:
    """The PC's real clock (``time.time_ns``, as the official recorder stamps rows)."""

    def __call__(self) -> int:
        return time.time_ns()

    def sleep(self, seconds: float) -> None:
        time.sleep(max(seconds, 0.0))


@dataclass
class SimStream:
    """A headset stream in the SDK's convention (rows ``x y z qx qy qz qw``, y-up world)."""

    t_rel_s: np.ndarray  # (N,) sample times from the stream's start [s], strictly increasing
    body: np.ndarray  # (N, 24, 7)
    hands: np.ndarray  # (N, 2, 26, 7)
    hand_active: np.ndarray  # (N, 2) tracking quality
    controllers: np.ndarray  # (N, 2, 7)
    headset: np.ndarray  # (N, 7)
    source_t0_ns: int = 0  # the file's first timestamp (for comparing with the file) [ns]
    path: str = ""

    def __post_init__(self):
        n = len(self.t_rel_s)
        if n < 2 or np.any(np.diff(self.t_rel_s) <= 0):
            raise ValueError("a SimStream needs >= 2 samples with strictly increasing times")
        for name, shape in (
            ("body", (n, 24, 7)),
            ("hands", (n, 2, 26, 7)),
            ("hand_active", (n, 2)),
            ("controllers", (n, 2, 7)),
            ("headset", (n, 7)),
        ):
            if getattr(self, name).shape != shape:
                raise ValueError(f"SimStream.{name} has shape {getattr(self, name).shape}, expected {shape}")


def headset_rows_from_body(body: np.ndarray) -> np.ndarray:
    """(N, 24, 7) body rows -> (N, 7) headset rows: at the head joint, level, facing the pelvis's
    heading (perpendicular to the hips): the official files store no headset pose."""
    C = Y_UP_TO_Z_UP
    p = body[..., :3] @ C.T  # z-up
    hips = p[:, BODY["left_hip"]] - p[:, BODY["right_hip"]]
    yaw = np.arctan2(hips[:, 1], hips[:, 0]) - np.pi / 2  # forward is the hips' left axis turned right
    R_z = Rotation.from_rotvec(np.outer(yaw, [0.0, 0.0, 1.0])).as_matrix()
    R_y = np.einsum("ij,njk,kl->nil", C.T, R_z, C)  # the device's axes back in the y-up convention
    out = np.zeros((len(body), 7))
    out[:, :3] = body[:, BODY["head"], :3]
    out[:, 3:] = Rotation.from_matrix(R_y).as_quat()
    bad = ~np.all(np.isfinite(p[:, [BODY["left_hip"], BODY["right_hip"], BODY["head"]]]), axis=(1, 2))
    out[bad] = 0.0
    return out


def stream_from_hdf5(path: str | Path) -> SimStream:
    """The rows of an episode in the official HDF5 layout, as the device sent them."""
    import h5py

    with h5py.File(path, "r") as f:
        t = np.asarray(f["local_timestamps_ns"][()], dtype=np.int64)
        body = np.asarray(f["body_pose"][()], dtype=np.float64)
        hands = np.stack([f["left_hand_pose"][()], f["right_hand_pose"][()]], axis=1).astype(np.float64)
        active = np.stack([f["left_hand_active"][()], f["right_hand_active"][()]], axis=1).astype(np.float64)
        ctrl = np.stack([f["left_controller_pose"][()], f["right_controller_pose"][()]], axis=1).astype(np.float64)
        headset = np.asarray(f["headset_pose"][()], dtype=np.float64) if "headset_pose" in f else None
    keep = np.concatenate([[True], np.diff(t) > 0])  # the file's duplicate rows are one sample
    t, body, hands, active, ctrl = t[keep], body[keep], hands[keep], active[keep], ctrl[keep]
    lost = ~np.all(np.isfinite(hands), axis=(2, 3))
    hands[lost] = 0.0  # the binding serves a lost hand as zeros
    active[lost] = 0.0
    headset = headset[keep] if headset is not None else headset_rows_from_body(body)
    return SimStream(
        t_rel_s=(t - t[0]) * 1e-9,
        body=body,
        hands=hands,
        hand_active=active,
        controllers=ctrl,
        headset=headset,
        source_t0_ns=int(t[0]),
        path=str(path),
    )


def synthetic_stream(seed: int = 0, **overrides) -> SimStream:
    """The synthetic human (formats/synthetic.py, its default ~40 s script) as a headset stream."""
    from egohumanoid.formats.synthetic import SyntheticConfig, generate

    with tempfile.TemporaryDirectory(prefix="ego-sim-") as d:
        p = Path(d) / f"synthetic_{seed}.hdf5"
        generate(p, SyntheticConfig(seed=seed, **overrides))
        s = stream_from_hdf5(p)
    s.path = f"synthetic:{seed}"
    return s


@dataclass
class SimBehaviour:
    offset_s: float = 3.25  # headset clock minus PC clock [s]
    drift_ppm: float = 0.0  # headset clock rate error [parts per million]
    latency_ms: float = 2.0  # a sample reaches the PC this long after its capture [ms]
    drops_s: tuple[tuple[float, float], ...] = ()  # service/device drops, from the stream's start [s]
    stream_delay_s: float = 0.0  # the stream starts this long after init() [s]


@dataclass
class SimSource:
    """``xrobotoolkit_sdk`` on a :class:`SimStream` and a PC clock (see the module doc)."""

    stream: SimStream
    clock: object = field(default_factory=VirtualClock)
    behaviour: SimBehaviour = field(default_factory=SimBehaviour)
    controls: object = None  # t_s (from the stream's start) -> dict of overrides (see _control)
    name: str = "sim"

    def __post_init__(self):
        self._t_init_ns: int | None = None
        self._body_seen = False

    # --- the clock model ----------------------------------------------------------------------
    def _device_ns(self, pc_ns: int) -> int:
        t0 = self._t_init_ns or 0
        return int(pc_ns + self.behaviour.offset_s * 1e9 + (pc_ns - t0) * self.behaviour.drift_ppm * 1e-6)

    def _t(self) -> float:
        if self._t_init_ns is None:
            raise RuntimeError("SimSource: call init() first (as with the SDK)")
        return (self.clock() - self._t_init_ns) * 1e-9 - self.behaviour.stream_delay_s

    def _dropped(self, t: float) -> bool:
        return any(a <= t < b for a, b in self.behaviour.drops_s)

    def _index(self) -> int:
        """Newest sample the PC has received now (-1: none yet); during a drop, the last one before it."""
        t = self._t()
        seen = t - self.behaviour.latency_ms * 1e-3
        for a, b in self.behaviour.drops_s:
            if a <= t < b:
                seen = min(seen, a - 1e-9)
        return int(np.searchsorted(self.stream.t_rel_s, seen, side="right")) - 1

    def _row(self, name: str):
        k = self._index()
        if k < 0 or self._dropped(self._t()):
            return None
        return getattr(self.stream, name)[k]

    def _control(self, key: str, default):
        if self.controls is None or self._dropped(self._t()):
            return default
        c = self.controls(self._t())
        return c.get(key, default) if c else default

    # --- the SDK's calls ----------------------------------------------------------------------
    def init(self) -> None:
        self._t_init_ns = int(self.clock())

    def close(self) -> None:
        self._t_init_ns = None

    def get_time_stamp_ns(self) -> int:
        k = self._index()
        if k < 0:
            return 0
        cap_pc = self._t_init_ns + int(round((self.stream.t_rel_s[k] + self.behaviour.stream_delay_s) * 1e9))
        return self._device_ns(cap_pc)

    def get_body_timestamp_ns(self) -> int:
        return self.get_time_stamp_ns()

    def is_body_data_available(self) -> bool:
        if not self._body_seen and self._row("body") is not None:
            self._body_seen = True
        return self._body_seen

    def get_body_joints_pose(self) -> list:
        r = self._row("body")
        return (np.zeros((24, 7)) if r is None else r).tolist()

    def _hand(self, k: int) -> list:
        r = self._row("hands")
        return (np.zeros((26, 7)) if r is None else r[k]).tolist()

    def get_left_hand_tracking_state(self) -> list:
        return self._hand(0)

    def get_right_hand_tracking_state(self) -> list:
        return self._hand(1)

    def get_left_hand_is_active(self) -> int:
        r = self._row("hand_active")
        return 0 if r is None else int(r[0])

    def get_right_hand_is_active(self) -> int:
        r = self._row("hand_active")
        return 0 if r is None else int(r[1])

    def get_headset_pose(self) -> list:
        r = self._control("headset", self._row("headset"))
        return [0.0] * 7 if r is None else list(map(float, r))

    def _controller(self, k: int) -> list:
        r = self._row("controllers")
        r = self._control(("left", "right")[k] + "_controller", None if r is None else r[k])
        return [0.0] * 7 if r is None else list(map(float, r))

    def get_left_controller_pose(self) -> list:
        return self._controller(0)

    def get_right_controller_pose(self) -> list:
        return self._controller(1)

    def get_left_trigger(self) -> float:
        return float(self._control("left_trigger", 0.0))

    def get_right_trigger(self) -> float:
        return float(self._control("right_trigger", 0.0))

    def get_left_grip(self) -> float:
        return float(self._control("left_grip", 0.0))

    def get_right_grip(self) -> float:
        return float(self._control("right_grip", 0.0))

    def get_left_axis(self) -> list:
        return list(self._control("left_axis", (0.0, 0.0)))

    def get_right_axis(self) -> list:
        return list(self._control("right_axis", (0.0, 0.0)))

    def _button(self, b: str) -> bool:
        return bool(self._control(b, False))

    def get_A_button(self) -> bool:
        return self._button("A")

    def get_B_button(self) -> bool:
        return self._button("B")

    def get_X_button(self) -> bool:
        return self._button("X")

    def get_Y_button(self) -> bool:
        return self._button("Y")


def _drops(text: str) -> tuple[tuple[float, float], ...]:
    out = []
    for part in text.split("+"):
        a, _, b = part.partition("-")
        try:
            lo, hi = float(a), float(b)
        except ValueError:
            raise ValueError(f"drop={text!r}: each drop is START-END in seconds, several joined by '+'") from None
        if not hi > lo:
            raise ValueError(f"drop {part!r}: END must be after START")
        out.append((lo, hi))
    return tuple(out)


def parse_sim_spec(spec: str, clock=None) -> SimSource:
    """``sim:synthetic[:SEED]``, ``sim:PATH.hdf5`` or ``sim:static[:SECONDS]`` (a standing operator,
    capture/controls.py), then ``,key=value`` options: ``offset_s``, ``drift_ppm``, ``latency_ms``,
    ``delay_s`` (the stream starts after init), ``drop=A-B[+C-D]``, ``controls=PATH.yaml`` (scripted
    controller input)."""
    body = spec.removeprefix("sim:")
    stream_spec, *opts = body.split(",")
    kw: dict = {}
    controls = None
    for o in opts:
        k, _, v = o.partition("=")
        try:
            if k == "drop":
                kw["drops_s"] = _drops(v)
            elif k in ("offset_s", "drift_ppm", "latency_ms"):
                kw[k] = float(v)
            elif k == "delay_s":
                kw["stream_delay_s"] = float(v)
            elif k == "controls":
                from egohumanoid.capture.controls import ControlScript

                controls = ControlScript.load(v)
            else:
                raise ValueError(f"unknown option {k!r} (offset_s, drift_ppm, latency_ms, delay_s, drop, controls)")
        except ValueError as e:
            raise ValueError(f"capture source {spec!r}: {e}") from None
    if stream_spec == "static" or stream_spec.startswith("static:"):
        from egohumanoid.capture.controls import static_stream

        secs = stream_spec.partition(":")[2]
        stream = static_stream(float(secs) if secs else 600.0)
    elif stream_spec == "synthetic" or stream_spec.startswith("synthetic:"):
        seed = stream_spec.partition(":")[2]
        stream = synthetic_stream(int(seed) if seed else 0)
    else:
        p = Path(stream_spec)
        if not p.is_file():
            raise ValueError(f"capture source {spec!r}: {p} is not a file (use sim:synthetic or sim:PATH.hdf5)")
        stream = stream_from_hdf5(p)
    return SimSource(
        stream, clock=clock if clock is not None else WallClock(), behaviour=SimBehaviour(**kw), controls=controls
    )
