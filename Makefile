PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

# omega 0.3.1 needs setuptools<70 to build. pip < 26.2 applies PIP_CONSTRAINT
# to its isolated build environments; newer pips read PIP_BUILD_CONSTRAINT.
export PIP_CONSTRAINT := $(CURDIR)/constraints.txt
export PIP_BUILD_CONSTRAINT := $(CURDIR)/constraints.txt

.PHONY: venv demo test lint clean editor-deps

venv: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "error: $(PYTHON) not found; run 'make PYTHON=/path/to/python3.11'"; exit 2; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet "setuptools<70" wheel
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	@touch $(STAMP)

demo: venv
	$(BIN)/swarmspec demo specs/paper_case.swarm

test: venv
	$(BIN)/python -m pytest

lint: venv
	$(BIN)/ruff check swarmspec tests benchmarks
	$(BIN)/lint-imports --no-cache
	$(BIN)/mypy swarmspec

# The npm packages of the VS Code extension and of its grammar test (tests/test_editors.py
# installs them itself when they are missing): into editors/vscode/node_modules, ignored by git.
editor-deps:
	cd editors/vscode && npm ci --no-audit --no-fund

clean:
	rm -rf $(VENV) build .pytest_cache .mypy_cache .import_linter_cache
