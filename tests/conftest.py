"""Shared test set-up: headless MuJoCo rendering for every test, whatever imports mujoco first; and
the CI rule for skips.

The CI rule: with ``CI=true`` (what CI services set; .ci/run sets it too) a skipped test or module
is a failure, because a missing C++ build, missing models, a missing network namespace or a missing
required package must turn the run red, not into skips and a green run. Only optional extras may
skip there: a skip whose reason starts with ``optional:`` (MoGe and SD2 weights, the shared
reference material beside the checkout). Outside CI every skip stays a skip, with its reason.
"""

import contextlib
import os
import subprocess

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

#: Prefix of the reason of a skip that CI accepts (an optional extra is absent).
OPTIONAL = "optional:"


def _ci() -> bool:
    return os.environ.get("CI", "").strip().lower() in ("true", "1", "yes")


def _skip_reason(rep) -> str:
    lr = rep.longrepr
    reason = lr[2] if isinstance(lr, tuple) and len(lr) == 3 else str(lr)
    return reason.removeprefix("Skipped: ")


def _fail_skips_in_ci(rep) -> None:
    if not _ci() or not rep.skipped or hasattr(rep, "wasxfail"):
        return
    reason = _skip_reason(rep)
    if reason.startswith(OPTIONAL):
        return
    rep.outcome = "failed"
    rep.longrepr = (
        f"CI=true: skipped ({reason}); in CI only optional extras may skip (reason prefixed "
        f"'{OPTIONAL}'): build, models, network namespace and required packages must be present"
    )


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    _fail_skips_in_ci(outcome.get_result())


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    _fail_skips_in_ci(outcome.get_result())


def pytest_configure(config):
    """Under pytest-xdist each worker moves into a network namespace of its own before any test runs,
    so tests in parallel never hear each other's LCM traffic (many runs use the default port and
    channel names). Where the kernel refuses, the tests that need a namespace skip (or fail in CI)
    through the ``lcm_netns`` fixture, saying why."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        from egohumanoid.deploy import netns

        with contextlib.suppress(OSError, FileNotFoundError, subprocess.CalledProcessError):
            netns.enter_netns(fresh=True)
