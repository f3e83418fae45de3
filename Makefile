# The README's two commands: `make demo` (the main job) and `make test` (the linters, then all
# tests; `make lint`, `make test-cpp` and `make test-python` run one part). Each runs
# scripts/setup.sh first, which installs what is
# missing and skips finished steps. With CI=true (.ci/run sets it) a missing build, model or network
# namespace fails the tests instead of skipping them (tests/conftest.py, tests/cpp/ci_require.hpp).
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
# pytest runs its independent tests on every core (pytest-xdist; PYTEST_WORKERS=0 runs them in one process)
PYTEST_WORKERS ?= auto
PYTEST_ARGS ?=
CTEST_ARGS ?=

.PHONY: setup build demo lint test test-cpp test-python test-loaded test-lerobot bench clean

setup:
	@scripts/setup.sh

build: setup

demo: setup
	@scripts/netns.sh $(VENV)/bin/egohumanoid demo

test: lint test-cpp test-python

# ruff (Python lint + format check) and clang-format (C++); scripts/lint.sh --fix fixes what they can
lint: setup
	@echo "== lint =="
	@scripts/lint.sh

test-cpp: setup
	@echo "== ctest =="
	@cd build && ../scripts/netns.sh ctest --output-on-failure -j2 --timeout 600 $(CTEST_ARGS)

test-python: setup
	@echo "== pytest =="
	@scripts/netns.sh $(PY) -m pytest -n $(PYTEST_WORKERS) $(PYTEST_ARGS)

# LeRobot itself reading our v2.1 and v3.0 exports: installs the optional .venv-lerobot (~8 GB,
# scripts/lerobot_venv.sh) that `make test` skips without.
test-lerobot: setup
	@scripts/lerobot_venv.sh
	@scripts/netns.sh $(PY) -m pytest tests/python/dataset/test_dataset_build.py -k lerobot_itself $(PYTEST_ARGS)

# The whole suite with a busy process per core beside it (scripts/test_loaded.sh).
test-loaded: setup
	@scripts/test_loaded.sh

bench: setup
	@scripts/netns.sh $(VENV)/bin/egohumanoid bench controller --json

clean:
	rm -rf build python/egolcm
