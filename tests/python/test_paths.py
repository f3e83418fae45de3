"""egohumanoid.paths resolves the home (config/, models/) and the C++ build as its docstring says:
EGOHUMANOID_HOME first (with a clear error when it has no config/), else the checkout; the build
from EGOHUMANOID_BUILD_DIR, else the home's build/. Each case in a fresh interpreter."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SHOW = "import egohumanoid.paths as p; print(p.REPO_ROOT, p.HOME_KIND, p.CONFIG_DIR, p.BUILD_DIR, sep='\\n')"


def _paths(**env_over):
    env = {k: v for k, v in os.environ.items() if k not in ("EGOHUMANOID_HOME", "EGOHUMANOID_BUILD_DIR")}
    env.update(env_over)
    return subprocess.run([sys.executable, "-c", SHOW], env=env, capture_output=True, text=True, timeout=60)


def test_checkout_is_the_default_home():
    r = _paths()
    assert r.returncode == 0, r.stderr
    root, kind, config, build = r.stdout.split("\n")[:4]
    assert (root, kind, config, build) == (str(REPO), "checkout", str(REPO / "config"), str(REPO / "build"))


def test_egohumanoid_home_and_build_dir_override(tmp_path):
    home = tmp_path / "home"
    shutil.copytree(REPO / "config", home / "config")
    r = _paths(EGOHUMANOID_HOME=str(home), EGOHUMANOID_BUILD_DIR=str(tmp_path / "b"))
    assert r.returncode == 0, r.stderr
    root, kind, config, build = r.stdout.split("\n")[:4]
    assert (root, kind, config, build) == (str(home), "EGOHUMANOID_HOME", str(home / "config"), str(tmp_path / "b"))


def test_a_home_without_config_is_a_clear_error(tmp_path):
    r = _paths(EGOHUMANOID_HOME=str(tmp_path))
    assert r.returncode != 0
    assert f"EGOHUMANOID_HOME={tmp_path} has no config/ folder" in r.stderr
