#!/usr/bin/env bash
# clang-format check of the project's C++ (.clang-format): every tracked file under cpp/ and tests/cpp/
# except the generated headers (cpp/include/egohumanoid/generated/, written by `egohumanoid model
# generate`). Exit 1 and the offending lines when a file is not formatted; --fix formats in place.
# Needs Debian's clang-format (14; scripts/setup.sh installs it).
#   scripts/lint_cpp.sh [--fix]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
command -v clang-format >/dev/null || { echo "$0: clang-format missing (apt-get install clang-format, or scripts/setup.sh)" >&2; exit 2; }
mapfile -t files < <(git ls-files -- 'cpp/*.cpp' 'cpp/*.hpp' 'cpp/*.h' 'tests/cpp/*.cpp' 'tests/cpp/*.hpp' \
                     | grep -v '^cpp/include/egohumanoid/generated/')
[ "${#files[@]}" -gt 0 ] || { echo "$0: no C++ files found (not a git checkout?)" >&2; exit 2; }
if [ "${1:-}" = "--fix" ]; then
  clang-format -i "${files[@]}"
  exit 0
fi
if clang-format --dry-run --Werror "${files[@]}"; then
  echo "clang-format: ${#files[@]} files formatted"
else
  echo "$0: the files above are not formatted as .clang-format says: run scripts/lint_cpp.sh --fix" >&2
  exit 1
fi
