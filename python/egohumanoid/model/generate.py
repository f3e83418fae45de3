"""Generate (or check) the committed model files from the spec: models/g1 and the C++ tables."""

from __future__ import annotations

import difflib
from pathlib import Path

from egohumanoid.model.cpp_tables import cpp_tables
from egohumanoid.model.mjcf import ROBOT_FILE, SCENE_FILE, robot_mjcf, scene_mjcf
from egohumanoid.model.parse import load_robot_spec
from egohumanoid.model.schema import RobotSpec
from egohumanoid.model.urdf import URDF_FILE, robot_urdf
from egohumanoid.paths import MODELS_DIR, REPO_ROOT

#: Default output folder of the G1 model files.
DEFAULT_OUT_DIR = MODELS_DIR / "g1"
#: Default path of the generated C++ joint tables.
DEFAULT_CPP_HEADER = REPO_ROOT / "cpp" / "include" / "egohumanoid" / "generated" / "g1_tables.hpp"


def generated_files(spec: RobotSpec | None = None, out_dir: Path = DEFAULT_OUT_DIR,
                    cpp_header: Path = DEFAULT_CPP_HEADER) -> dict[Path, str]:
    """Path -> text of every generated file."""
    spec = spec or load_robot_spec()
    return {out_dir / ROBOT_FILE: robot_mjcf(spec), out_dir / URDF_FILE: robot_urdf(spec),
            out_dir / SCENE_FILE: scene_mjcf(spec), cpp_header: cpp_tables(spec)}


def write(out_dir: Path = DEFAULT_OUT_DIR, spec: RobotSpec | None = None,
          cpp_header: Path = DEFAULT_CPP_HEADER) -> list[Path]:
    """Write the generated files; returns their paths."""
    paths = []
    for p, text in generated_files(spec, out_dir, cpp_header).items():
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
        paths.append(p)
    return paths


def check(out_dir: Path = DEFAULT_OUT_DIR, spec: RobotSpec | None = None,
          cpp_header: Path = DEFAULT_CPP_HEADER) -> list[str]:
    """Differences between the files on disk and what the spec generates (empty = up to date)."""
    problems = []
    for p, text in generated_files(spec, out_dir, cpp_header).items():
        if not p.exists():
            problems.append(f"{p} is missing")
            continue
        have = p.read_text()
        if have != text:
            diff = list(difflib.unified_diff(have.splitlines(), text.splitlines(), str(p), "generated", lineterm="", n=1))
            problems.append(f"{p} differs from the spec's output:\n" + "\n".join(diff[:40]))
    return problems
