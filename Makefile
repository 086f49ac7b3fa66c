# One command to install and run the main experiment; one to install and test.  Everything lands in .venv and runs/.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
ifndef SWEEP
SWEEP := make-run-$(shell date +%Y%m%d-%H%M%S)
endif
SEEDS ?= 0,1,2
ARMS  ?= none,frozen,warm_start

.PHONY: install run test bench soak mlflow-server real-logs clean
MLFLOW_PORT ?= 5000

$(PY):
	$(PYTHON) -m venv $(VENV)

$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install --upgrade pip
	$(PY) -m pip install -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

# The sim-to-real transfer experiment on the shipped logs: every arm x seed, then the paired comparison table.
run: install
	$(PY) -m transfer.app -m experiment=create_transfer adviser=$(ARMS) seed=$(SEEDS) transfer.sweep=$(SWEEP) progress=false
	$(PY) -m transfer.report $(SWEEP)
	@echo "Compare the runs in the MLflow dashboard: $(VENV)/bin/mlflow ui --backend-store-uri sqlite:///runs/mlflow.db"

test: install
	$(PY) -m pytest -m "not slow"

# The long-run test (a 2-hour-equivalent log through the transfer topology): memory and throughput over time.
soak: install
	$(PY) -m pytest -m slow tests/test_soak.py -s

# A shared MLflow tracking server on this machine's loopback, for parallel sweeps (tracking=server).
mlflow-server: install
	$(VENV)/bin/mlflow server --host 127.0.0.1 --port $(MLFLOW_PORT) --workers 2 \
	    --backend-store-uri sqlite:///runs/mlflow.db --artifacts-destination runs/mlflow-artifacts

bench: install
	$(PY) benchmarks/horde.py --json runs/bench_horde.json
	$(PY) benchmarks/sim.py --json runs/bench_sim.json

# Remake the surrogate logs shipped in real_logs/ (see real_logs/README.md).
real-logs: install
	$(PY) -m sim.record robot=create1 arena=tape_floor behaviour=spin_random_speed domain=reality duration_s=1200 seed=0 out=real_logs/create1_spin_reality.parquet progress=false "notes='SURROGATE recording made by the simulator (domain=reality), not by a real robot; see real_logs/README.md'"
	$(PY) -m transfer.logs convert real_logs/create1_spin_reality.parquet real_logs/create1_spin_reality.oi
	$(PY) -m transfer.logs convert --drop left_wheel_speed,right_wheel_speed real_logs/create1_spin_reality.parquet real_logs/create1_spin_reality.bag

clean:
	rm -rf $(VENV) runs/* && touch runs/.gitkeep
