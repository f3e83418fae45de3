"""The C++ apps read their command lines strictly (cpp/apps/cli_args.hpp): a bad value
is an error with the usage and exit status 2, never a silent default (``atof("abc")`` was 0 = run forever)."""

from __future__ import annotations

import subprocess

import pytest

from egohumanoid.paths import BUILD_DIR

APPS = ("ego_controller", "ego_dds_bridge")
CASES = [
    (["--duration-s", "abc"], "--duration-s needs a number >= 0, got 'abc'"),
    (["--duration-s", "-1"], "--duration-s needs a number >= 0, got '-1'"),
    (["--duration-s", "5s"], "--duration-s needs a number >= 0, got '5s'"),
    (["--clock", "gps"], "--clock must be 'wall' or 'sim', got 'gps'"),
    (["--config"], "--config needs a value"),
    (["--bogus"], "unknown argument '--bogus'"),
]


@pytest.mark.parametrize("app", APPS)
@pytest.mark.parametrize("argv,message", CASES)
def test_bad_arguments_exit_2_with_the_reason_and_usage(app, argv, message):
    exe = BUILD_DIR / "bin" / app
    if not exe.exists():
        pytest.skip(f"{exe} is not built (make build)")
    r = subprocess.run([str(exe), *argv], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2, r.stderr
    assert f"{app}: {message}" in r.stderr and f"usage: {app} [--config PATH]" in r.stderr, r.stderr
