# The two commands of the README: `make demo` and `make test`. Both set everything up first.
VENV ?= .venv
PY := $(VENV)/bin/python
SCENES := open obstacle clutter holes

.PHONY: setup demo snapshots test lint bench clean

setup:
	@VENV=$(VENV) ./scripts/bootstrap.sh

# the embedded service (zenoh hub, gateway, a worker of each kind, a simulated arm), one reach
demo: setup
	$(VENV)/bin/hyreach serve --scene clutter --reach "the red apple" --out out/demo --port 8765 --hub-port 7465

snapshots: setup
	$(VENV)/bin/hyreach sim snapshot $(addprefix --scene ,$(SCENES)) --seed 0 --out out/snapshots

test: setup
	$(PY) -m pytest

lint: setup
	$(VENV)/bin/ruff check . && $(VENV)/bin/ruff format --check . && $(VENV)/bin/mypy hyreach sim_backend clients workers bench server

bench: setup
	$(PY) -m bench.sim_bench && $(PY) -m bench.planning_bench && $(PY) -m bench.control_bench && $(PY) -m bench.service_bench

clean:
	rm -rf out .pytest_cache
