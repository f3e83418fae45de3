#!/usr/bin/env bash
# `make test-loaded`: the whole suite with a busy process per core beside it. Tests assert what the
# design guarantees, so they must pass on a loaded machine too. The busy processes stop with the tests.
set -uo pipefail
cd "$(dirname "$0")/.."
pids=()
for _ in $(seq "$(nproc)"); do
  .venv/bin/python -c "while True: pass" &
  pids+=($!)
done
trap 'kill "${pids[@]}" 2>/dev/null' EXIT
make --no-print-directory test
