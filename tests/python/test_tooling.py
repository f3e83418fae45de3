"""The Makefile's targets exist (every .PHONY name is a rule; `make test` is test-cpp + test-python)
and CI runs the tests with CI=true. Dry runs only (make -n): nothing is built or installed."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _dry(target: str) -> str:
    if shutil.which("make") is None:
        pytest.skip("`make` is not installed")
    r = subprocess.run(
        ["make", "-n", "--no-print-directory", target],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
        env={k: v for k, v in os.environ.items() if not k.startswith("MAKE")},
    )
    assert r.returncode == 0, f"make -n {target}: {r.stderr}"
    return r.stdout


def test_every_phony_target_exists():
    phony = re.search(r"^\.PHONY:(.*)$", (REPO / "Makefile").read_text(), re.M)[1].split()
    assert {"test", "test-cpp", "test-python", "demo"} <= set(phony)
    for t in phony:
        _dry(t)


def test_test_is_cpp_then_python():
    cpp, py, both = _dry("test-cpp"), _dry("test-python"), _dry("test")
    assert "ctest" in cpp and "pytest" not in cpp
    assert "pytest" in py and "ctest" not in py
    assert both.index("ctest") < both.index("pytest")


def test_ci_script_sets_ci_true():
    text = (REPO / ".ci" / "run").read_text()
    assert re.search(r'export CI="\$\{CI:-true\}"', text) and "make test" in text


def test_every_command_module_imports_and_has_its_interface():
    """Each line of the CLI's COMMANDS table names a module that exists here (a stale path would
    turn the command into 'unrecognized arguments') and defines add_arguments and main; no
    (group, name) is listed twice."""
    import importlib

    from egohumanoid import cli

    src = (REPO / "python" / "egohumanoid" / "cli.py").read_text()
    for (group, name), (module, _) in cli.COMMANDS.items():
        key = f'({group!r}, "{name}")' if group is None else f'("{group}", "{name}")'
        assert src.count(key.replace("'", '"').replace('"None"', "None")) == 1, f"{group} {name} listed twice"
        mod = importlib.import_module(module)
        assert callable(getattr(mod, "add_arguments", None)) and callable(getattr(mod, "main", None)), module
