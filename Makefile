# The two commands: `make demo` and `make test`. Each builds .venv from nothing on first use.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: demo test check lint typecheck unit bench clean install

install: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/mulebot demo

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports --no-cache

typecheck: $(STAMP)
	$(BIN)/mypy --explicit-package-bases mulebot bench tests

# Tests marked `realtime` walk the whole stack on the wall clock: two of them side by side on a 2-core machine slow
# each other's sim, so they run alone, after the parallel batch.
unit: $(STAMP)
	$(BIN)/pytest -q -n auto -m "not realtime"
	$(BIN)/pytest -q -m realtime

# The pure unit layer (no Zenoh session, no pybullet, no wheel build): the quick loop while editing.
check: $(STAMP)
	$(BIN)/pytest -q -n auto -m "not integration and not sim and not slow"

test: lint typecheck unit

bench: $(STAMP)
	$(BIN)/python -m bench

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .mypy_cache .ruff_cache

# `docker compose up`, for real (root, Debian bookworm): installs docker.io and compose when absent, starts its own
# dockerd, builds the image offline, runs docker-compose.yml with the router swapped and checks it (docs/deploy.md).
.PHONY: compose-test
compose-test: $(STAMP)
	bash deploy/ci/compose_test.sh
