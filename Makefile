# The README's two commands: `make demo` (the main job) and `make test` (all tests).
# Both run scripts/setup.sh first, which installs what is missing and skips finished steps.
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
PYTEST_ARGS ?=

.PHONY: setup build demo test test-cpp test-python bench clean

setup:
	@scripts/setup.sh

build: setup

demo: setup
	@scripts/netns.sh $(VENV)/bin/egohumanoid demo

test: setup
	@echo "== ctest =="
	@cd build && scripts_dir=../scripts && $$scripts_dir/netns.sh ctest --output-on-failure -j2 --timeout 600
	@echo "== pytest =="
	@scripts/netns.sh $(PY) -m pytest $(PYTEST_ARGS)

bench: setup
	@scripts/netns.sh $(VENV)/bin/egohumanoid bench controller --json

clean:
	rm -rf build python/egolcm
