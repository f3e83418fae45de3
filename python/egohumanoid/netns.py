"""Private network namespaces: LCM multicast on loopback, no traffic to any other host.

`ensure_private_network(argv)` re-executes the current command inside a fresh namespace (root:
``unshare -n``; otherwise ``unshare -rn``) with ``lo`` up and a multicast route on it, unless it
already runs in one (``EGOHUMANOID_IN_NETNS=1``, set by scripts/netns.sh and by this module).
"""

from __future__ import annotations

import os
import shutil
import sys

ENV_FLAG = "EGOHUMANOID_IN_NETNS"


def in_private_network() -> bool:
    return os.environ.get(ENV_FLAG) == "1"


def ensure_private_network(argv: list[str] | None = None) -> None:
    """Replace this process with the same command inside a private network namespace (no return),
    or return at once when already inside one. Raises RuntimeError when namespaces are unavailable."""
    if in_private_network():
        return
    unshare = shutil.which("unshare")
    ip = shutil.which("ip") or "/usr/sbin/ip"
    if unshare is None or not os.path.exists(ip):
        raise RuntimeError("need `unshare` (util-linux) and `ip` (iproute2) for a private network namespace; "
                           "install them or pass --no-netns to use the host network")
    argv = list(argv if argv is not None else [sys.executable] + sys.argv)
    flags = "-n" if os.geteuid() == 0 else "-rn"
    script = f'{ip} link set lo up && {ip} route add 224.0.0.0/4 dev lo && exec "$@"'
    env = dict(os.environ, **{ENV_FLAG: "1"})
    os.execvpe(unshare, [unshare, flags, "sh", "-c", script, "netns"] + argv, env)
