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

.PHONY: install run test lint-imports docs check-install test-slow bench soak ui mlflow-server real-logs real-data \
        sim-tuning-logs sensitivity clean
MLFLOW_PORT ?= 5000
# The real Roomba logs (python -m transfer.logs fetch); offline, MIRROR=DIR_OR_URL fetches from a copy instead.
DATA    := runs/data/clemson-roomba
MIRROR  ?= $(if $(wildcard ../shared/real/clemson-roomba-lightbump),../shared/real/clemson-roomba-lightbump,)
ALPHAS  ?= 0.03,0.1,0.2,0.4,0.7,1.0
SENS_ARMS ?= none,frozen,warm_start
JOBS    ?= 2
SIMLOGS := runs/sim/tuning/lightbump_wall_seed1.parquet,runs/sim/tuning/lightbump_corner_seed2.parquet

$(PY):
	$(PYTHON) -m venv $(VENV)

# Quiet (-q): errors are still shown in full.
$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[test]"
	@touch $(STAMP)

install: $(STAMP)

# The sim-to-real transfer experiment on the shipped logs: every arm x seed, then the paired comparison table, which
# ends with how to open the dashboard on it and how to make the report again.
run: install
	$(PY) -m transfer.app -m experiment=create_transfer adviser=$(ARMS) seed=$(SEEDS) transfer.sweep=$(SWEEP) progress=false
	$(PY) -m transfer.report $(SWEEP)

# The MLflow dashboard of the embedded store (http://127.0.0.1:5000).
ui: install
	$(VENV)/bin/mlflow ui --backend-store-uri sqlite:///runs/mlflow.db --workers 1 --port $(MLFLOW_PORT)

# Both cores (pytest-xdist; a test file stays on one worker, so its module fixtures are built once); TEST_JOBS=0 runs
# in one process.
TEST_JOBS ?= 2
test: install lint-imports docs
	$(PY) -m pytest -m "not slow" $(if $(filter 0,$(TEST_JOBS)),,-n $(TEST_JOBS) --dist loadfile)

# The layers contract (pyproject.toml, [tool.importlinter]): each layer imports only those below it, no circles.
lint-imports: install
	$(VENV)/bin/lint-imports

# The docs site (mkdocs.yml, docs/): --strict fails on a broken link, a missing page or an API name that moved.
docs: install
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict --quiet --site-dir runs/site

# A non-editable install (pip install .) into a fresh venv, run from another folder: conf/ ships as package data.
check-install:
	bash .ci/check-install

# The end-to-end checks too slow for make test (marked slow), except the soak below.
test-slow: install
	$(PY) -m pytest -m slow --ignore=tests/test_soak.py

# The long-run test (a 2-hour-equivalent log through the transfer topology): memory and throughput over time.
soak: install
	$(PY) -m pytest -m slow tests/test_soak.py -s

# A shared MLflow tracking server on this machine's loopback, for parallel sweeps (tracking=server).
mlflow-server: install
	$(VENV)/bin/mlflow server --host 127.0.0.1 --port $(MLFLOW_PORT) --workers 2 \
	    --backend-store-uri sqlite:///runs/mlflow.db --artifacts-destination runs/mlflow-artifacts

bench: install
	$(PY) benchmarks/horde.py --json runs/bench_horde.json
	$(PY) benchmarks/autostep.py --json runs/bench_autostep.json
	$(PY) benchmarks/gtd.py --json runs/bench_gtd.json
	$(PY) benchmarks/sim.py --json runs/bench_sim.json
	$(PY) benchmarks/live.py --json runs/bench_live.json
	$(PY) benchmarks/mixture.py --json runs/bench_mixture.json

# Remake the surrogate logs shipped in real_logs/ (see real_logs/README.md).
real-logs: install
	$(PY) -m sim.record robot=create1 arena=tape_floor behaviour=spin_random_speed domain=reality duration_s=1200 seed=0 out=real_logs/create1_spin_reality.parquet progress=false "notes='SURROGATE recording made by the simulator (domain=reality), not by a real robot; see real_logs/README.md'"
	$(PY) -m transfer.logs convert real_logs/create1_spin_reality.parquet real_logs/create1_spin_reality.oi
	$(PY) -m transfer.logs convert --drop left_wheel_speed,right_wheel_speed real_logs/create1_spin_reality.parquet real_logs/create1_spin_reality.bag

# The five real Roomba light-bump logs of the RoombaCI project, checked against their sha256 (conf/data/).
real-data: install
	$(PY) -m transfer.logs fetch clemson-roomba --dest $(DATA) $(if $(MIRROR),--mirror $(MIRROR),)

# Simulated sessions to choose step sizes on before any real data exists (the report's "sim" rule).
sim-tuning-logs: install
	$(PY) -m sim.record robot=create2 arena=wall behaviour=spin_constant domain=randomized duration_s=46 seed=1 out=runs/sim/tuning/lightbump_wall_seed1.parquet progress=false
	$(PY) -m sim.record robot=create2 arena=corner behaviour=spin_constant domain=randomized duration_s=46 seed=2 out=runs/sim/tuning/lightbump_corner_seed2.parquet progress=false

# Step-size sensitivity of lightbump_transfer under the fair protocol: arms x alphas x the real logs (scored) and the
# simulated tuning sessions (log_role=sim), the tuning-free autostep learner beside them, then the report.
sensitivity: real-data sim-tuning-logs
	$(PY) -m transfer.app -m experiment=lightbump_transfer adviser=$(SENS_ARMS) learner.alpha=$(ALPHAS) seed=0 \
	    real.path=$$(ls $(DATA)/*.txt | paste -sd,) transfer.sweep=$(SWEEP) progress=false \
	    hydra/launcher=joblib hydra.launcher.n_jobs=$(JOBS)
	$(PY) -m transfer.app -m experiment=lightbump_transfer adviser=$(SENS_ARMS) learner.alpha=$(ALPHAS) seed=0 \
	    real=shipped real.path=$(SIMLOGS) transfer.log_role=sim transfer.sweep=$(SWEEP) progress=false \
	    hydra/launcher=joblib hydra.launcher.n_jobs=$(JOBS)
	$(PY) -m transfer.app -m experiment=lightbump_transfer adviser=none,frozen learner=autostep \
	    seed=0 real.path=$$(ls $(DATA)/*.txt | paste -sd,) transfer.sweep=$(SWEEP) progress=false \
	    hydra/launcher=joblib hydra.launcher.n_jobs=$(JOBS)
	$(PY) -m transfer.report $(SWEEP)

clean:
	rm -rf $(VENV) runs/* && touch runs/.gitkeep
