"""Integration fixtures: a private network namespace for LCM, the controller binary, per-test runs.

The whole pytest process moves into its own network namespace (multicast on loopback) unless it
already runs inside one (``make test`` uses scripts/netns.sh), so every process a test starts can
only talk on loopback. Each test gets its own LCM port and channel suffix. When a test fails, the
tails of its processes' logs are attached to the report.
"""

from __future__ import annotations

import itertools
import os

import pytest

from egohumanoid.deploy import netns

_ports = itertools.count(17700 + (os.getpid() % 200) * 10)
_RUN_DIRS_KEY = pytest.StashKey[list]()


@pytest.fixture(scope="session")
def lcm_netns():
    try:
        netns.enter_netns()
    except (OSError, FileNotFoundError, RuntimeError) as e:  # no privileges / no user namespaces / no `ip`
        pytest.skip(
            f"cannot create a private network namespace for LCM ({e}); run via `make test` "
            "(scripts/netns.sh) on a machine that allows it"
        )
    return True


@pytest.fixture(scope="session")
def controller_bin():
    from egohumanoid.transport.controller_process import controller_binary

    exe = controller_binary()
    if not exe.exists():
        pytest.skip(f"the C++ controller is not built ({exe} missing): run `make build` first")
    return exe


@pytest.fixture
def run_spec(request, tmp_path, lcm_netns, controller_bin):
    """A RunSpec factory with this test's own port and suffix; logs are shown if the test fails.
    A lock-step run's waits give up only on a process that is gone (lockstep_waits.py), never on a
    slow one; a test's own ``sim_overrides`` come after and win."""
    from lockstep_waits import OVERRIDES

    from egohumanoid.deploy.launcher import RunSpec
    from egohumanoid.transport.channels import lcm_url

    dirs = request.node.stash.setdefault(_RUN_DIRS_KEY, [])
    counter = itertools.count()

    def make(**kw) -> RunSpec:
        i = next(counter)
        d = tmp_path / f"run{i}"
        dirs.append(d)
        kw.setdefault("suffix", f"_T{os.getpid()}_{i}")
        if kw.get("lockstep"):
            kw["sim_overrides"] = [*OVERRIDES, *kw.get("sim_overrides", [])]
        return RunSpec(run_dir=d, lcm_url=lcm_url(next(_ports)), **kw)

    return make


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    if rep.when == "call" and rep.failed:
        from egohumanoid.deploy.launcher import tail

        for d in item.stash.get(_RUN_DIRS_KEY, []):
            for log in sorted(d.glob("*.log")):
                if log.name != "lcm.log":
                    rep.sections.append((f"{d.name}/{log.name}", tail(log, 25)))
