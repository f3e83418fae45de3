"""The interface of a robot kind: which processes of a run are the robot's.

The launcher (deploy/launcher.py) starts a run in this order: the recorder, the controller, the
robot's links (``links``: processes between the controller and the robot, e.g. ego_dds_bridge; each
is waited for until its log shows its ready line), the policy client, then the robot's body
(``body_module``, run with ``python -m``: the process whose successful end ends the run; the
launcher gives it the scene, duration, lock-step and sim options). It stops the body first and the
links after the controller. ``report`` gives the robot's sections of report.json.

A real G1 would be a kind whose link is the bridge with the robot's config and which has no body
process; ``egohumanoid run`` does not offer one (the bridge must then run outside the run's private
network namespace, and nothing would end the run: docs/real_g1.md starts it by hand).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar


@dataclass(frozen=True)
class Process:
    """A process the launcher starts for a robot and waits for until it is ready."""

    name: str  # the launcher's name for it; its log is <name>.log in the run directory
    argv: tuple[str, ...]
    ready_line: str  # its log shows this once it is ready
    what: str  # how messages name it ("ego_dds_bridge not ready within 30 s")
    ready_s: float = 30.0  # how long it may take to get ready [s]


class Robot:
    """One kind of robot; the subclasses set the class attributes and override what they need."""

    name: ClassVar[str]  # the --robot value
    help: ClassVar[str]  # one line for --robot's help
    body_module: ClassVar[str]  # the robot's own process (python -m MODULE, sim/node.py's arguments)

    def links(self, run) -> list[Process]:
        """The processes between the controller and the robot, started in order before the policy
        client (none by default). ``run``: the launcher's RunSpec (run_dir, lcm_url, suffix,
        lockstep, bridge_config, ...). Raises FileNotFoundError when one cannot be started."""
        return []

    def report(self, run_dir: Path) -> dict:
        """This robot's sections of report.json, read from the run directory (none by default)."""
        return {}
