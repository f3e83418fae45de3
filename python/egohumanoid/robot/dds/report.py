"""The DDS part of a run's report (``egohumanoid run --robot dds``): the bridge's counters and
trips (bridge_summary.json, written by ego_dds_bridge at exit) and what the fake's DDS face saw."""

from __future__ import annotations

import json
from pathlib import Path


def _load(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def dds_section(run_dir: Path) -> dict:
    bridge = _load(Path(run_dir) / "bridge_summary.json")
    sim = _load(Path(run_dir) / "sim_summary.json") or {}
    face = sim.get("dds") or {}
    return {
        "bridge": bridge if bridge is not None else "no bridge_summary.json (the bridge did not exit normally)",
        "fake": {
            k: face.get(k)
            for k in (
                "counts",
                "rejected",
                "last_error",
                "fsm_id",
                "weight",
                "builtin_controller",
                "lcm_commands_ignored",
                "echo_timeouts",
            )
        }
        if face
        else None,
    }
