# One command to install and run; one to install and test.  Everything lands in .venv.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: install run test bench clean

$(PY):
	$(PYTHON) -m venv $(VENV)

$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install --upgrade pip
	$(PY) -m pip install -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

run: install
	$(PY) -m transfer.app

test: install
	$(PY) -m pytest -m "not slow"

bench: install
	$(PY) benchmarks/horde.py --json runs/bench_horde.json
	@if [ -f benchmarks/sim.py ]; then $(PY) benchmarks/sim.py --json runs/bench_sim.json; fi

clean:
	rm -rf $(VENV) runs/*  && touch runs/.gitkeep
