#!/usr/bin/env bash
# The project's linters, first step of `make test` (`make lint` alone): ruff for Python (rules and
# settings in pyproject.toml [tool.ruff]: lint, then the format check) and clang-format for C++
# (scripts/lint_cpp.sh, .clang-format). Exit 1 when anything is off; --fix fixes what the tools can.
#   scripts/lint.sh [--fix]
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
ruff=.venv/bin/ruff
[ -x "$ruff" ] || { echo "$0: $ruff missing (scripts/setup.sh installs requirements-dev.txt)" >&2; exit 2; }
targets=(python tests scripts docs/openpi)
rc=0
if [ "${1:-}" = "--fix" ]; then
  "$ruff" check --fix "${targets[@]}" || rc=1
  "$ruff" format "${targets[@]}" || rc=1
  scripts/lint_cpp.sh --fix || rc=1
  exit $rc
fi
if "$ruff" check "${targets[@]}"; then echo "ruff check: clean"; else rc=1; fi
if "$ruff" format --check "${targets[@]}" >/dev/null; then
  echo "ruff format: clean"
else
  "$ruff" format --check "${targets[@]}" | head -20
  echo "$0: Python files above are not formatted: run scripts/lint.sh --fix" >&2
  rc=1
fi
scripts/lint_cpp.sh || rc=1
exit $rc
