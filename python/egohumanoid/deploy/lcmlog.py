"""Read the LCM logs that ``egohumanoid run`` records (lcm-logger format), decoded by channel."""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import lcm

from egohumanoid.deploy.channels import Channels

_TYPES = {
    "action_chunk": "action_chunk_t", "robot_state": "robot_state_t", "joint_command": "joint_command_t",
    "locomotion_command": "locomotion_command_t", "camera_rgb": "camera_image_t", "camera_depth": "camera_image_t",
    "controller_status": "controller_status_t", "operator_command": "operator_command_t", "sim_clock": "sim_clock_t",
}


def _type(name: str):
    import importlib
    return getattr(importlib.import_module(f"egolcm.{name}"), name)


def read_log(path: str | Path, suffix: str = "", keys: tuple[str, ...] | None = None
             ) -> Iterator[tuple[str, int, object | None]]:
    """Yield (channel key, log timestamp [us], decoded message or None if undecodable) in log order.
    ``keys`` restricts to some channel keys (e.g. ("joint_command",)); unknown channels are skipped."""
    ch = Channels(suffix).all()
    by_name = {name: key for key, name in ch.items() if keys is None or key in keys}
    types = {key: _type(_TYPES[key]) for key in by_name.values()}
    log = lcm.EventLog(str(path), "r")
    try:
        for ev in log:
            key = by_name.get(ev.channel)
            if key is None:
                continue
            try:
                msg = types[key].decode(ev.data)
            except Exception:  # noqa: BLE001 - malformed messages are recorded too (tests inject them)
                msg = None
            yield key, int(ev.timestamp), msg
    finally:
        log.close()
