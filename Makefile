PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

# Every dependency, runtime, dev and the optional extras, at exact versions with hashes.
# `make lock` writes them from pyproject.toml's ranges; nothing else resolves versions.
LOCK := requirements/lock.txt
BUILD_LOCK := requirements/build.txt
LOCK_EXTRAS := --extra dev --extra tulip --extra crazyflie
UV_COMPILE = $(BIN)/uv pip compile --quiet --universal --generate-hashes --python-version 3.11 \
	--custom-compile-command "make lock"

.PHONY: venv demo test test-fast lint lock clean editor-deps

venv: $(STAMP)

# A new venv each time (--clear), so it holds the lock and nothing left from an older one.
# The sdists (omega, TuLiP and its helpers) build with the locked setuptools already in
# the venv (--no-build-isolation), so no build step fetches an unpinned tool either.
$(STAMP): $(LOCK) $(BUILD_LOCK) pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "error: $(PYTHON) not found; run 'make PYTHON=/path/to/python3.11'"; exit 2; }
	$(PYTHON) -m venv --clear $(VENV)
	$(BIN)/python -m pip install --quiet --require-hashes --no-deps -r $(BUILD_LOCK)
	$(BIN)/python -m pip install --quiet --require-hashes --no-build-isolation -r $(LOCK)
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	@touch $(STAMP)

demo: venv
	$(BIN)/swarmspec demo specs/paper_case.swarm

test: venv
	$(BIN)/python -m pytest

# The inner loop: everything but the tests marked slow (fuzzing, Dask subprocesses, npm,
# packaging, long closed-loop runs); `make test` runs them all.
test-fast: venv
	$(BIN)/python -m pytest -m "not slow"

lint: venv
	$(BIN)/ruff check swarmspec tests benchmarks requirements
	$(BIN)/lint-imports --no-cache
	$(BIN)/mypy swarmspec tests

# Refresh the lock on purpose, then `make venv` installs it. Both files are replaced only
# once both resolved, and only if they changed; what changed is printed. `make lock` keeps
# every pin that pyproject.toml's ranges still allow (uv reads the old lock as its
# preferences) and adds or drops what the ranges changed; `make lock UPGRADE=1` moves
# everything to the newest.
lock: venv
	@trap 'rm -f $(BUILD_LOCK).new $(LOCK).new' EXIT; set -e; \
	cp $(BUILD_LOCK) $(BUILD_LOCK).new; \
	cp $(LOCK) $(LOCK).new; \
	$(UV_COMPILE) $(if $(UPGRADE),--upgrade) constraints.txt -o $(BUILD_LOCK).new; \
	$(UV_COMPILE) $(if $(UPGRADE),--upgrade) pyproject.toml $(LOCK_EXTRAS) -c constraints.txt \
		--build-constraint constraints.txt -o $(LOCK).new; \
	$(BIN)/python requirements/lockdiff.py $(BUILD_LOCK) $(BUILD_LOCK).new $(LOCK) $(LOCK).new; \
	cmp -s $(BUILD_LOCK).new $(BUILD_LOCK) || mv $(BUILD_LOCK).new $(BUILD_LOCK); \
	cmp -s $(LOCK).new $(LOCK) || mv $(LOCK).new $(LOCK)

# The npm packages of the VS Code extension and of its grammar test (tests/test_editors.py
# installs them itself when they are missing): into editors/vscode/node_modules, ignored by git.
editor-deps:
	cd editors/vscode && npm ci --no-audit --no-fund

clean:
	rm -rf $(VENV) build .pytest_cache .mypy_cache .import_linter_cache
