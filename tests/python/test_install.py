"""A non-editable install works away from the checkout: ``pip install .`` (no deps, no build
isolation, no index: the dependencies come from this interpreter's environment through a .pth file)
of a copy of the sources into a fresh venv, the copy deleted, then ``egohumanoid demo`` from an
empty folder. The package must find config/ and models/ in its shipped copy (egohumanoid/_home),
the C++ build through the folder recorded at install time, and record the run under ./runs."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from egohumanoid.paths import BUILD_DIR

REPO = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def _run(cmd, **kw):
    r = subprocess.run(cmd, capture_output=True, text=True, **kw)
    assert r.returncode == 0, f"{cmd}: rc {r.returncode}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    return r


def test_installed_package_runs_the_demo_from_another_folder(tmp_path):
    if not (BUILD_DIR / "bin" / "ego_controller").exists() or not (REPO / "python" / "egolcm").is_dir():
        pytest.skip(f"the C++ build ({BUILD_DIR}) and the generated LCM types are needed (make build)")
    src, venv, work = tmp_path / "src", tmp_path / "venv", tmp_path / "work"
    # what a package build reads: not the environments (.venv, .venv-lerobot: 2 and 8 GB), builds, runs or
    # datasets, and links are copied as links (a checkout's link to a data folder is not followed: this copy
    # of an 8 GB .venv-lerobot link filled the disk)
    shutil.copytree(
        REPO,
        src,
        symlinks=True,
        ignore=shutil.ignore_patterns(
            ".git",
            ".venv*",
            "build*",
            "third_party",
            "runs",
            "datasets",
            "__pycache__",
            "*.egg-info",
            "tests",
            ".helpers",
            ".pytest_cache",
        ),
    )
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], timeout=120)
    py = venv / "bin" / "python"
    purelib = Path(_run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip())
    (purelib / "_egohumanoid_test_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("PYTHONPATH", "EGOHUMANOID_BUILD_DIR", "EGOHUMANOID_HOME", "EGOHUMANOID_LIB", "PYTHONHOME")
    }
    env["PATH"] = f"{venv / 'bin'}:{env.get('PATH', '')}:{Path(sys.executable).parent}"  # lcm-logger of the deps
    _run(
        [str(py), "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation", "--no-index", str(src)],
        cwd=src,
        timeout=300,
        env={**env, "EGOHUMANOID_BUILD_DIR": str(BUILD_DIR)},
    )
    shutil.rmtree(src)  # nothing may come from the sources any more

    work.mkdir()
    where = _run(
        [
            str(py),
            "-c",
            "import egohumanoid.paths as p, egolcm; print(p.__file__, p.HOME_KIND, p.BUILD_DIR,"
            " p.config_path('controller.yaml'), (p.MODELS_DIR / 'g1' / 'g1_29dof_dex3.urdf').is_file())",
        ],
        cwd=work,
        env=env,
        timeout=60,
    ).stdout.split()
    assert where[0].startswith(str(venv)) and where[1] == "installed" and where[2] == str(BUILD_DIR), where
    assert where[3].startswith(str(venv)) and where[4] == "True", where

    r = _run([str(venv / "bin" / "egohumanoid"), "demo"], cwd=work, env=env, timeout=600)
    results = list((work / "runs").glob("demo-*/results.json"))
    assert len(results) == 1, (r.stdout[-2000:], sorted(work.rglob("*"))[:20])
    res = json.loads(results[0].read_text())
    pol = res["policies"][0]
    assert res["task"] == "pillow_placement" and pol["label"] == "oracle" and pol["errors"] == 0, pol
    assert pol["per_trial"][0]["success"], pol["per_trial"][0]  # the oracle does the task
    assert "carry passed" in r.stdout and "place passed" in r.stdout, r.stdout[-2000:]
    assert Path(pol["videos"][0]).stat().st_size > 50_000
