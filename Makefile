# The README's two commands: `make demo` (the main job) and `make test` (all tests; `make test-cpp`
# and `make test-python` run one half). Each runs scripts/setup.sh first, which installs what is
# missing and skips finished steps. With CI=true (.ci/run sets it) a missing build, model or network
# namespace fails the tests instead of skipping them (tests/conftest.py, tests/cpp/ci_require.hpp).
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
PYTEST_ARGS ?=
CTEST_ARGS ?=

.PHONY: setup build demo test test-cpp test-python test-loaded bench clean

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

# The whole suite with two busy processes beside it (one per core): tests assert what the design
# guarantees, so they must pass on a loaded machine too. The hogs stop when the tests do.
test-loaded: setup
	@pids=""; for i in 1 2; do $(PY) -c "while True: pass" & pids="$$pids $$!"; done; \
	trap "kill $$pids 2>/dev/null" EXIT; $(MAKE) --no-print-directory test

bench: setup
	@scripts/netns.sh $(VENV)/bin/egohumanoid bench controller --json

clean:
	rm -rf build python/egolcm
