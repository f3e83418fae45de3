"""One take of ``record human``: the polled samples kept once per new body sample, live QA, the
headset-to-PC clock offset, and the episode written atomically in the official HDF5 layout.

Rows (one per fresh body sample; a poll that returns the sample already seen is a duplicate and is
counted, not stored): the official datasets (formats/human_hdf5.py) in the SDK's convention, with
``local_timestamps_ns`` the sample's capture time on the PC clock (its headset timestamp minus the
estimated offset), plus ``headset_pose`` (N, 7), ``body_timestamps_ns`` (headset clock),
``pc_poll_timestamps_ns`` (when the PC read it) and ``sample_flags`` (:class:`RowFlag`); the QA
summary, the clock estimate and the camera's intrinsics, extrinsic and frame timestamps as attributes
and datasets beside them. The offset is bounded from below by every fresh sample (headset time of
capture minus the PC time after reading it; the PC reads a sample after it was captured), so the
estimate is the largest of those, late by the smallest sample age seen (the transport latency).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from enum import IntFlag
from pathlib import Path

import numpy as np

from egohumanoid.capture.conventions import BODY, is_zero_row
from egohumanoid.capture.source import Sample


class RowFlag(IntFlag):
    BODY_LOST = 1  # body rows all zero (the binding's value for lost trackers)
    NOT_FINITE = 2  # a NaN or infinite value in a pose
    JUMP = 4  # the pelvis moved faster than QAConfig.max_speed_m_s since the previous sample
    LEFT_HAND_INACTIVE = 8
    RIGHT_HAND_INACTIVE = 16
    AFTER_STALL = 32  # the first sample after the stream stalled (no new sample for stale_s)


@dataclass(frozen=True)
class QAConfig:
    stale_s: float = 0.1  # no new body sample for this long: the service or a device dropped [s]
    max_speed_m_s: float = 5.0  # a pelvis faster than this between samples is a tracking jump [m/s]
    max_drift_ppm: float = 200.0  # headset clock running faster/slower than this: flagged clock skew
    min_rate_hz: float = 50.0  # a take whose service rate is below this is flagged [Hz]
    frame_gap_factor: float = 1.5  # camera frames further apart than this times the period: a drop
    camera_stall_s: float = 0.5  # no camera frame for this long: the camera stopped [s]


@dataclass
class Event:
    kind: str
    start_ns: int  # PC clock
    end_ns: int | None = None
    detail: str = ""


@dataclass
class Take:
    qa: QAConfig = field(default_factory=QAConfig)
    rows: dict = field(default_factory=lambda: {k: [] for k in _ROW_KEYS})
    events: list = field(default_factory=list)
    polls: int = 0
    duplicates: int = 0
    frames_t_ns: list = field(default_factory=list)
    camera_period_s: float | None = None

    def __post_init__(self):
        self._last_body_ns = None
        self._last_fresh_pc = None
        self._last_pelvis = None
        self._open: dict[str, Event] = {}
        self._stalled = False
        self.start_ns: int | None = None

    # --- events -----------------------------------------------------------------------------
    def _set(self, kind: str, on: bool, t_ns: int, detail: str = "") -> str | None:
        """Open or close the event ``kind``; returns a message when it opens."""
        if on and kind not in self._open:
            ev = Event(kind, t_ns, None, detail)
            self._open[kind] = ev
            self.events.append(ev)
            return f"{kind}{': ' + detail if detail else ''}"
        if not on and kind in self._open:
            self._open.pop(kind).end_ns = t_ns
        return None

    # --- samples ----------------------------------------------------------------------------
    def add(self, s: Sample) -> list[str]:
        """Take one poll; returns the QA messages it raised (new events)."""
        if self.start_ns is None:
            self.start_ns = s.pc_before_ns
        self.polls += 1
        msgs: list[str | None] = []
        stamp = s.body_ns if s.body_available and s.body_ns else s.device_ns
        if not stamp:
            msgs.append(self._set("no_data", True, s.pc_after_ns, "the headset sends nothing yet"))
            return [m for m in msgs if m]
        msgs.append(self._set("no_data", False, s.pc_after_ns))
        if stamp == self._last_body_ns:
            self.duplicates += 1
            if self._last_fresh_pc is not None and (s.pc_after_ns - self._last_fresh_pc) * 1e-9 > self.qa.stale_s:
                self._stalled = True
                msgs.append(
                    self._set("stalled", True, self._last_fresh_pc, "no new headset sample (service or device dropped)")
                )
            return [m for m in msgs if m]
        if self._last_body_ns is not None and stamp < self._last_body_ns:
            msgs.append(self._set("clock_back", True, s.pc_after_ns, "headset timestamp went backwards"))
        flags = RowFlag(0)
        if self._stalled:
            flags |= RowFlag.AFTER_STALL
            self._stalled = False
        msgs.append(self._set("stalled", False, s.pc_after_ns))
        finite = all(np.all(np.isfinite(a)) for a in (s.body, s.hands, s.headset, s.controllers))
        if not finite:
            flags |= RowFlag.NOT_FINITE
        msgs.append(self._set("not_finite", not finite, s.pc_after_ns, "NaN/inf in the poses"))
        lost = bool(np.all(is_zero_row(s.body)))
        if lost:
            flags |= RowFlag.BODY_LOST
        msgs.append(self._set("body_lost", lost, s.pc_after_ns, "body rows are zeros (trackers lost)"))
        pelvis = s.body[BODY["pelvis"], :3]
        jump = False
        if not lost and np.all(np.isfinite(pelvis)):
            if self._last_pelvis is not None:
                dt = max((stamp - self._last_pelvis[1]) * 1e-9, 1e-3)
                speed = float(np.linalg.norm(pelvis - self._last_pelvis[0])) / dt
                jump = speed > self.qa.max_speed_m_s
                if jump:
                    flags |= RowFlag.JUMP
                    msgs.append(self._set("jump", True, s.pc_after_ns, f"pelvis at {speed:.1f} m/s"))
            self._last_pelvis = (pelvis.copy(), stamp)
        if not jump:
            msgs.append(self._set("jump", False, s.pc_after_ns))
        for k, side in enumerate(("left", "right")):
            off = s.hand_active[k] <= 0
            if off:
                flags |= RowFlag.LEFT_HAND_INACTIVE if k == 0 else RowFlag.RIGHT_HAND_INACTIVE
            msgs.append(self._set(f"{side}_hand_inactive", off, s.pc_after_ns, f"{side} hand not tracked"))
        r = self.rows
        r["body_ns"].append(stamp)
        r["pc_ns"].append(s.pc_after_ns)
        r["body"].append(s.body)
        r["hands"].append(s.hands)
        r["active"].append(s.hand_active)
        r["headset"].append(s.headset)
        r["controllers"].append(s.controllers)
        r["flags"].append(int(flags))
        self._last_body_ns = stamp
        self._last_fresh_pc = s.pc_after_ns
        return [m for m in msgs if m]

    def add_frame(self, t_ns: int) -> list[str]:
        """A camera frame captured at PC time ``t_ns``."""
        msgs = []
        if self.frames_t_ns and self.camera_period_s:
            gap = (t_ns - self.frames_t_ns[-1]) * 1e-9
            if gap > self.qa.frame_gap_factor * self.camera_period_s:
                dropped = int(round(gap / self.camera_period_s)) - 1
                self.events.append(Event("frame_drop", self.frames_t_ns[-1], t_ns, f"{dropped} frame(s)"))
                msgs.append(f"frame_drop: {dropped} frame(s)")
        self.frames_t_ns.append(int(t_ns))
        return msgs

    def check_camera(self, now_ns: int, stopped: bool) -> list[str]:
        last = self.frames_t_ns[-1] if self.frames_t_ns else self.start_ns
        stall = stopped or (last is not None and (now_ns - last) * 1e-9 > self.qa.camera_stall_s)
        m = self._set("camera_stopped", stall, last if last is not None else now_ns, "no camera frames")
        return [m] if m else []

    # --- the result -------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.rows["body_ns"])

    def clock_estimate(self) -> dict:
        """Headset-minus-PC offset [ns] (the largest bound), its drift over the take [ppm] from per-second
        windows, and the smallest sample age the bound rests on."""
        b = np.asarray(self.rows["body_ns"], np.int64)
        p = np.asarray(self.rows["pc_ns"], np.int64)
        if len(b) == 0:
            return {"offset_ns": 0, "drift_ppm": 0.0, "windows": 0}
        d = b - p
        offset = int(d.max())
        w = ((p - p[0]) // 1_000_000_000).astype(int)
        mids, tops = [], []
        for k in np.unique(w):
            m = w == k
            if m.sum() >= 10:
                mids.append(float(np.mean(p[m] - p[0])) * 1e-9)
                tops.append(float(d[m].max()))
        drift = float(np.polyfit(mids, tops, 1)[0] * 1e-3) if len(mids) >= 3 else 0.0  # ns/s -> ppm
        return {"offset_ns": offset, "drift_ppm": drift, "windows": len(mids)}

    def close_events(self, t_ns: int) -> None:
        for kind in list(self._open):
            self._set(kind, False, t_ns)

    def summary(self) -> dict:
        n = len(self)
        b = np.asarray(self.rows["body_ns"], np.int64)
        dur = (b[-1] - b[0]) * 1e-9 if n > 1 else 0.0
        clock = self.clock_estimate()
        flags = np.asarray(self.rows["flags"], np.int64)
        qa = {
            "samples": n,
            "polls": self.polls,
            "duplicate_polls": self.duplicates,
            "duration_s": dur,
            "service_rate_hz": (n - 1) / dur if dur > 0 else 0.0,
            "poll_rate_hz": 0.0,
            "clock_offset_ns": clock["offset_ns"],
            "clock_drift_ppm": clock["drift_ppm"],
            "camera_frames": len(self.frames_t_ns),
            "rows_flagged": {f.name.lower(): int(np.sum((flags & f) != 0)) for f in RowFlag},
            "events": [e.__dict__ for e in self.events],
        }
        if self.polls > 1 and self.start_ns is not None and self.rows["pc_ns"]:
            span = (self.rows["pc_ns"][-1] - self.start_ns) * 1e-9
            qa["poll_rate_hz"] = self.polls / span if span > 0 else 0.0
        problems = sorted({e.kind for e in self.events})
        if qa["service_rate_hz"] < self.qa.min_rate_hz:
            problems.append("low_rate")
        if abs(clock["drift_ppm"]) > self.qa.max_drift_ppm:
            problems.append("clock_skew")
        qa["problems"] = problems
        return qa

    def local_timestamps_ns(self) -> np.ndarray:
        """Each sample's capture time on the PC clock [ns]: headset time minus the offset (minus the
        drift's share, when the clock is flagged skewed)."""
        b = np.asarray(self.rows["body_ns"], np.int64)
        c = self.clock_estimate()
        t = b - c["offset_ns"]
        if abs(c["drift_ppm"]) > self.qa.max_drift_ppm:
            t = t - np.round((t - t[0]) * c["drift_ppm"] * 1e-6).astype(np.int64)
        return t


