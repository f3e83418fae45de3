#!/usr/bin/env bash
# Optional: LeRobot itself, to load our exports with the reader users have (tests/python/
# test_dataset_build.py test_export_loads_with_lerobot_itself; scripts/lerobot_load.py). LeRobot
# 0.4.4 pins torch < 2.11 and torchvision < 0.26, which the project's CPU torch is not, so it gets
# its own environment, .venv-lerobot (~8 GB: PyPI's torch 2.9.1 is a CUDA build; it runs on the CPU).
# Not part of `make test`'s set-up; the test skips, saying so, without it.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${1:-.venv-lerobot}"
if [ -x "$VENV/bin/python" ] && "$VENV/bin/python" -c "import lerobot" 2>/dev/null; then
  echo "[lerobot_venv] $VENV already has lerobot $("$VENV/bin/python" -c 'import lerobot; print(lerobot.__version__)')"
  exit 0
fi
python3 -m venv "$VENV"
"$VENV/bin/pip" install --upgrade pip >/dev/null
"$VENV/bin/pip" install torch==2.9.1 torchvision==0.24.1 lerobot==0.4.4
"$VENV/bin/python" -c "import lerobot; from lerobot.datasets.lerobot_dataset import LeRobotDataset; print('[lerobot_venv] lerobot', lerobot.__version__, 'in $VENV')"
