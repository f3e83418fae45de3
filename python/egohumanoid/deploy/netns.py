"""Private network namespaces for runs: LCM multicast on loopback, nothing leaves the host.

``reexec_in_netns(argv)`` re-executes a command under ``unshare -n`` (root) or ``unshare -rn``
with lo up and a multicast route: the one implementation, also behind scripts/netns.sh, which runs
this file as a script (``python netns.py CMD [ARGS...]``: stdlib only, so it needs no installed
package). ``enter_netns()`` moves the calling process itself into a new namespace (used by the test
suite). ``EGOHUMANOID_IN_NETNS=1`` marks a process that is already inside one.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import sys

ENV = "EGOHUMANOID_IN_NETNS"
_CLONE_NEWNET = 0x40000000
_CLONE_NEWUSER = 0x10000000


def in_netns() -> bool:
    return os.environ.get(ENV) == "1"


def _setup_lo() -> None:
    subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
    subprocess.run(["ip", "route", "add", "224.0.0.0/4", "dev", "lo"], check=True)


def reexec_in_netns(argv: list[str]) -> None:
    """Replace this process by ``argv`` inside a fresh network namespace (does not return)."""
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        raise RuntimeError(
            "'unshare' and 'ip' (util-linux, iproute2) are needed for the private network "
            "namespace; install them or pass --no-netns"
        )
    unshare = ["unshare", "-n"] if os.geteuid() == 0 else ["unshare", "-rn"]
    setup = "ip link set lo up && ip route add 224.0.0.0/4 dev lo"
    probe = subprocess.run(unshare + ["bash", "-c", setup], capture_output=True, text=True)
    if probe.returncode != 0:  # say so here: after exec the user would only see unshare's own message
        raise RuntimeError(
            f"cannot create a private network namespace ({' '.join(unshare)}: "
            f"{(probe.stderr or probe.stdout).strip() or 'exit status ' + str(probe.returncode)}); "
            "allow user namespaces (sysctl kernel.unprivileged_userns_clone=1), run as root, or pass "
            "--no-netns (LCM traffic then uses the host's network: make sure no robot listens on it)"
        )
    os.environ[ENV] = "1"
    cmd = unshare + ["bash", "-c", setup + ' && exec "$@"', "netns"] + argv
    sys.stdout.flush()
    sys.stderr.flush()
    os.execvp(cmd[0], cmd)


def cli_enter(no_netns: bool = False) -> int | None:
    """For an ``egohumanoid`` subcommand: re-run this command inside a private network namespace
    unless ``no_netns`` or already in one. Returns None to go on, or 2 after saying on stderr why
    the namespace could not be made (the command then exits with it)."""
    if no_netns or in_netns():
        return None
    try:
        reexec_in_netns([sys.executable, "-m", "egohumanoid.cli", *sys.argv[1:]])
    except RuntimeError as e:
        print(f"egohumanoid: {e}", file=sys.stderr)
        return 2
    return None


def enter_netns(fresh: bool = False) -> None:
    """Move this (single-threaded) process into a new network namespace with LCM on loopback.
    ``fresh``: a namespace of its own even when already inside one (each pytest-xdist worker gets
    its own, so parallel tests never hear each other's LCM traffic). Raises OSError when the kernel
    refuses (no privileges, user namespaces disabled)."""
    if in_netns() and not fresh:
        return
    libc = ctypes.CDLL(None, use_errno=True)
    uid, gid = os.geteuid(), os.getegid()
    flags = _CLONE_NEWNET if uid == 0 else (_CLONE_NEWNET | _CLONE_NEWUSER)
    if libc.unshare(flags) != 0:
        err = ctypes.get_errno()
        raise OSError(err, f"unshare(CLONE_NEWNET) failed: {os.strerror(err)}")
    if uid != 0:
        with open("/proc/self/setgroups", "w") as f:
            f.write("deny")
        with open("/proc/self/uid_map", "w") as f:
            f.write(f"0 {uid} 1")
        with open("/proc/self/gid_map", "w") as f:
            f.write(f"0 {gid} 1")
    _setup_lo()
    os.environ[ENV] = "1"


def main(argv: list[str]) -> int:
    """``netns.py CMD [ARGS...]``: run CMD in a private network namespace (directly when already in one)."""
    if not argv:
        print("usage: netns.py CMD [ARGS...]  (or scripts/netns.sh CMD [ARGS...])", file=sys.stderr)
        return 2
    if in_netns():
        os.execvp(argv[0], argv)
    try:
        reexec_in_netns(argv)
    except RuntimeError as e:
        print(f"netns: {e}", file=sys.stderr)
        return 1
    return 1  # not reached: reexec_in_netns replaces this process


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
