"""``--robot dds``: controller -> LCM -> ego_dds_bridge -> DDS -> the MuJoCo fake's DDS face
(robot/dds/node.py); the bridge is the one a real G1 uses (docs/real_g1.md)."""

from __future__ import annotations

from pathlib import Path

from egohumanoid.paths import BUILD_DIR
from egohumanoid.robot.base import Process, Robot
from egohumanoid.robot.dds.report import dds_section


class FakeDdsRobot(Robot):
    name = "dds"
    help = "controller -> LCM -> ego_dds_bridge -> DDS -> the fake's DDS face"
    body_module = "egohumanoid.robot.dds.node"

    def links(self, run) -> list[Process]:
        """ego_dds_bridge: LCM commands -> DDS, DDS state -> LCM; ready once its DDS entities exist
        (it prints its configuration line)."""
        exe = BUILD_DIR / "bin" / "ego_dds_bridge"
        if not exe.exists():
            raise FileNotFoundError(f"{exe} not found: build with Cyclone DDS installed (scripts/setup.sh)")
        argv = (
            str(exe),
            "--config",
            str(run.bridge_config),
            "--lcm-url",
            run.lcm_url,
            "--channel-suffix",
            run.suffix,
            "--clock",
            "sim" if run.lockstep else "wall",
            "--summary",
            str(run.run_dir / "bridge_summary.json"),
        )
        return [Process("bridge", argv, ready_line="ego_dds_bridge: mode", what="ego_dds_bridge")]

    def report(self, run_dir: Path) -> dict:
        return {"dds": dds_section(run_dir)}
