#!/bin/bash
# Issue 25, Deliver 3, declared 2026-12-25 08:06, before any of these runs: with the declared trigger
# (adviser.bank.grow.explained = 0.0: "no better than predicting 0") the bank grew on none of set C's four logs, so
# the trigger's threshold is a setting to select, as the safe arm's prior is: on set V, the four validation scenes no
# hypothesis covers (make validation-logs; transfer.log_role=validation), never on set C or the real logs.
# Grid: explained in {0.0, 0.25, 0.5, 0.75}; per arm (bank, safe) the threshold of the lowest mean AUC ratio over
# V's four logs (against none at the same alpha, 0.3), ties to the larger threshold; then set C and the five real
# logs at each arm's selected threshold (run.sh's sweeps g25-c-grow-sel, g25-real-grow-sel).
# 08:20: re-run as G=v2 after the real GVFs of a grown bank were changed (transfer/sim2real/topology.py,
# _grown_topology): on V (sweep g25-v) growth at 0.75 improved the advice (zero-shot 0.84 -> 0.63, 0.76 -> 0.62) but
# worsened the AUC ratio (0.98 -> 1.23, 0.89 -> 1.13), because the real GVFs' prior switched under a correction
# learned for the old one; now the GVFs that had the bank as their prior keep it and new ones start from the grown
# bank at the join, combined as members that join late.  Set C was not read in between (the one sweep at the
# thresholds selected then, g25-c-grow-sel, was stopped and its runs deleted before its report).
set -e
cd "${WORKTREE:-.}"
G=${G:-v}
P=${PYTHON:-.venv/bin/python}
R=${ROOT:-$PWD/runs/g25}
V=${VAL:-$PWD/runs/sim/validation}
O="experiment=lightbump_transfer transfer.log_role=validation learner.alpha=0.3 paths.root=$R progress=false plot.enabled=false
   hydra/launcher=joblib hydra.launcher.n_jobs=2"
date
$P -m transfer.app -m $O real=shipped real.path=$(ls $V/*.parquet | paste -sd, -) adviser=none \
    transfer.sweep=g25-$G
$P -m transfer.app -m $O real=shipped real.path=$(ls $V/*.parquet | paste -sd, -) adviser=bank,safe \
    adviser.bank.grow.enabled=true adviser.bank.grow.explained=0.0,0.25,0.5,0.75 transfer.sweep=g25-$G
$P benchmarks/results/lightbump_growing/choose_threshold.py --store $R/mlflow.db --sweep g25-$G \
    --out $R/selected-$G.json
date
# then set C and the five real logs at each arm's selected threshold
TB=$($P -c "import json; print(json.load(open('$R/selected-$G.json'))['bank']['explained'])")
TS=$($P -c "import json; print(json.load(open('$R/selected-$G.json'))['safe']['explained'])")
echo "selected on V: bank $TB, safe $TS"
O="experiment=lightbump_transfer learner.alpha=0.3 paths.root=$R progress=false plot.enabled=false
   hydra/launcher=joblib hydra.launcher.n_jobs=2"
C=${SETC:-$PWD/runs/sim/set_c}
D=${DATA:-$PWD/runs/data/clemson-roomba}
for set in c real; do
    if [ $set = c ]; then L="real=shipped real.path=$(ls $C/*.parquet | paste -sd, -)"; else
        L="real=clemson_lightbump real.path=$(ls $D/*.txt | paste -sd, -)"; fi
    S=transfer.sweep=g25-$set-grow-sel-$G
    $P -m transfer.app -m $O $L adviser=none $S
    $P -m transfer.app -m $O $L adviser=bank adviser.bank.grow.enabled=true adviser.bank.grow.explained=$TB $S
    $P -m transfer.app -m $O $L adviser=safe adviser.bank.grow.enabled=true adviser.bank.grow.explained=$TS $S
    $P -m transfer.report g25-$set-grow-sel-$G --tracking-uri sqlite:///$R/mlflow.db --out $R/reports --no-log 2>&1 \
        | tail -12
done
date
