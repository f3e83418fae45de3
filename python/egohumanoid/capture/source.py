"""Capture sources: the calls of ``xrobotoolkit_sdk`` (the real PICO, through the XRoboToolkit PC
Service) or of a simulated headset (capture/sim_source.py), read the same way.

``open_source(spec)``: ``xrt`` (the real SDK) or ``sim:...`` (:func:`sim_source.parse_sim_spec`).
``read_sample(source, clock)`` polls every call once and returns a :class:`Sample` in the SDK's own
convention (capture/conventions.py), stamped with the PC clock before and after the calls.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np

#: How long ``init()`` and the first live sample may take before the source gives up [s].
INIT_TIMEOUT_S = 5.0


class CaptureUnavailable(RuntimeError):
    """The capture source cannot be used (SDK not installed, PC Service not answering, no headset);
    the message is one line that says what to do."""


class XrSource(Protocol):
    """The subset of ``xrobotoolkit_sdk``'s module functions the project calls (same names)."""

    def init(self) -> None: ...
    def close(self) -> None: ...
    def get_headset_pose(self) -> list: ...
    def get_left_controller_pose(self) -> list: ...
    def get_right_controller_pose(self) -> list: ...
    def get_left_trigger(self) -> float: ...
    def get_right_trigger(self) -> float: ...
    def get_left_grip(self) -> float: ...
    def get_right_grip(self) -> float: ...
    def get_left_axis(self) -> list: ...
    def get_right_axis(self) -> list: ...
    def get_A_button(self) -> bool: ...
    def get_B_button(self) -> bool: ...
    def get_X_button(self) -> bool: ...
    def get_Y_button(self) -> bool: ...
    def is_body_data_available(self) -> bool: ...
    def get_body_joints_pose(self) -> list: ...
    def get_body_timestamp_ns(self) -> int: ...
    def get_left_hand_tracking_state(self) -> list: ...
    def get_right_hand_tracking_state(self) -> list: ...
    def get_left_hand_is_active(self) -> int: ...
    def get_right_hand_is_active(self) -> int: ...
    def get_time_stamp_ns(self) -> int: ...


@dataclass
class Sample:
    """One poll of every call, as the SDK returns it (rows ``x y z qx qy qz qw``, y-up world)."""

    pc_before_ns: int  # PC clock just before the first call [ns]
    pc_after_ns: int  # ... and just after the last [ns]
    device_ns: int  # get_time_stamp_ns(): headset clock [ns]
    body_ns: int  # get_body_timestamp_ns(): headset clock of the body sample [ns]
    body_available: bool
    body: np.ndarray  # (24, 7)
    hands: np.ndarray  # (2, 26, 7) left, right
    hand_active: np.ndarray  # (2,) tracking quality (0 lost)
    headset: np.ndarray  # (7,)
    controllers: np.ndarray  # (2, 7) left, right
    triggers: np.ndarray  # (2,) [0, 1]
    grips: np.ndarray  # (2,) [0, 1]
    axes: np.ndarray  # (2, 2) left, right stick (x right, y forward) [-1, 1]
    buttons: dict  # A B X Y -> bool


def _rows(values, n: int | None, what: str) -> np.ndarray:
    a = np.asarray(values, dtype=np.float64)
    want = (7,) if n is None else (n, 7)
    if a.shape != want:
        raise ValueError(f"{what} returned shape {a.shape}, expected {want}")
    return a


