"""Generate (or check) the committed model files from the spec."""

from __future__ import annotations

import difflib
from pathlib import Path

from egohumanoid.model.mjcf import ROBOT_FILE, SCENE_FILE, robot_mjcf, scene_mjcf
from egohumanoid.model.spec import RobotSpec, load_robot_spec
from egohumanoid.model.urdf import URDF_FILE, robot_urdf
from egohumanoid.paths import MODELS_DIR

#: Default output folder of the G1 model files.
DEFAULT_OUT_DIR = MODELS_DIR / "g1"


def generated_files(spec: RobotSpec | None = None) -> dict[str, str]:
    """File name -> text of every generated model file."""
    spec = spec or load_robot_spec()
    return {ROBOT_FILE: robot_mjcf(spec), URDF_FILE: robot_urdf(spec), SCENE_FILE: scene_mjcf(spec)}


def write(out_dir: Path = DEFAULT_OUT_DIR, spec: RobotSpec | None = None) -> list[Path]:
    """Write the generated files into ``out_dir``; returns their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in generated_files(spec).items():
        p = out_dir / name
        p.write_text(text)
        paths.append(p)
    return paths


def check(out_dir: Path = DEFAULT_OUT_DIR, spec: RobotSpec | None = None) -> list[str]:
    """Differences between the files in ``out_dir`` and what the spec generates (empty = up to date)."""
    problems = []
    for name, text in generated_files(spec).items():
        p = out_dir / name
        if not p.exists():
            problems.append(f"{p} is missing")
            continue
        have = p.read_text()
        if have != text:
            diff = list(difflib.unified_diff(have.splitlines(), text.splitlines(), str(p), "generated", lineterm="", n=1))
            problems.append(f"{p} differs from the spec's output:\n" + "\n".join(diff[:40]))
    return problems
