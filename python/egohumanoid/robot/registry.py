"""The robot kinds ``egohumanoid run --robot`` chooses between, by name."""

from __future__ import annotations

from egohumanoid.robot.base import Robot
from egohumanoid.robot.fake_dds import FakeDdsRobot
from egohumanoid.robot.fake_lcm import FakeLcmRobot

ROBOTS: dict[str, Robot] = {r.name: r for r in (FakeLcmRobot(), FakeDdsRobot())}


def get_robot(name: str) -> Robot:
    """The kind called ``name``; ValueError naming the kinds otherwise."""
    try:
        return ROBOTS[name]
    except (KeyError, TypeError):
        raise ValueError(f"robot must be {' or '.join(map(repr, ROBOTS))}, got {name!r}") from None


def robots_help() -> str:
    """--robot's help: each kind with its line."""
    return "; ".join(f"{r.name}: {r.help}" for r in ROBOTS.values())
