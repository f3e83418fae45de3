"""Generate (or check) the committed files from the specs: models/g1 and the C++ joint tables from
config/robot/g1.yaml, the C++ action-space constants from config/action_space.yaml."""

from __future__ import annotations

import difflib
from pathlib import Path

from egohumanoid.model.cpp_action_spec import HEADER_NAME as ACTION_SPEC_HEADER_NAME
from egohumanoid.model.cpp_action_spec import cpp_action_spec
from egohumanoid.model.cpp_tables import HEADER_NAME as TABLES_HEADER_NAME
from egohumanoid.model.cpp_tables import cpp_tables
from egohumanoid.model.mjcf import ROBOT_FILE, SCENE_FILE, robot_mjcf, scene_mjcf
from egohumanoid.model.parse import load_robot_spec
from egohumanoid.model.schema import RobotSpec
from egohumanoid.model.urdf import URDF_FILE, robot_urdf
from egohumanoid.paths import MODELS_DIR, REPO_ROOT

#: Default output folder of the G1 model files.
DEFAULT_OUT_DIR = MODELS_DIR / "g1"
#: Default folder of the generated C++ headers.
DEFAULT_CPP_DIR = REPO_ROOT / "cpp" / "include" / "egohumanoid" / "generated"
#: Default path of the generated C++ joint tables.
DEFAULT_CPP_HEADER = DEFAULT_CPP_DIR / TABLES_HEADER_NAME
#: Default path of the generated C++ action-space constants.
DEFAULT_ACTION_SPEC_HEADER = DEFAULT_CPP_DIR / ACTION_SPEC_HEADER_NAME


def generated_files(
    spec: RobotSpec | None = None,
    out_dir: Path = DEFAULT_OUT_DIR,
    cpp_dir: Path = DEFAULT_CPP_DIR,
    cpp_header: Path | None = None,
) -> dict[Path, str]:
    """Path -> text of every generated file: the model files in ``out_dir``, the C++ headers in
    ``cpp_dir`` (``cpp_header``: another path for the joint tables)."""
    spec = spec or load_robot_spec()
    return {
        out_dir / ROBOT_FILE: robot_mjcf(spec),
        out_dir / URDF_FILE: robot_urdf(spec),
        out_dir / SCENE_FILE: scene_mjcf(spec),
        (cpp_header or cpp_dir / TABLES_HEADER_NAME): cpp_tables(spec),
        cpp_dir / ACTION_SPEC_HEADER_NAME: cpp_action_spec(),
    }


def write(
    out_dir: Path = DEFAULT_OUT_DIR,
    spec: RobotSpec | None = None,
    cpp_dir: Path = DEFAULT_CPP_DIR,
    cpp_header: Path | None = None,
) -> list[Path]:
    """Write the generated files; returns their paths."""
    paths = []
    for p, text in generated_files(spec, out_dir, cpp_dir, cpp_header).items():
        p.parent.mkdir(parents=True, exist_ok=True)
        if p.exists() and p.read_text() == text:
            paths.append(p)
            continue  # unchanged: keep its mtime, so the C++ build does not recompile for nothing
        tmp = p.with_name(p.name + ".tmp")
        tmp.write_text(text)
        tmp.replace(p)  # atomic: a reader (a test, the build) never sees half a file
        paths.append(p)
    return paths


def check(
    out_dir: Path = DEFAULT_OUT_DIR,
    spec: RobotSpec | None = None,
    cpp_dir: Path = DEFAULT_CPP_DIR,
    cpp_header: Path | None = None,
) -> list[str]:
    """Differences between the files on disk and what the specs generate (empty = up to date)."""
    problems = []
    for p, text in generated_files(spec, out_dir, cpp_dir, cpp_header).items():
        if not p.exists():
            problems.append(f"{p} is missing")
            continue
        have = p.read_text()
        if have != text:
            diff = list(
                difflib.unified_diff(have.splitlines(), text.splitlines(), str(p), "generated", lineterm="", n=1)
            )
            problems.append(f"{p} differs from the spec's output:\n" + "\n".join(diff[:40]))
    return problems
