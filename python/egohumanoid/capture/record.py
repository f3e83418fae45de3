"""The ``record human`` loop: poll the capture source, keep takes, write them.

One loop on an injected clock (capture/sim_source.py ``VirtualClock`` or ``WallClock``): each
``poll_interval_s`` it reads every SDK call once (capture/source.py ``read_sample``), the camera's
due frames and the start/stop commands (:class:`Commands`: a fixed duration, the keyboard, the
controller's A/B buttons, the web page), feeds the take in progress (capture/take.py: rows, live
QA) and prints a status line every ``status_every_s``. A take is saved as ``take_NNNN.hdf5`` (the
official layout plus the fields take.py lists), ``take_NNNN.mp4`` with ``.mp4.timestamps.txt``
(PC clock, the HDF5's ``local_timestamps_ns`` clock) and ``take_NNNN.json`` (its QA); every file is
written under a ``.partial`` name and renamed when complete, the HDF5 last, so a crash or Ctrl-C
never loses or corrupts a finished take (Ctrl-C saves the take in progress, flagged ``interrupted``).
"""

from __future__ import annotations

import json
import logging
import os
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path

from egohumanoid.capture.camera import Mp4Stream
from egohumanoid.capture.source import read_sample
from egohumanoid.capture.take import QAConfig, Take, next_take_name, write_take_hdf5

log = logging.getLogger(__name__)


@dataclass
class RecordOptions:
    out: Path
    duration_s: float | None = None  # end each take after this long (scripted takes); None: on command
    takes: int = 1  # with duration_s: how many takes, back to back
    poll_interval_s: float = 0.005  # 200 Hz: finer than the ~100 Hz service, so no sample is missed
    status_every_s: float = 1.0
    wait_for_data_s: float = 10.0  # a take starts once the headset sends; give up after this long
    qa: QAConfig = field(default_factory=QAConfig)
    source_name: str = ""
    buttons: bool = True  # A starts / saves, B discards
    stale_after_s: float = 0.5  # ``prepare``: a headset whose timestamp has not moved this long is not sending


class Commands:
    """Start / save / discard / quit requests from the keyboard, the buttons and the web page; a
    thread-safe inbox the loop drains once per poll."""

    def __init__(self):
        self._lock = threading.Lock()
        self._inbox: list[str] = []
        self._last_buttons = {"A": False, "B": False}

    def put(self, cmd: str) -> None:
        if cmd not in ("start", "save", "discard", "quit", "toggle"):
            raise ValueError(f"unknown command {cmd!r}")
        with self._lock:
            self._inbox.append(cmd)

    def from_buttons(self, buttons: dict) -> None:
        for b, cmd in (("A", "toggle"), ("B", "discard")):
            if buttons.get(b) and not self._last_buttons[b]:
                self.put(cmd)
            self._last_buttons[b] = bool(buttons.get(b))

    def drain(self) -> list[str]:
        with self._lock:
            out, self._inbox = self._inbox, []
        return out

    def keyboard(self, stream=None) -> threading.Thread:
        """Read lines from stdin: empty line or 's' toggles start/save, 'd' discards, 'q' quits."""
        stream = stream or sys.stdin

        def run():
            for line in stream:
                w = line.strip().lower()
                self.put({"": "toggle", "s": "toggle", "d": "discard", "q": "quit"}.get(w, "toggle"))
            self.put("quit")

        th = threading.Thread(target=run, daemon=True, name="keyboard")
        th.start()
        return th