def read_sample(src: XrSource, clock) -> Sample:
    """Poll every call of ``src`` once; ``clock()`` gives the PC time [ns]."""
    t0 = int(clock())
    s = Sample(
        pc_before_ns=t0,
        pc_after_ns=t0,
        device_ns=int(src.get_time_stamp_ns()),
        body_ns=int(src.get_body_timestamp_ns()),
        body_available=bool(src.is_body_data_available()),
        body=_rows(src.get_body_joints_pose(), 24, "get_body_joints_pose"),
        hands=np.stack(
            [
                _rows(src.get_left_hand_tracking_state(), 26, "get_left_hand_tracking_state"),
                _rows(src.get_right_hand_tracking_state(), 26, "get_right_hand_tracking_state"),
            ]
        ),
        hand_active=np.array([float(src.get_left_hand_is_active()), float(src.get_right_hand_is_active())]),
        headset=_rows(src.get_headset_pose(), None, "get_headset_pose"),
        controllers=np.stack(
            [
                _rows(src.get_left_controller_pose(), None, "get_left_controller_pose"),
                _rows(src.get_right_controller_pose(), None, "get_right_controller_pose"),
            ]
        ),
        triggers=np.array([float(src.get_left_trigger()), float(src.get_right_trigger())]),
        grips=np.array([float(src.get_left_grip()), float(src.get_right_grip())]),
        axes=np.array([np.asarray(src.get_left_axis(), float)[:2], np.asarray(src.get_right_axis(), float)[:2]]),
        buttons={
            "A": bool(src.get_A_button()),
            "B": bool(src.get_B_button()),
            "X": bool(src.get_X_button()),
            "Y": bool(src.get_Y_button()),
        },
    )
    s.pc_after_ns = int(clock())
    return s


def _call_with_timeout(fn, timeout_s: float, what: str):
    """``fn()`` in a daemon thread; CaptureUnavailable if it has not returned after ``timeout_s`` (the
    binding's init can block while it looks for the PC Service)."""
    box: dict = {}

    def run():
        try:
            box["value"] = fn()
        except BaseException as e:  # noqa: BLE001 - handed to the caller below
            box["error"] = e

    th = threading.Thread(target=run, daemon=True, name=f"xrt-{what}")
    th.start()
    th.join(timeout_s)
    if th.is_alive():
        raise CaptureUnavailable(
            f"xrobotoolkit_sdk {what} did not return within {timeout_s:g} s: is the XRoboToolkit PC Service running "
            f"and the headset's XRoboToolkit app connected to it?"
        )
    if "error" in box:
        raise CaptureUnavailable(f"xrobotoolkit_sdk {what} failed: {box['error']}") from box["error"]
    return box.get("value")


class XrtSource:
    """The real SDK (``import xrobotoolkit_sdk``), checked on open: init within ``timeout_s``, then a
    live headset (a non-zero pose whose timestamp advances) within ``timeout_s`` more."""

    name = "xrt"

    def __init__(self, timeout_s: float = INIT_TIMEOUT_S, sleep=time.sleep, clock=time.monotonic):
        try:
            import xrobotoolkit_sdk as xrt
        except ImportError as e:
            raise CaptureUnavailable(
                "the PICO SDK is not installed: pip install xrobotoolkit-sdk (and run the XRoboToolkit PC Service), "
                "or use --source sim:synthetic"
            ) from e
        self._xrt = xrt
        _call_with_timeout(xrt.init, timeout_s, "init()")
        self._open = True
        deadline = clock() + timeout_s
        first = None
        while True:
            ts = int(_call_with_timeout(xrt.get_time_stamp_ns, timeout_s, "get_time_stamp_ns()"))
            pose = np.asarray(xrt.get_headset_pose(), dtype=float)
            if ts and np.any(pose != 0.0):
                if first is None:
                    first = ts
                elif ts != first:
                    break
            if clock() > deadline:
                self.close()
                raise CaptureUnavailable(
                    f"no live headset data within {timeout_s:g} s (the SDK returns zeros): put the headset on, start "
                    f"its XRoboToolkit app and connect it to this PC's Service"
                )
            sleep(0.01)

    def __getattr__(self, name: str):
        if name.startswith("get_") or name == "is_body_data_available":
            return getattr(self._xrt, name)
        raise AttributeError(name)

    def init(self) -> None:  # opened in __init__
        pass

    def close(self) -> None:
        if getattr(self, "_open", False):
            self._open = False
            self._xrt.close()


def open_source(spec: str, clock=None) -> XrSource:
    """``xrt`` -> the real SDK; ``sim:...`` -> a simulated headset on ``clock`` (capture/sim_source.py)."""
    if spec == "xrt":
        return XrtSource()
    if spec.startswith("sim:"):
        from egohumanoid.capture.sim_source import parse_sim_spec

        return parse_sim_spec(spec, clock=clock)
    raise ValueError(f"unknown capture source {spec!r}: use xrt (the PICO SDK) or sim:... (see docs/capture.md)")
