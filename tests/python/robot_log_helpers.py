"""Robot LCM logs for the compaction tests (formats/lcm_compact.py, dataset/robot.py compact_episode)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from egohumanoid.formats.synthetic_robot import generate_robot_log
from egohumanoid.transport.channels import Channels

SUFFIX = "_c7"
#: 4 s: a walk, a turn with the left hand closed, a side step with both closed (duration, vx, vy, yaw rate, grips)
SHORT_SCRIPT = ((1.5, 0.2, 0.0, 0.0, 0, 0), (1.0, 0.0, 0.0, 0.3, 1, 0), (1.5, 0.0, 0.1, 0.0, 1, 1))


def textured_robot_log(path: Path, resend: bool = True, odd_size: bool = False, suffix: str = SUFFIX) -> Path:
    """The synthetic robot log with noise frames (the worst case for a codec), a depth channel, and
    optionally a lock-step re-send of every 5th frame right after it and one frame of another size."""
    import lcm

    from egolcm import camera_image_t

    src = path.with_name("synthetic.log")
    generate_robot_log(src, SHORT_SCRIPT, suffix=suffix, camera_size=(40, 24))
    ch = Channels(suffix)
    rng = np.random.default_rng(7)
    out = lcm.EventLog(str(path), "w", overwrite=True)
    k = 0
    for ev in lcm.EventLog(str(src), "r"):
        if ev.channel != ch.camera_rgb:
            out.write_event(ev.timestamp, ev.channel, ev.data)
            continue
        m = camera_image_t.decode(ev.data)
        if odd_size and k == 3:
            m.width, m.height = 20, 12
        m.data = rng.integers(0, 256, (m.height, m.width, 3), dtype=np.uint8).tobytes()
        m.size = len(m.data)
        out.write_event(ev.timestamp, ev.channel, m.encode())
        if resend and k % 5 == 0:  # the sim re-sends the frame it waits on: the same message
            out.write_event(ev.timestamp + 7, ev.channel, m.encode())
        if k % 4 == 0:  # a depth frame (another encoding: stays in the log)
            d = camera_image_t.decode(ev.data)
            d.encoding, d.width, d.height = "depth32f", 8, 6
            d.data = rng.random((6, 8), dtype=np.float32).tobytes()
            d.size = len(d.data)
            out.write_event(ev.timestamp + 9, ch.camera_depth, d.encode())
        k += 1
    out.close()
    src.unlink()
    return path
