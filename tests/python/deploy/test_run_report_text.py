"""`egohumanoid run`'s printed summary (deploy/run_cli.py ``format_report``): why the controller left
RUNNING is said (the status's ``mode_reason``, kept in the report's ``mode_changes``)."""

from __future__ import annotations

from egohumanoid.deploy.run_cli import format_report


def _report(mode_changes):
    return {
        "run": {"policy": "scripted:walk", "scene": "lab_empty", "run_dir": "/tmp/run"},
        "latency": {"camera_to_first_joint_command_ms": {}},
        "mode_changes": mode_changes,
    }


def test_the_summary_says_why_the_controller_left_running():
    changes = [
        {"timestamp_us": 0, "mode": "IDLE", "since_us": 0, "reason": ""},
        {"timestamp_us": 20_000, "mode": "RUNNING", "since_us": 18_000, "reason": "IDLE -> RUNNING: start"},
        {"timestamp_us": 900_000, "mode": "HOLD", "since_us": 898_000, "reason": "RUNNING -> HOLD: no fresh chunk"},
        {"timestamp_us": 960_000, "mode": "RUNNING", "since_us": 958_000, "reason": "HOLD -> RUNNING: resume"},
        {"timestamp_us": 990_000, "mode": "ESTOP", "since_us": 988_000, "reason": "RUNNING -> ESTOP: operator ESTOP"},
    ]
    text = format_report(_report(changes))
    assert "left RUNNING 2 time(s); first: RUNNING -> HOLD: no fresh chunk" in text, text
    assert "left RUNNING" not in format_report(_report(changes[:2]))
