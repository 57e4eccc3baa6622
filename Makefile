# INUS — the single entry point for developers, CI and operators.
# `make demo` starts the whole platform with simulated assets; `make test` runs the whole suite.

SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
APT_PACKAGES := mosquitto libusb-1.0-0 chromium chromium-driver
DEMO_APT_PACKAGES := mosquitto libusb-1.0-0

.PHONY: help venv system-deps test test-unit test-integration lint format typecheck schemas demo bench bench-compare bench-baseline bench-doc webui clean

help:  ## List the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  %-18s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev,eval]'
	touch $(STAMP)

venv: $(STAMP)  ## Create the virtual environment and install the project

system-deps:  ## Install the Debian packages the tests need (when missing and when root)
	@missing=$$(for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing; \
	  else echo "missing Debian packages: $$missing (run: sudo apt-get install $$missing)"; exit 1; fi; \
	fi

webui: $(STAMP)  ## Build the web workstation (npm) into webui/dist
	@if [ -f webui/package.json ]; then cd webui && npm ci --no-audit --no-fund && npm run build; fi

test: system-deps $(STAMP) webui  ## Run the whole test suite
	$(PY) -m pytest -q

test-unit: $(STAMP)  ## Run the unit tests only
	$(PY) -m pytest -q tests/unit

lint: $(STAMP) webui/node_modules  ## ruff check, ruff format check, and ESLint over the web UI
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	cd webui && npm run --silent lint

webui/node_modules: webui/package-lock.json
	cd webui && npm ci --no-audit --no-fund

format: $(STAMP)  ## Format the code
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

typecheck: $(STAMP)  ## mypy over shared/ and services/
	$(VENV)/bin/mypy

schemas: $(STAMP)  ## Regenerate docs/schemas/*.json and docs/topics.md from the contracts
	$(PY) -m shared.contracts.docgen docs

demo: system-deps $(STAMP) webui  ## Start the whole platform with simulated assets on embedded defaults
	$(PY) -m services.stack

bench: $(STAMP)  ## Run every bench (BENCH="bus e2e": some; QUICK=1: quick modes) into bench/results/latest.json
	$(PY) -m bench.results run $(if $(QUICK),--quick) $(BENCH)

bench-compare: $(STAMP)  ## Print latest.json beside baseline.json; exit 1 if a figure fell by more than 15 %
	$(PY) -m bench.results compare

bench-baseline: $(STAMP)  ## After review: latest.json's entries (or BENCH="...") into baseline.json, and the doc
	$(PY) -m bench.results baseline $(BENCH)

bench-doc: $(STAMP)  ## Rewrite the generated summary in docs/benchmarks.md from baseline.json
	$(PY) -m bench.results doc

clean:  ## Remove the virtual environment and build outputs
	rm -rf $(VENV) webui/dist webui/node_modules .pytest_cache .mypy_cache .ruff_cache
