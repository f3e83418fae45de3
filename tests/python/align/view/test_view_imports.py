"""Every module of egohumanoid.align.view imports on its own, in a fresh interpreter, and none of
them imports through the package's ``__init__`` (``from egohumanoid.align.view import camera``
only worked because ``__init__`` happened to import camera first)."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

import egohumanoid.align.view as view_pkg

PKG_DIR = Path(view_pkg.__file__).parent
MODULES = sorted(p.stem for p in PKG_DIR.glob("*.py") if p.stem != "__init__")


def test_no_module_imports_through_the_package():
    offenders = []
    for name in MODULES:
        tree = ast.parse((PKG_DIR / f"{name}.py").read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module == "egohumanoid.align.view":
                offenders.append(
                    f"{name}.py:{node.lineno} from egohumanoid.align.view import "
                    + ", ".join(a.name for a in node.names)
                )
    assert not offenders, "import the submodule directly:\n" + "\n".join(offenders)


@pytest.mark.parametrize("module", MODULES)
def test_module_imports_in_a_fresh_interpreter(module):
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    out = subprocess.run(
        [sys.executable, "-c", f"import egohumanoid.align.view.{module}"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
