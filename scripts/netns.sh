#!/usr/bin/env bash
# Run a command inside a private network namespace whose loopback carries LCM multicast.
# Nothing sent inside can reach any other host. Usage: scripts/netns.sh CMD [ARGS...]
# The implementation is python/egohumanoid/deploy/netns.py (the same code `egohumanoid run`
# re-executes itself with), run as a plain script: it needs only the Python standard library.
set -euo pipefail
if [ "$#" -eq 0 ]; then echo "usage: $0 CMD [ARGS...]" >&2; exit 2; fi
if [ "${EGOHUMANOID_IN_NETNS:-}" = 1 ]; then exec "$@"; fi
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
py="$root/.venv/bin/python"
[ -x "$py" ] || py="$(command -v python3)" || { echo "$0: needs python3" >&2; exit 2; }
exec "$py" "$root/python/egohumanoid/deploy/netns.py" "$@"
