"""Packaging hook (the rest is in pyproject.toml): a non-editable install (``pip install .``) ships a
copy of config/ and models/ inside the package (egohumanoid/_home/) and records the C++ build folder
(EGOHUMANOID_BUILD_DIR at install time, else this checkout's build/) in _home/build_dir.txt, so the
installed package works from any folder (see python/egohumanoid/paths.py). An editable install
needs neither: it runs from the checkout."""

import os
import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent


class BuildPyWithHome(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        home = Path(self.build_lib) / "egohumanoid" / "_home"
        if home.exists():
            shutil.rmtree(home)
        for d in ("config", "models"):
            shutil.copytree(ROOT / d, home / d, ignore=shutil.ignore_patterns("__pycache__"))
        build_dir = Path(os.environ.get("EGOHUMANOID_BUILD_DIR", ROOT / "build")).resolve()
        (home / "build_dir.txt").write_text(f"{build_dir}\n")
        if not (ROOT / "python" / "egolcm" / "__init__.py").exists():
            self.warn("python/egolcm (the generated LCM types) is missing: build the C++ code (make build) "
                      "before installing, or the LCM parts of the package will not import")


# setuptools' own scratch folder: not build/, which is the CMake build (its lib/ holds the C library).
setup(cmdclass={"build_py": BuildPyWithHome}, options={"build": {"build_base": "build-python"}})