class Recorder:
    """The loop's state, readable by the web page (``status()``, ``preview``)."""

    def __init__(self, source, clock, camera, opts: RecordOptions, commands: Commands | None = None, echo=None):
        self.source, self.clock, self.camera, self.opts = source, clock, camera, opts
        self.commands = commands or Commands()
        self.echo = echo or (lambda m: print(m, file=sys.stderr, flush=True))
        self.take: Take | None = None
        self.name: str | None = None
        self.mp4: Mp4Stream | None = None
        self.saved: list[dict] = []
        self.preview = None  # the newest camera frame (RGB)
        self.last_sample = None
        self._fresh_pc_ns: int | None = None  # PC time the headset's timestamp last moved
        self.state = "idle"
        self.status_cache: dict = {"state": "starting", "take": None, "takes": []}  # for the web page
        self._preview_lock = threading.Lock()
        opts.out.mkdir(parents=True, exist_ok=True)

    # --- takes --------------------------------------------------------------------------------
    def _start(self, now: int) -> None:
        self.name = next_take_name(self.opts.out)
        self.take = Take(qa=self.opts.qa)
        if self.camera is not None:
            self.take.camera_period_s = self.camera.period_s
            self.mp4 = Mp4Stream(self.opts.out / f"{self.name}.mp4", 1.0 / self.camera.period_s)
        self.t_start = now
        self.next_status = now + int(self.opts.status_every_s * 1e9)
        self.state = "recording"
        self.echo(f"[record] {self.name}: started")

    def _discard(self) -> None:
        if self.mp4 is not None:
            self.mp4.discard()
        self.echo(f"[record] {self.name}: discarded")
        self.take, self.mp4, self.state = None, None, "idle"

    def _save(self, now: int, interrupted: bool = False) -> dict | None:
        take, name, out = self.take, self.name, self.opts.out
        self.take, self.state = None, "idle"
        take.close_events(now)
        if len(take) < 2:
            self.echo(f"[record] {name}: {len(take)} sample(s), nothing to save (is the headset sending?)")
            if self.mp4 is not None:
                self.mp4.discard()
            return None
        cam = None
        video = None
        if self.mp4 is not None and self.mp4.finish():
            video = f"{name}.mp4"
            ts = out / f"{video}.timestamps.txt"
            tmp = ts.with_name(ts.name + ".partial")
            tmp.write_text("".join(f"{t}\n" for t in take.frames_t_ns))
            os.replace(tmp, ts)
            cam = self.camera.calibration.as_dict(self.camera.source, take.frames_t_ns)
        attrs = {"source": self.opts.source_name, "interrupted": bool(interrupted), "take": name}
        qa = write_take_hdf5(out / f"{name}.hdf5", take, cam, video, attrs)
        qa["interrupted"] = bool(interrupted)
        tmp = out / f"{name}.json.partial"
        tmp.write_text(json.dumps({"take": name, "source": self.opts.source_name, "qa": qa}, indent=1))
        os.replace(tmp, out / f"{name}.json")
        self.mp4 = None
        self.saved.append({"take": name, **qa})
        self.status_cache = self.status()
        self.echo(
            f"[record] {name}: saved {qa['samples']} samples, {qa['duration_s']:.1f} s at {qa['service_rate_hz']:.1f} Hz, "
            f"{qa['camera_frames']} frames; problems: {', '.join(qa['problems']) or 'none'}"
        )
        return qa

    # --- the loop -------------------------------------------------------------------------------
    def status(self) -> dict:
        s = self.last_sample
        out = {"state": self.state, "take": self.name if self.take else None, "takes": self.saved}
        if self.take is not None:
            q = self.take.summary()
            out.update(
                {k: q[k] for k in ("samples", "duration_s", "service_rate_hz", "duplicate_polls", "camera_frames")}
            )
            out["problems_so_far"] = q["problems"]
        if s is not None:
            out["body_available"] = s.body_available
            out["hand_active"] = [float(v) for v in s.hand_active]
        return out

    def readiness(self) -> dict:
        """What ``prepare`` checks: the headset sends (its timestamp moved within
        ``stale_after_s``), the body and both hands are tracked in what it sends, the camera runs."""
        s, fresh = self.last_sample, self._fresh_pc_ns
        sending = bool(
            s is not None
            and s.device_ns != 0
            and fresh is not None
            and (self.clock() - fresh) * 1e-9 <= self.opts.stale_after_s
        )
        return {
            "headset": sending,
            "body": bool(sending and s.body_available and s.body.any()),
            "left_hand": bool(sending and s.hand_active[0] > 0),
            "right_hand": bool(sending and s.hand_active[1] > 0),
            "camera": self.camera is None or (self.preview is not None and not self.camera.stopped),
        }

    def preview_jpeg(self) -> bytes | None:
        with self._preview_lock:
            img = self.preview
        if img is None:
            return None
        import cv2

        return cv2.imencode(".jpg", img[..., ::-1])[1].tobytes()

    def _status_line(self, now: int) -> None:
        t = self.take
        if t is None:
            return
        q = t.summary()
        s = self.last_sample
        hands = "/".join("ok" if v > 0 else "LOST" for v in s.hand_active) if s is not None else "?"
        self.echo(
            f"[{self.name} {(now - self.t_start) * 1e-9:5.1f} s] body {q['service_rate_hz']:.1f} Hz "
            f"(dup polls {q['duplicate_polls']}), hands L/R {hands}, camera {q['camera_frames']} frames, "
            f"offset {q['clock_offset_ns'] * 1e-9:+.3f} s drift {q['clock_drift_ppm']:+.0f} ppm | "
            f"problems: {', '.join(q['problems']) or 'none'}"
        )

    def run(self) -> list[dict]:
        """Record until the takes asked for are done or ``quit``; returns the saved takes' QA."""
        o, clock = self.opts, self.clock
        self.source.init()
        t0 = clock()
        if self.camera is not None:
            self.camera.start(t0)
        auto = o.duration_s is not None
        waiting_since = t0
        try:
            while True:
                now = clock()
                s = read_sample(self.source, clock)
                prev = self.last_sample
                if s.device_ns != 0 and (prev is None or s.device_ns != prev.device_ns):
                    self._fresh_pc_ns = now
                self.last_sample = s
                if o.buttons:
                    self.commands.from_buttons(s.buttons)
                frames = self.camera.poll(now) if self.camera is not None else []
                if frames:
                    with self._preview_lock:
                        self.preview = frames[-1][1]
                if self.take is not None:
                    for msg in self.take.add(s):
                        self.echo(f"[{self.name}] QA: {msg}")
                    for t_f, img in frames:
                        for msg in self.take.add_frame(t_f):
                            self.echo(f"[{self.name}] QA: {msg}")
                        self.mp4.add(img)
                    if self.camera is not None:
                        for msg in self.take.check_camera(now, self.camera.stopped):
                            self.echo(f"[{self.name}] QA: {msg}")
                    if now >= self.next_status:
                        self._status_line(now)
                        self.next_status = now + int(o.status_every_s * 1e9)
                if now >= getattr(self, "_next_cache", 0):  # the page's view, made in this thread
                    self.status_cache = self.status()
                    self._next_cache = now + 200_000_000
                cmds = self.commands.drain()
                if auto and self.take is None:
                    if len(self.saved) >= o.takes:
                        break
                    if s.body_ns or s.device_ns:
                        cmds.append("start")
                    elif (now - waiting_since) * 1e-9 > o.wait_for_data_s:
                        raise TimeoutError(
                            f"no data from the capture source within {o.wait_for_data_s:g} s; is the headset connected?"
                        )
                if auto and self.take is not None and (now - self.t_start) * 1e-9 >= o.duration_s:
                    cmds.append("save")
                for c in cmds:
                    if c == "toggle":
                        c = "save" if self.take is not None else "start"
                    if c == "start" and self.take is None:
                        self._start(now)
                        self.take.add(s)
                    elif c == "save" and self.take is not None:
                        self._save(now)
                        waiting_since = now
                    elif c == "discard" and self.take is not None:
                        self._discard()
                    elif c == "quit":
                        if self.take is not None:
                            self._save(now)
                        return self.saved
                spent = (clock() - now) * 1e-9
                clock.sleep(max(o.poll_interval_s - spent, 0.0) if spent < o.poll_interval_s else 0.0)
        except KeyboardInterrupt:
            if self.take is not None:
                self.echo(f"[record] interrupted: saving {self.name}")
                self._save(clock(), interrupted=True)
            raise
        finally:
            if self.mp4 is not None and self.take is None:
                self.mp4.discard()
            if self.camera is not None:
                self.camera.close()
            self.source.close()
        return self.saved
