"""Where the project's files are: config/, models/ (the "home"), and the C++ build.

The home is, first match wins:

1. ``EGOHUMANOID_HOME``: a folder holding ``config/`` and ``models/`` (a checkout, or a copy);
2. the checkout this module runs from (``python/egohumanoid/paths.py`` -> ``../../``), when it has
   ``config/`` and ``pyproject.toml`` (the editable / PYTHONPATH way of working);
3. the copy shipped inside the installed package (``egohumanoid/_home/``, written by setup.py at
   ``pip install .``).

The C++ build (``bin/ego_controller``, ``lib/libegohumanoid_c.so``) is ``EGOHUMANOID_BUILD_DIR``,
else ``<checkout>/build`` for a checkout, else the build folder recorded at install time
(``egohumanoid/_home/build_dir.txt``: the checkout's ``build/``, or ``EGOHUMANOID_BUILD_DIR`` as
it was when ``pip install .`` ran).
"""

from __future__ import annotations

import os
from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent
_CHECKOUT = _PACKAGE_DIR.parents[1]
#: The copy of config/ and models/ shipped in a (non-editable) installed package.
INSTALLED_HOME = _PACKAGE_DIR / "_home"


def _is_checkout(root: Path) -> bool:
    return (root / "config").is_dir() and (root / "pyproject.toml").is_file()


def _find_home() -> tuple[Path, str]:
    env = os.environ.get("EGOHUMANOID_HOME")
    if env:
        home = Path(env).expanduser().resolve()
        if not (home / "config").is_dir():
            raise RuntimeError(
                f"EGOHUMANOID_HOME={env} has no config/ folder: point it at a checkout of the "
                "project (or a folder with its config/ and models/), or unset it"
            )
        return home, "EGOHUMANOID_HOME"
    if _is_checkout(_CHECKOUT):
        return _CHECKOUT, "checkout"
    if (INSTALLED_HOME / "config").is_dir():
        return INSTALLED_HOME, "installed"
    raise RuntimeError(
        f"egohumanoid cannot find its config/: {_CHECKOUT} is not a checkout and the package has no "
        f"{INSTALLED_HOME} (install with `pip install .` from a checkout, or set EGOHUMANOID_HOME)"
    )


#: The folder holding config/ and models/; processes run with it as working directory, and
#: relative paths in config files are relative to it. In a checkout, the repository root.
REPO_ROOT, HOME_KIND = _find_home()
CONFIG_DIR = REPO_ROOT / "config"
MODELS_DIR = REPO_ROOT / "models"


def _find_build_dir() -> Path:
    env = os.environ.get("EGOHUMANOID_BUILD_DIR")
    if env:
        return Path(env).expanduser().resolve()
    if HOME_KIND != "installed":
        return REPO_ROOT / "build"
    recorded = INSTALLED_HOME / "build_dir.txt"
    if recorded.is_file():
        return Path(recorded.read_text().strip())
    return REPO_ROOT / "build"  # missing: build_binary() and the native library say so when used


#: The CMake build directory (see the module docstring); override with EGOHUMANOID_BUILD_DIR.
BUILD_DIR = _find_build_dir()
if "EGOHUMANOID_BUILD_DIR" in os.environ:  # children (which run in REPO_ROOT) get the absolute path
    os.environ["EGOHUMANOID_BUILD_DIR"] = str(BUILD_DIR)
#: Unitree's reference material, present only in the development workspace.
SHARED_REFERENCE_DIR = Path(os.environ.get("EGOHUMANOID_SHARED_DIR", REPO_ROOT.parent / "shared")) / "reference"


def config_path(*parts: str) -> Path:
    """Path of a file under config/, with a clear error when it is missing."""
    p = CONFIG_DIR.joinpath(*parts)
    if not p.exists():
        raise FileNotFoundError(
            f"config file {p} not found (home {REPO_ROOT}, found as {HOME_KIND}; "
            "is the checkout complete, or does EGOHUMANOID_HOME point at the right folder?)"
        )
    return p


def build_binary(name: str) -> Path:
    """Path of an executable built by CMake into build/bin, with a hint when it is missing."""
    p = BUILD_DIR / "bin" / name
    if not p.exists():
        raise FileNotFoundError(
            f"{p} not found: build the C++ code first (make build), or set EGOHUMANOID_BUILD_DIR to a build folder"
        )
    return p


def default_runs_dir() -> Path:
    """Where runs are recorded by default: <checkout>/runs in a checkout, ./runs otherwise (an
    installed package's home is not a place to write to)."""
    return Path.cwd() / "runs" if HOME_KIND == "installed" else REPO_ROOT / "runs"
