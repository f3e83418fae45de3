"""The private network namespace for LCM: scripts/netns.sh and ``egohumanoid.deploy.netns`` are one
implementation (the script runs netns.py), and a command run through it gets a fresh namespace with
loopback up and the multicast route, while its exit status comes back unchanged."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
NETNS_SH = REPO / "scripts" / "netns.sh"
PROBE = 'readlink /proc/self/ns/net; ip route show 224.0.0.0/4; echo "in=$EGOHUMANOID_IN_NETNS"'


def _env():
    return {k: v for k, v in os.environ.items() if k != "EGOHUMANOID_IN_NETNS"}


def test_script_delegates_to_the_python_implementation():
    text = NETNS_SH.read_text()
    assert "unshare" not in text and "ip route" not in text, "scripts/netns.sh must not re-implement netns.py"
    assert "python/egohumanoid/deploy/netns.py" in text


def test_script_runs_the_command_in_a_fresh_namespace_with_multicast_on_lo():
    outside = os.readlink("/proc/self/ns/net")
    r = subprocess.run([str(NETNS_SH), "bash", "-c", PROBE], env=_env(), capture_output=True, text=True, timeout=60)
    if r.returncode != 0 and "cannot create a private network namespace" in r.stderr:
        pytest.skip(f"no network namespace on this machine: {r.stderr.strip()}")  # CI=true: a failure
    assert r.returncode == 0, r.stderr
    ns, route, marker = r.stdout.strip().splitlines()
    assert ns.startswith("net:[") and ns != outside
    assert route.startswith("224.0.0.0/4 dev lo")
    assert marker == "in=1"
    r = subprocess.run([str(NETNS_SH), "bash", "-c", "exit 7"], env=_env(), capture_output=True, timeout=60)
    assert r.returncode == 7


def test_inside_a_namespace_the_command_runs_directly():
    env = {**os.environ, "EGOHUMANOID_IN_NETNS": "1"}
    here = os.readlink("/proc/self/ns/net")
    r = subprocess.run(
        [str(NETNS_SH), "readlink", "/proc/self/ns/net"], env=env, capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 0 and r.stdout.strip() == here


FRESH = """
import os, subprocess, sys
from egohumanoid.deploy import netns
before = os.readlink("/proc/self/ns/net")
netns.enter_netns()                       # already inside one: stays
same = os.readlink("/proc/self/ns/net")
netns.enter_netns(fresh=True)             # what each pytest-xdist worker does (tests/conftest.py)
after = os.readlink("/proc/self/ns/net")
route = subprocess.run(["ip", "route", "show", "224.0.0.0/4"], capture_output=True, text=True).stdout
print(before == same, after != before, route.startswith("224.0.0.0/4 dev lo"))
"""


def test_a_fresh_namespace_inside_one_for_each_test_worker():
    """Parallel test workers each get a namespace of their own, so two runs on the default LCM port
    and channels never hear each other (a worker is already inside the suite's namespace)."""
    r = subprocess.run(
        [str(NETNS_SH), sys.executable, "-c", FRESH], env=_env(), capture_output=True, text=True, timeout=60
    )
    if r.returncode != 0 and "cannot create a private network namespace" in r.stderr:
        pytest.skip(f"no network namespace on this machine: {r.stderr.strip()}")  # CI=true: a failure
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["True", "True", "True"], r.stdout
