"""The two image sizes each have one definition, read everywhere else: the head camera's render
size (config/robot/g1.yaml ``camera.width_px/height_px``: the sim renders it, the policy client
expects it) and the policy's input size (config/policy.yaml ``input.image_size_px``: the LeRobot
export, the view-aligned human frames, what an openpi client sends). Checked by editing each in a
copy of config/ and reading every consumer in a fresh process."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[2]

READ = """
import json
from egohumanoid.align.view.config import load_view_config
from egohumanoid.deploy.policy_client import load_client_config
from egohumanoid.formats import lerobot_core
from egohumanoid.model.parse import head_camera_size
from egohumanoid.policy.openpi.remote import RemoteConfig
from egohumanoid.policy_input import IMAGE_SIZE_PX
from egohumanoid.sim.config import load_sim_config
sim = load_sim_config()
print(json.dumps({"policy": [IMAGE_SIZE_PX, lerobot_core.IMAGE_SIZE, list(load_view_config().out_hw),
                             RemoteConfig().resize_image],
                  "camera": [list(head_camera_size()), [sim.camera.width, sim.camera.height],
                             load_client_config().check_image_size]}))
"""


def _read(home: Path | None) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "EGOHUMANOID_HOME"}
    if home is not None:
        env["EGOHUMANOID_HOME"] = str(home)
    r = subprocess.run([sys.executable, "-c", READ], env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_defaults():
    got = _read(None)
    assert got["policy"] == [224, 224, [224, 224], True]
    assert got["camera"] == [[224, 224], [224, 224], True]


def test_each_size_is_read_from_its_one_definition(tmp_path):
    home = tmp_path / "home"
    shutil.copytree(REPO / "config", home / "config")
    (home / "models").symlink_to(REPO / "models")
    (home / "pyproject.toml").write_text("")
    pol = home / "config" / "policy.yaml"
    pol.write_text(pol.read_text().replace("image_size_px: 224", "image_size_px: 160", 1))
    robot = home / "config" / "robot" / "g1.yaml"
    text = robot.read_text()
    assert "width_px: 224" in text and "height_px: 224" in text
    robot.write_text(text.replace("width_px: 224", "width_px: 200", 1).replace("height_px: 224", "height_px: 120", 1))
    assert yaml.safe_load(robot.read_text())["camera"]["width_px"] == 200
    got = _read(home)
    assert got["policy"] == [160, 160, [160, 160], True]
    assert got["camera"] == [[200, 120], [200, 120], True]
