#!/usr/bin/env bash
# One-shot, idempotent set-up: Debian packages, .venv, ruckig source, CMake build, editable install.
# Each step leaves a stamp or checks its own result, so a second run skips finished work.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
STAMPS=build/.stamps
mkdir -p "$STAMPS"

APT_PKGS="cmake g++ make pkg-config libeigen3-dev liborocos-kdl-dev liburdfdom-dev liblcm-dev liblcm-bin \
libglib2.0-dev libgtest-dev libyaml-cpp-dev iproute2 util-linux cyclonedds-dev cyclonedds-tools clang-format"
RUCKIG_VERSION=0.19.4

log() { printf '\033[1m[setup]\033[0m %s\n' "$*"; }

# 1. Debian packages
missing=""
for p in $APT_PKGS; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
  log "installing Debian packages:$missing"
  SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing
else
  log "Debian packages present"
fi

# 2. Virtual environment
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  log "creating .venv"
  if ! "$PY" -m venv .venv 2>/dev/null; then
    # Debian's system Python keeps venv in a separate package.
    rm -rf .venv
    SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends python3-venv
    "$PY" -m venv .venv
  fi
fi
REQ_HASH=$(cat requirements.txt requirements-nodeps.txt requirements-dev.txt pyproject.toml | sha256sum | cut -c1-16)
if [ "$(cat "$STAMPS/pip" 2>/dev/null)" != "$REQ_HASH" ]; then
  log "installing Python dependencies into .venv"
  .venv/bin/pip install -q --upgrade pip wheel setuptools
  .venv/bin/pip install -q -r requirements.txt
  .venv/bin/pip install -q --no-deps -r requirements-nodeps.txt
  .venv/bin/pip install -q -r requirements-dev.txt
  echo "$REQ_HASH" > "$STAMPS/pip"
else
  log "Python dependencies up to date"
fi

# 2b. Cyclone DDS's Python binding, built against Debian's libddsc 0.10.2 (the DDS fake G1 and the
# interoperability test). Its build needs CYCLONEDDS_HOME with include/, bin/, lib/; the built binding
# remembers CYCLONEDDS_HOME/lib/libddsc.so, so the shim lives inside .venv and stays there.
CYCLONEDDS_PY_VERSION=0.10.2
if ! .venv/bin/python -c "import cyclonedds.domain" 2>/dev/null \
   || [ "$(.venv/bin/python -c 'import importlib.metadata as m; print(m.version("cyclonedds"))' 2>/dev/null)" != "$CYCLONEDDS_PY_VERSION" ]; then
  log "building cyclonedds-python $CYCLONEDDS_PY_VERSION against Debian's libddsc"
  shim=$ROOT/.venv/cyclonedds-home
  mkdir -p "$shim"
  ln -sfn /usr/include "$shim/include"
  ln -sfn /usr/bin "$shim/bin"
  ln -sfn "/usr/lib/$(gcc -print-multiarch)" "$shim/lib"
  CYCLONEDDS_HOME=$shim .venv/bin/pip install -q --no-cache-dir --no-binary cyclonedds "cyclonedds==$CYCLONEDDS_PY_VERSION"
else
  log "cyclonedds-python present"
fi

# 3. ruckig C++ source, through the package index (its sdist carries the C++ code)
if [ ! -f third_party/ruckig/CMakeLists.txt ]; then
  log "fetching ruckig $RUCKIG_VERSION source distribution"
  tmp=$(mktemp -d)
  .venv/bin/pip download -q --no-binary :all: --no-deps "ruckig==$RUCKIG_VERSION" -d "$tmp"
  mkdir -p third_party
  tar -xzf "$tmp"/ruckig-*.tar.gz -C "$tmp"
  rm -rf third_party/ruckig
  mv "$tmp"/ruckig-$RUCKIG_VERSION third_party/ruckig
  rm -rf "$tmp"
else
  log "ruckig source present"
fi

# 4. C++ build (Release, C++20); CMake's own dependency tracking makes re-runs cheap
log "building C++ (build/)"
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DEGO_REQUIRE_DDS=ON -DPython3_EXECUTABLE="$ROOT/.venv/bin/python" >build/cmake-configure.log 2>&1 \
  || { cat build/cmake-configure.log; exit 1; }
cmake --build build -j"$(nproc)" -- --no-print-directory || { log "C++ build failed"; exit 1; }

# 5. The Python package, editable
if ! .venv/bin/python -c 'import egohumanoid' 2>/dev/null || [ ! -f "$STAMPS/editable" ]; then
  log "installing egohumanoid (editable)"
  .venv/bin/pip install -q --no-deps --no-build-isolation -e .
  touch "$STAMPS/editable"
fi
log "done"
