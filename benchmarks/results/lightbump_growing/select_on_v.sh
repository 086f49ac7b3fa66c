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
$P benchmarks/results/lightbump_growing/choose_threshold.py --store $R/mlflow.db --sweep g25-v \
    --out $R/selected.json
date
# then set C and the five real logs at each arm's selected threshold
TB=$($P -c "import json; print(json.load(open('$R/selected.json'))['bank']['explained'])")
TS=$($P -c "import json; print(json.load(open('$R/selected.json'))['safe']['explained'])")
echo "selected on V: bank $TB, safe $TS"
O="experiment=lightbump_transfer learner.alpha=0.3 paths.root=$R progress=false plot.enabled=false
   hydra/launcher=joblib hydra.launcher.n_jobs=2"
C=${SETC:-$PWD/runs/sim/set_c}
D=${DATA:-$PWD/runs/data/clemson-roomba}
for set in c real; do
    if [ $set = c ]; then L="real=shipped real.path=$(ls $C/*.parquet | paste -sd, -)"; else
        L="real=clemson_lightbump real.path=$(ls $D/*.txt | paste -sd, -)"; fi
    S=transfer.sweep=g25-$set-grow-sel
    $P -m transfer.app -m $O $L adviser=none $S
    $P -m transfer.app -m $O $L adviser=bank adviser.bank.grow.enabled=true adviser.bank.grow.explained=$TB $S
    $P -m transfer.app -m $O $L adviser=safe adviser.bank.grow.enabled=true adviser.bank.grow.explained=$TS $S
    $P -m transfer.report g25-$set-grow-sel --tracking-uri sqlite:///$R/mlflow.db --out $R/reports --no-log 2>&1 \
        | tail -12
done
date
