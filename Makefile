# The README's two commands: `make demo` (the main job) and `make test` (all tests; `make test-cpp`
# and `make test-python` run one half). Each runs scripts/setup.sh first, which installs what is
# missing and skips finished steps. With CI=true (.ci/run sets it) a missing build, model or network
# namespace fails the tests instead of skipping them (tests/conftest.py, tests/cpp/ci_require.hpp).
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
PYTEST_ARGS ?=
CTEST_ARGS ?=

.PHONY: setup build demo test test-cpp test-python test-loaded test-lerobot bench clean

setup:
	@scripts/setup.sh

build: setup

demo: setup
	@scripts/netns.sh $(VENV)/bin/egohumanoid demo

test: test-cpp test-python

test-cpp: setup
	@echo "== ctest =="
	@cd build && ../scripts/netns.sh ctest --output-on-failure -j2 --timeout 600 $(CTEST_ARGS)

test-python: setup
	@echo "== pytest =="
	@scripts/netns.sh $(PY) -m pytest $(PYTEST_ARGS)

# LeRobot itself reading our v2.1 and v3.0 exports: installs the optional .venv-lerobot (~8 GB,
# scripts/lerobot_venv.sh) that `make test` skips without.
test-lerobot: setup
	@scripts/lerobot_venv.sh
	@scripts/netns.sh $(PY) -m pytest tests/python/test_dataset_build.py -k lerobot_itself $(PYTEST_ARGS)

# The whole suite with a busy process per core beside it (scripts/test_loaded.sh).
test-loaded: setup
	@scripts/test_loaded.sh

bench: setup
	@scripts/netns.sh $(VENV)/bin/egohumanoid bench controller --json

clean:
	rm -rf build python/egolcm
