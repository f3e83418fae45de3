#!/usr/bin/env bash
# Run a command inside a private network namespace whose loopback carries LCM multicast.
# Nothing sent inside can reach any other host. Usage: scripts/netns.sh CMD [ARGS...]
set -euo pipefail
if [ "$#" -eq 0 ]; then echo "usage: $0 CMD [ARGS...]" >&2; exit 2; fi
if [ "${EGOHUMANOID_IN_NETNS:-}" = 1 ]; then exec "$@"; fi
export EGOHUMANOID_IN_NETNS=1
if [ "$(id -u)" = 0 ]; then UNSHARE="unshare -n"; else UNSHARE="unshare -rn"; fi
exec $UNSHARE bash -c 'ip link set lo up && ip route add 224.0.0.0/4 dev lo && exec "$@"' netns "$@"