_ROW_KEYS = ("body_ns", "pc_ns", "body", "hands", "active", "headset", "controllers", "flags")


def next_take_name(out: Path) -> str:
    """``take_NNNN``: one past the highest finished take in ``out``."""
    taken = [int(p.stem[5:]) for p in out.glob("take_*.hdf5") if p.stem[5:].isdigit()]
    return f"take_{max(taken, default=-1) + 1:04d}"


def write_take_hdf5(path: Path, take: Take, camera: dict | None, video_name: str | None, extra_attrs: dict) -> dict:
    """Write ``take`` to ``path`` atomically (``PATH.partial``, then renamed): a reader, or a crash,
    never sees half a take. Returns the QA summary stored in it."""
    import h5py

    if len(take) < 2:
        raise ValueError(f"take has {len(take)} sample(s); at least 2 are needed to store it")
    r = take.rows
    body = np.asarray(r["body"], np.float32)
    hands = np.asarray(r["hands"], np.float32)
    active = np.asarray(r["active"])
    ctrl = np.asarray(r["controllers"], np.float32)
    qa = take.summary()
    tmp = path.with_name(path.name + ".partial")
    kw = {"compression": "gzip", "compression_opts": 4}
    with h5py.File(tmp, "w") as f:
        f.create_dataset("local_timestamps_ns", data=take.local_timestamps_ns())
        f.create_dataset("body_pose", data=body, **kw)
        f.create_dataset("left_hand_pose", data=hands[:, 0], **kw)
        f.create_dataset("right_hand_pose", data=hands[:, 1], **kw)
        f.create_dataset("left_controller_pose", data=ctrl[:, 0], **kw)
        f.create_dataset("right_controller_pose", data=ctrl[:, 1], **kw)
        f.create_dataset("left_hand_active", data=(active[:, 0] > 0).astype(np.uint8))
        f.create_dataset("right_hand_active", data=(active[:, 1] > 0).astype(np.uint8))
        # beside the official fields
        f.create_dataset("headset_pose", data=np.asarray(r["headset"], np.float32), **kw)
        f.create_dataset("hand_tracking_quality", data=active.astype(np.float32))
        f.create_dataset("body_timestamps_ns", data=np.asarray(r["body_ns"], np.int64))
        f.create_dataset("pc_poll_timestamps_ns", data=np.asarray(r["pc_ns"], np.int64))
        f.create_dataset("sample_flags", data=np.asarray(r["flags"], np.uint8))
        f["sample_flags"].attrs["bits"] = json.dumps({f_.name: int(f_) for f_ in RowFlag})
        f.attrs["pose_format"] = "x y z qx qy qz qw [m], PICO tracking world (OpenXR: y up, x right, z back)"
        f.attrs["local_timestamp_format"] = "nanoseconds, PC clock: headset capture time minus clock_offset_ns"
        f.attrs["clock_offset_ns"] = int(qa["clock_offset_ns"])
        f.attrs["clock_drift_ppm"] = float(qa["clock_drift_ppm"])
        f.attrs["service_rate_hz"] = float(qa["service_rate_hz"])
        f.attrs["qa"] = json.dumps(qa)
        f.attrs["qa_problems"] = ",".join(qa["problems"])
        for k, v in extra_attrs.items():
            f.attrs[k] = v
        if camera is not None:
            f.create_dataset("camera_timestamps_ns", data=np.asarray(camera["timestamps_ns"], np.int64))
            f.attrs["camera_intrinsics"] = np.asarray(camera["K"], np.float64)
            f.attrs["camera_size"] = np.asarray(camera["size"], np.int64)
            f.attrs["camera_T_headset_camera"] = np.asarray(camera["T_headset_camera"], np.float64)
            f.attrs["camera_calibrated"] = bool(camera["calibrated"])
            f.attrs["camera_source"] = str(camera["source"])
            f.attrs["video"] = video_name or ""
    os.replace(tmp, path)
    return qa
