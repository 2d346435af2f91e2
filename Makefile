# The README's two set-up commands:
#   make run    create .venv if missing, install, migrate, install the demo berth (unless
#               VM_DEMO=0), serve on http://127.0.0.1:8000 together with one Celery
#               worker (Ctrl-C stops both)
#   make test   install the test dependencies and run the whole suite
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
HOST ?= 127.0.0.1
PORT ?= 8000
# VM_DEMO=0 skips the demo; it is not a service setting, so the commands never see it.
VM_DEMO ?= 1
VM := env -u VM_DEMO $(BIN)/vesselmotion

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
	@$(VM) db upgrade
	@if [ "$(VM_DEMO)" != "0" ]; then $(VM) demo install --base-url http://127.0.0.1:$(PORT); fi
	@exec $(VM) serve --with-worker --host $(HOST) --port $(PORT)

test: $(VENV)/.installed-test
	$(BIN)/python -m pytest

# Bulk-write figures (not a test): rows/s into SQLite and PostgreSQL, range-query time.
bench: $(VENV)/.installed
	$(BIN)/python benchmarks/bulk_write.py
