#!/bin/bash
# Issue 25, Deliver 3, declared 2026-12-25 08:06, before any of these runs: with the declared trigger
# (adviser.bank.grow.explained = 0.0: "no better than predicting 0") the bank grew on none of set C's four logs, so
# the trigger's threshold is a setting to select, as the safe arm's prior is: on set V, the four validation scenes no
# hypothesis covers (make validation-logs; transfer.log_role=validation), never on set C or the real logs.
# Grid: explained in {0.0, 0.25, 0.5, 0.75}; per arm (bank, safe) the threshold of the lowest mean AUC ratio over
# V's four logs (against none at the same alpha, 0.3), ties to the larger threshold; then set C and the five real
# logs at each arm's selected threshold (run.sh's sweeps g25-c-grow-sel, g25-real-grow-sel).
set -e
cd "${WORKTREE:-.}"
P=${PYTHON:-.venv/bin/python}
R=${ROOT:-$PWD/runs/g25}
V=${VAL:-$PWD/runs/sim/validation}
O="experiment=lightbump_transfer transfer.log_role=validation learner.alpha=0.3 paths.root=$R progress=false plot.enabled=false
   hydra/launcher=joblib hydra.launcher.n_jobs=2"
date
$P -m transfer.app -m $O real=shipped real.path=$(ls $V/*.parquet | paste -sd, -) adviser=none \
    transfer.sweep=g25-v
$P -m transfer.app -m $O real=shipped real.path=$(ls $V/*.parquet | paste -sd, -) adviser=bank,safe \
    adviser.bank.grow.enabled=true adviser.bank.grow.explained=0.0,0.25,0.5,0.75 transfer.sweep=g25-v
$P benchmarks/results/lightbump_growing/select.py --store $R/mlflow.db --sweep g25-v \
    --out $R/selected.json
date
