"""Where the project's files are: the repository root, config/, models/, the C++ build."""

from __future__ import annotations

import os
from pathlib import Path

#: Repository root (python/egohumanoid/paths.py -> ../../).
REPO_ROOT = Path(__file__).resolve().parents[2]
CONFIG_DIR = REPO_ROOT / "config"
MODELS_DIR = REPO_ROOT / "models"
#: The CMake build directory; override with EGOHUMANOID_BUILD_DIR.
BUILD_DIR = Path(os.environ.get("EGOHUMANOID_BUILD_DIR", REPO_ROOT / "build")).resolve()
if "EGOHUMANOID_BUILD_DIR" in os.environ:  # children (which run in the repo root) get the absolute path
    os.environ["EGOHUMANOID_BUILD_DIR"] = str(BUILD_DIR)
#: Unitree's reference material, present only in the development workspace.
SHARED_REFERENCE_DIR = Path(os.environ.get("EGOHUMANOID_SHARED_DIR", REPO_ROOT.parent / "shared")) / "reference"


def config_path(*parts: str) -> Path:
    """Path of a file under config/, with a clear error when it is missing."""
    p = CONFIG_DIR.joinpath(*parts)
    if not p.exists():
        raise FileNotFoundError(f"config file {p} not found (is the repository checkout complete?)")
    return p


def build_binary(name: str) -> Path:
    """Path of an executable built by CMake into build/bin, with a hint when it is missing."""
    p = BUILD_DIR / "bin" / name
    if not p.exists():
        raise FileNotFoundError(f"{p} not found: build the C++ code first (make build)")
    return p
