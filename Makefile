# The README's two set-up commands:
#   make run    create .venv if missing, install, migrate, serve on http://127.0.0.1:8000
#               together with one Celery worker (Ctrl-C stops both)
#   make test   install the test dependencies and run the whole suite
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
HOST ?= 127.0.0.1
PORT ?= 8000

.PHONY: run test bench

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

# Installs again only when pyproject.toml changed since the last install.
$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e ".[test]"
	touch $@ $(VENV)/.installed

run: $(VENV)/.installed
	@$(BIN)/vesselmotion db upgrade
	@exec $(BIN)/vesselmotion serve --with-worker --host $(HOST) --port $(PORT)

test: $(VENV)/.installed-test
	$(BIN)/python -m pytest

# Bulk-write figures (not a test): rows/s into SQLite and PostgreSQL, range-query time.
bench: $(VENV)/.installed
	$(BIN)/python benchmarks/bulk_write.py
