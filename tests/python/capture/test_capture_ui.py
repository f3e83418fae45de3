"""The recording page (``record human --ui``): served on loopback, it prepares, starts, saves and
discards takes through the recorder's command inbox, shows the live frame, the tracking state and
the takes; and a real headless browser renders it."""

from __future__ import annotations

import json
import shutil
import subprocess
import threading
import time
import urllib.error
import urllib.request

import numpy as np
import pytest

from egohumanoid.capture.camera import FileCamera
from egohumanoid.capture.record import Recorder, RecordOptions
from egohumanoid.capture.sim_source import SimSource, VirtualClock, stream_from_hdf5
from egohumanoid.capture.ui import serve_ui
from egohumanoid.formats.synthetic import Segment, SyntheticConfig, generate
from egohumanoid.formats.video import write_mp4


class GatedClock(VirtualClock):
    """Virtual time the test hands out: ``sleep`` blocks once the loop has used the time allowed so
    far, so what the loop has done when the test looks is fixed in virtual time, however slowly
    the machine runs it (the recorder's loop never runs ahead and off the end of the stream)."""

    def __init__(self):
        super().__init__()
        self.limit_ns = self.t_ns
        self._cv = threading.Condition()

    def sleep(self, seconds):
        with self._cv:
            self.t_ns += max(int(round(seconds * 1e9)), 1)
            self._cv.notify_all()
            while self.t_ns > self.limit_ns:
                self._cv.wait()

    def allow(self, seconds):
        with self._cv:
            self.limit_ns = max(self.limit_ns, self.t_ns) + int(seconds * 1e9)
            self._cv.notify_all()

    def settle(self, timeout_s=60.0):
        """Wait until the loop has used the time allowed and waits at the gate."""
        with self._cv:
            if not self._cv.wait_for(lambda: self.t_ns > self.limit_ns, timeout_s):
                raise AssertionError("the recording loop did not reach the gate")

    def release(self):
        self.allow(1e9)


def _until(pred, what, timeout_s=60.0):
    t = time.monotonic()
    while not pred():
        if time.monotonic() - t > timeout_s:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.01)


@pytest.fixture()
def page(tmp_path):
    p = tmp_path / "h.hdf5"
    generate(p, SyntheticConfig(seed=4, script=(Segment(30.0),), dropouts_per_hand=0))
    video = tmp_path / "cam.mp4"
    write_mp4(video, [np.full((48, 64, 3), (200, 30, 30), np.uint8)] * 900, 30.0)
    clk = GatedClock()
    clk.allow(1.0)  # the loop starts, the camera's first frames arrive, then it waits
    rec = Recorder(
        SimSource(stream_from_hdf5(p), clock=clk),
        clk,
        FileCamera(video),
        RecordOptions(out=tmp_path / "takes", buttons=False),
        echo=lambda m: None,
    )
    server = serve_ui(rec, "127.0.0.1", 0)
    th = threading.Thread(target=rec.run, daemon=True)
    th.start()
    url = f"http://127.0.0.1:{server.server_address[1]}"
    yield rec, url, clk
    rec.commands.put("quit")
    clk.release()
    th.join(30)
    server.shutdown()


def _post(url, cmd):
    req = urllib.request.Request(f"{url}/command", data=json.dumps({"cmd": cmd}).encode(), method="POST")
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read())


def _status(url):
    with urllib.request.urlopen(f"{url}/status", timeout=10) as r:
        return json.loads(r.read())


def _command(url, clk, cmd, seconds=0.3):
    """Send ``cmd``, then let the loop run ``seconds`` of virtual time (it drains the command and
    refreshes the page's status at least once)."""
    out = _post(url, cmd)
    clk.allow(seconds)
    clk.settle()
    return out


def test_page_prepares_starts_saves_and_discards_takes(page):
    rec, url, clk = page
    clk.settle()  # 1 s into the stream
    assert _status(url)["state"] == "idle" and rec.preview is not None
    ready = _post(url, "prepare")["ready"]
    assert ready == {"headset": True, "body": True, "left_hand": True, "right_hand": True, "camera": True}
    with urllib.request.urlopen(f"{url}/preview.jpg", timeout=10) as r:
        import cv2

        img = cv2.imdecode(np.frombuffer(r.read(), np.uint8), cv2.IMREAD_COLOR)
    assert img.shape == (48, 64, 3) and abs(float(img[..., 2].mean()) - 200) < 8  # the camera's red frame
    _command(url, clk, "start", 1.5)
    _until(lambda: (_status(url).get("samples") or 0) > 100, "a take with samples")
    s = _status(url)
    assert s["state"] == "recording" and s["take"] == "take_0000" and s["body_available"] is True
    _command(url, clk, "save")
    _until(lambda: len(_status(url)["takes"]) == 1, "the saved take")
    assert (rec.opts.out / "take_0000.hdf5").is_file() and (rec.opts.out / "take_0000.mp4").is_file()
    _command(url, clk, "start")
    _until(lambda: _status(url)["state"] == "recording", "the second take")
    _command(url, clk, "discard")
    _until(lambda: _status(url)["state"] == "idle", "the discard")
    assert not (rec.opts.out / "take_0001.hdf5").exists() and len(_status(url)["takes"]) == 1
    with pytest.raises(urllib.error.HTTPError) as e:
        _post(url, "erase")
    assert e.value.code == 400 and "unknown command" in e.value.read().decode()


def test_prepare_reports_a_headset_that_stopped_sending(page):
    """The stream ends at 30 s (the source then serves its last sample, frozen, as the SDK does)
    and the camera's file at 30 s: ``prepare`` says the headset, body, hands and camera are not ready."""
    rec, url, clk = page
    clk.settle()
    assert all(_post(url, "prepare")["ready"].values())
    clk.allow(31.0)
    clk.settle()
    assert rec.last_sample.device_ns != 0  # a frozen sample, not an empty one
    assert _post(url, "prepare")["ready"] == {
        "headset": False,
        "body": False,
        "left_hand": False,
        "right_hand": False,
        "camera": False,
    }


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(
    CHROMIUM is None, reason="optional: no chromium to render the page headless (apt-get install chromium)"
)
def test_a_headless_browser_renders_the_state_and_the_takes(page, tmp_path):
    rec, url, clk = page
    _until(lambda: _status(url)["state"] == "idle", "the loop")
    _command(url, clk, "start", 1.0)
    _until(lambda: (_status(url).get("samples") or 0) > 50, "samples")
    _command(url, clk, "save")
    _until(lambda: len(_status(url)["takes"]) == 1, "the saved take")
    _command(url, clk, "start")
    _until(lambda: _status(url)["state"] == "recording", "the second take")
    out = subprocess.run(
        [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            f"--user-data-dir={tmp_path / 'chr'}",
            "--virtual-time-budget=3000",
            "--dump-dom",
            url + "/",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    dom = out.stdout
    assert '<span id="state">recording</span>' in dom, out.stderr[-2000:]
    assert '<span id="take">take_0001</span>' in dom
    assert "<td>take_0000</td>" in dom and '"body_available": true' in dom
