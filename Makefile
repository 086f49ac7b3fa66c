# One command to install and run the main experiment; one to install and test.  Everything lands in .venv and runs/.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
ifndef SWEEP
SWEEP := make-run-$(shell date +%Y%m%d-%H%M%S)
endif
# make run: the arms, step sizes and logs of the headline; LOGS=a.csv,b.csv MAPPING=<conf/real name> for your own
ARMS    ?= none,warm_start,bank,safe
RUN_ALPHAS ?= 0.1,0.3,1.0
LOGS    ?=
MAPPING ?= clemson_lightbump
SEEDS ?= 0,1,2

.PHONY: install run run-grid validation-logs headline surrogate-logs create-transfer test lint-imports docs check-install test-slow bench soak ui mlflow-server real-logs real-data \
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

# The headline (docs/getting-started.md): the five real Roomba logs (fetched once, checked against their sha256),
# the arms x step sizes on each under the fair protocol (each arm at its step size chosen leave-one-log-out), then
# the report's answer.  Offline and without a mirror: one line says so, and the same sweep runs on surrogate logs
# made by sim.record.  LOGS=FILE,FILE MAPPING=NAME: the same on your own logs (conf/real/NAME.yaml reads them).
run: install
	@mkdir -p runs
	@if [ -n "$(LOGS)" ]; then \
	    $(MAKE) --no-print-directory headline RUN_LOGS="$(LOGS)" RUN_REAL=real=$(MAPPING) KIND= \
	        TITLE="lightbump_transfer on your logs"; \
	elif $(PY) -m transfer.logs fetch clemson-roomba --dest $(DATA) $(if $(MIRROR),--mirror $(MIRROR),) \
	        > runs/fetch.log 2>&1; then \
	    tail -n 1 runs/fetch.log; \
	    $(MAKE) --no-print-directory headline RUN_LOGS="$$(ls $(DATA)/*.txt | paste -sd, -)" \
	        RUN_REAL=real=clemson_lightbump KIND=real TITLE="lightbump_transfer on the 5 real Roomba logs"; \
	else \
	    echo "make run: the real Roomba logs cannot be fetched ($$(grep -m1 -o 'cannot download.*' runs/fetch.log \
	        | cut -c1-60)...; MIRROR=DIR fetches from a copy): running on 3 surrogate logs made by sim.record"; \
	    $(MAKE) --no-print-directory surrogate-logs && \
	    $(MAKE) --no-print-directory headline RUN_LOGS="$(SURROGATE_LOGS)" RUN_REAL=real=shipped KIND=surrogate \
	        TITLE="lightbump_transfer on 3 surrogate logs (simulated, domain=reality: NOT real robot data)"; \
	fi

# The sweep and the answer of make run (RUN_LOGS, RUN_REAL, KIND, TITLE set by it); the report draws the figures, so
# the jobs do not (plot.enabled=false).
headline:
	$(PY) -m transfer.app -m experiment=lightbump_transfer adviser=$(ARMS) learner.alpha=$(RUN_ALPHAS) \
	    $(RUN_REAL) real.path=$(RUN_LOGS) transfer.sweep=$(SWEEP) progress=false plot.enabled=false \
	    hydra/launcher=joblib hydra.launcher.n_jobs=$(JOBS)
	$(PY) -m transfer.report $(SWEEP) --answer $(if $(KIND),--kind $(KIND),) --title "$(TITLE)"

# The headline with every setting of the bank and safe arms selected leave-one-log-out (issue 25): the arms none and
# warm_start x RUN_ALPHAS as make run, the bank over conf/grid/bank.yaml and the safe arm over conf/grid/safe.yaml
# (their combination rates, pools, extra hypotheses and prior weight on scratch, jointly with alpha), on the five
# real logs; then the answer.  750 jobs: docs/transfer.md says how long.
GRID_SWEEP ?= $(subst make-run,run-grid,$(SWEEP))
GRID_APP = $(PY) -m transfer.app -m experiment=lightbump_transfer transfer.sweep=$(GRID_SWEEP) progress=false \
	    plot.enabled=false hydra/launcher=joblib hydra.launcher.n_jobs=$(JOBS)
GRID_RUN = $(GRID_APP) real=clemson_lightbump real.path=$$(ls $(DATA)/*.txt | paste -sd, -)
GRID_VAL = $(GRID_APP) real=shipped real.path=$(VALIDATION_LOGS) transfer.log_role=validation
# The safety rule's validation scenes (set V: four simulated scenes no hypothesis of the bank covers, 46 s each;
# docs/transfer.md, "Safety settings"): the safe arm's prior on scratch is chosen by its worst case there.
VALIDATION := runs/sim/validation
VALIDATION_LOGS = $$(ls $(VALIDATION)/*.parquet | paste -sd, -)
validation-logs: | install
	@test -n "$$(ls $(VALIDATION)/*.parquet 2>/dev/null)" || PYTHON=$(PY) bash benchmarks/results/lightbump_safety/record_validation.sh
run-grid: real-data validation-logs
	$(GRID_RUN) adviser=none,warm_start learner.alpha=$(RUN_ALPHAS)
	$(GRID_RUN) grid=bank
	$(GRID_RUN) grid=safe
	$(GRID_VAL) adviser=none learner.alpha=$(RUN_ALPHAS)
	$(GRID_VAL) grid=safe
	$(PY) -m transfer.report $(GRID_SWEEP) --answer --kind real \
	    --title "lightbump_transfer on the 5 real Roomba logs, bank and safe settings selected leave-one-log-out"

# make run's offline fallback: a Create 2 spinning by a wall and in a corner, 46 s each as the real logs, in the
# simulator's reality domain (its stand-in for the real robot; see docs/simulator.md).
comma := ,
SURROGATES := runs/sim/make-run
SURROGATE_LOGS := $(SURROGATES)/create2_wall_seed101.parquet,$(SURROGATES)/create2_corner_seed102.parquet,$(SURROGATES)/create2_wall_seed103.parquet
surrogate-logs: $(subst $(comma), ,$(SURROGATE_LOGS))
$(SURROGATES)/create2_%.parquet: | install
	$(PY) -m sim.record robot=create2 arena=$(word 1,$(subst _seed, ,$*)) behaviour=spin_constant domain=reality \
	    duration_s=46 seed=$(word 2,$(subst _seed, ,$*)) out=$@ progress=false \
	    "notes='SURROGATE recording made by the simulator (domain=reality) for make run, not by a real robot'"

# The former make run: create_transfer (Create 1) on the shipped surrogate log, arms x seeds, then the report.
create-transfer: install
	$(PY) -m transfer.app -m experiment=create_transfer adviser=none,frozen,warm_start seed=$(SEEDS) \
	    transfer.sweep=$(SWEEP) progress=false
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
	$(PY) benchmarks/adviser.py --json runs/bench_adviser.json
	$(PY) benchmarks/autostep.py --json runs/bench_autostep.json
	$(PY) benchmarks/gtd.py --json runs/bench_gtd.json
	$(PY) benchmarks/sim.py --json runs/bench_sim.json
	$(PY) benchmarks/live.py --json runs/bench_live.json
	$(PY) benchmarks/live_growth.py --json runs/bench_live_growth.json
	$(PY) benchmarks/mixture.py --json runs/bench_mixture.json
	$(PY) benchmarks/sweep.py --json runs/bench_sweep.json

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
