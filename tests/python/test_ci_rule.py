"""The CI rule of tests/conftest.py: with CI=true a missing C++ build fails the run instead of turning
into skips and a green run; optional extras still skip. Runs pytest in a subprocess on real test
files with EGOHUMANOID_BUILD_DIR pointing at an empty folder, and reads the outcomes from JUnit XML."""

from __future__ import annotations

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
NEEDS_BUILD = "tests/python/test_spec.py::test_cpp_layout_matches_python_spec"
OPTIONAL_EXTRA = "tests/python/align/view/test_view_inpaint.py::test_sd2_real_pipeline_when_installed"


def _outcomes(tmp_path: Path, ci: str | None) -> tuple[int, dict[str, str]]:
    empty = tmp_path / "empty_build"
    empty.mkdir(exist_ok=True)
    xml = tmp_path / f"ci_{ci}.xml"
    env = {k: v for k, v in os.environ.items() if k not in ("CI", "EGOHUMANOID_LIB")}
    env["EGOHUMANOID_BUILD_DIR"] = str(empty)
    if ci is not None:
        env["CI"] = ci
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            f"--junitxml={xml}",
            NEEDS_BUILD,
            OPTIONAL_EXTRA,
        ],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    out = {}
    for case in ET.parse(xml).getroot().iter("testcase"):
        kinds = [c.tag for c in case if c.tag in ("failure", "error", "skipped")]
        out[case.get("name")] = kinds[0] if kinds else "passed"
    return p.returncode, out


def test_missing_build_fails_under_ci_and_skips_otherwise(tmp_path):
    rc, got = _outcomes(tmp_path, "true")
    assert rc != 0, got
    assert got["test_cpp_layout_matches_python_spec"] in ("failure", "error"), got
    sd2 = got["test_sd2_real_pipeline_when_installed"]
    assert sd2 in ("skipped", "passed"), got  # optional: skips when diffusers / weights are absent

    rc, got = _outcomes(tmp_path, None)
    assert rc == 0, got
    assert got["test_cpp_layout_matches_python_spec"] == "skipped", got
