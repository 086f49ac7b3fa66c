#!/bin/bash
# Issue 25, Deliver 3: the growing bank measured, declared 2026-12-25 08:02 before any of these runs (one smoke run
# on set C's wall045 log at 07:54 saw its trigger, fit and join time, not its score).  The settings are
# conf/experiment/lightbump_transfer.yaml's adviser.bank.grow (declared 07:56); the control is the same arm without
# growth (adviser.bank.grow.enabled=false), and from scratch (none) is the baseline of every ratio.  The real GVFs'
# step size is fixed at 0.3 for every arm, before any run: the value leave-one-log-out selected for none, bank and
# safe in every fold of the grid-selected headline (docs/results.md); it is not selected on these logs.
#   set C: the four surrogate scenes of record_set_c.sh (no hypothesis covers them; fixed by a commit first);
#   real:  the five real Roomba logs (covered: does growing cost anything where the bank is right?).
set -e
cd "${WORKTREE:-.}"
P=${PYTHON:-.venv/bin/python}
R=${ROOT:-$PWD/runs/g25}
D=${DATA:-$PWD/runs/data/clemson-roomba}
C=${SETC:-$PWD/runs/sim/set_c}
O="experiment=lightbump_transfer learner.alpha=0.3 paths.root=$R progress=false plot.enabled=false
   hydra/launcher=joblib hydra.launcher.n_jobs=2"
rep() { $P -m transfer.report $1 --tracking-uri sqlite:///$R/mlflow.db --out $R/reports --no-log 2>&1 | tail -25; }
date
for set in c real; do
    if [ $set = c ]; then L="real=shipped real.path=$(ls $C/*.parquet | paste -sd, -)"; else
        L="real=clemson_lightbump real.path=$(ls $D/*.txt | paste -sd, -)"; fi
    $P -m transfer.app -m $O $L adviser=none,bank,safe transfer.sweep=g25-$set
    $P -m transfer.app -m $O $L adviser=none,bank,safe adviser.bank.grow.enabled=true transfer.sweep=g25-$set-grow
    rep g25-$set
    rep g25-$set-grow
    date
done
