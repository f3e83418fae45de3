"""``--robot sim``: the MuJoCo fake G1 speaking LCM itself (sim/node.py), the default."""

from __future__ import annotations

from egohumanoid.robot.base import Robot


class FakeLcmRobot(Robot):
    name = "sim"
    help = "the fake G1 on LCM"
    body_module = "egohumanoid.sim.node"
