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


class YieldingClock(VirtualClock):
    """Virtual time that also yields the CPU a little on each sleep, so the page's thread runs
    while the loop goes on (the loop's results do not depend on how long it yields)."""

    def sleep(self, seconds):
        super().sleep(seconds)
        time.sleep(0.0005)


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
    clk = YieldingClock()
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
    yield rec, url
    rec.commands.put("quit")
    th.join(30)
    server.shutdown()


def _post(url, cmd):
    req = urllib.request.Request(f"{url}/command", data=json.dumps({"cmd": cmd}).encode(), method="POST")
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read())


def _status(url):
    with urllib.request.urlopen(f"{url}/status", timeout=10) as r:
        return json.loads(r.read())


def test_page_prepares_starts_saves_and_discards_takes(page):
    rec, url = page
    _until(lambda: _status(url)["state"] == "idle" and rec.preview is not None, "the loop and the camera")
    ready = _post(url, "prepare")["ready"]
    assert ready == {"headset": True, "body": True, "left_hand": True, "right_hand": True, "camera": True}
    with urllib.request.urlopen(f"{url}/preview.jpg", timeout=10) as r:
        import cv2

        img = cv2.imdecode(np.frombuffer(r.read(), np.uint8), cv2.IMREAD_COLOR)
    assert img.shape == (48, 64, 3) and abs(float(img[..., 2].mean()) - 200) < 8  # the camera's red frame
    _post(url, "start")
    _until(lambda: (_status(url).get("samples") or 0) > 100, "a take with samples")
    s = _status(url)
    assert s["state"] == "recording" and s["take"] == "take_0000" and s["body_available"] is True
    _post(url, "save")
    _until(lambda: len(_status(url)["takes"]) == 1, "the saved take")
    assert (rec.opts.out / "take_0000.hdf5").is_file() and (rec.opts.out / "take_0000.mp4").is_file()
    _post(url, "start")
    _until(lambda: _status(url)["state"] == "recording", "the second take")
    _post(url, "discard")
    _until(lambda: _status(url)["state"] == "idle", "the discard")
    assert not (rec.opts.out / "take_0001.hdf5").exists() and len(_status(url)["takes"]) == 1
    with pytest.raises(urllib.error.HTTPError) as e:
        _post(url, "erase")
    assert e.value.code == 400 and "unknown command" in e.value.read().decode()


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(
    CHROMIUM is None, reason="optional: no chromium to render the page headless (apt-get install chromium)"
)
def test_a_headless_browser_renders_the_state_and_the_takes(page, tmp_path):
    rec, url = page
    _until(lambda: _status(url)["state"] == "idle", "the loop")
    _post(url, "start")
    _until(lambda: (_status(url).get("samples") or 0) > 50, "samples")
    _post(url, "save")
    _until(lambda: len(_status(url)["takes"]) == 1, "the saved take")
    _post(url, "start")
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
