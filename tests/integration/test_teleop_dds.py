"""``egohumanoid teleop --robot dds``: the scripted controller move drives the wrist through the
controller, ``ego_dds_bridge`` and the DDS fake G1 (lock-step), as it does in process."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from egohumanoid.capture.controls import REST
from egohumanoid.cli import main as cli_main
from egohumanoid.paths import BUILD_DIR

pytestmark = [pytest.mark.integration, pytest.mark.slow]
pytest.importorskip("cyclonedds", reason="cyclonedds-python is built by scripts/setup.sh")
if not (BUILD_DIR / "bin" / "ego_dds_bridge").exists():
    pytest.skip("ego_dds_bridge is not built (needs Cyclone DDS: scripts/setup.sh)", allow_module_level=True)


def test_teleop_through_the_dds_bridge_moves_the_wrist(tmp_path, lcm_netns):
    R = REST["right_controller"]
    controls = [
        {"t": 0.0, "left_grip": 1, "right_grip": 1, "right_controller": R},
        {"t": 0.5, "right_controller": R},
        {"t": 1.5, "right_controller": [R[0], R[1] + 0.05, R[2] - 0.10, *R[3:]]},  # 10 cm forward, 5 cm up
    ]
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(controls))
    src = f"sim:static,controls={tmp_path / 'c.yaml'}"
    assert cli_main(["teleop", "--robot", "dds", "--source", src, "--out", str(tmp_path / "s"), "--duration", "3"]) == 0
    rep = json.loads((tmp_path / "s" / "run" / "report.json").read_text())
    assert rep["run"]["robot"] == "dds"
    w0, w1 = (np.array(rep[k]["right"]["pos"]) for k in ("initial_wrists_base", "final_wrists_base"))
    assert np.linalg.norm(w1 - (w0 + [0.10, 0.0, 0.05])) < 0.01
    l0, l1 = (np.array(rep[k]["left"]["pos"]) for k in ("initial_wrists_base", "final_wrists_base"))
    assert np.linalg.norm(l1 - l0) < 0.01
