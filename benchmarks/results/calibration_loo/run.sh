#!/bin/bash
# Issue 25, Deliver 2, declared 2026-12-25 07:50 before any of its candidates ran: the converged leave-one-log-out
# calibration of the robot with the prediction objective, then the bank trained in each fold's calibrated robot
# against the bank on the nominal robot (the control), zero-shot NRMSE and AUC ratio on the held-out log.
#
# The search (fixed here, not chosen on any score): objective=prediction with the 90-s proxy session
# (transfer.calibration.session_s=90: Spearman 0.79 with the 180-s objective, docs/calibration.md), CMA-ES with its
# default population (4 + 3 ln 26 = 13) and step 0.25, seed 0, converged when the best score improved by less than
# 0.2 % over the last 5 generations (transfer.calibration.converge), at most 650 candidates (50 generations) a fold;
# each fold calibrates on the other four logs (never the held-out one).  The candidates of a generation run as
# submitit jobs (its local executor here: 2 jobs, one a core); each generation is checkpointed, so the same command
# resumes a stopped run (the calibration key holds the logs' content, the ranges, the objective and the search, not
# the code, so it resumes across commits).
#
# Then (declared 2026-12-25 07:48, before any bank ran on a calibrated robot): the bank arm at make run's settings
# (adviser=bank defaults) and learning from scratch, alpha 0.3 fixed (selected leave-one-log-out for both in every
# fold of the grid-selected headline), on the five logs: on the nominal robot (the control) and on each held-out
# log's calibrated robot (transfer.calibration.mode=loo with the search above: its cached calibrations).  Compared
# per held-out log by compare.py: zero-shot NRMSE of the bank's advice (the goal: better on >= 4 of 5) and AUC
# ratio against from scratch.
#
#   WORKTREE=/work/c25 PYTHON=/work/main/.venv/bin/python ROOT=/work/main/runs/c25 \
#       bash benchmarks/results/calibration_loo/run.sh calibrate        # then: nominal, calibrated
set -e
cd "${WORKTREE:-.}"
P=${PYTHON:-.venv/bin/python}
R=${ROOT:-$PWD/runs/c25}
D=${DATA:-$PWD/runs/data/clemson-roomba}
export PYTHONPATH=$PWD${PYTHONPATH:+:$PYTHONPATH}
POOL="[$(ls $D/*.txt | paste -sd, -)]"
CAL="transfer.calibration.mode=loo transfer.calibration.logs=$POOL transfer.calibration.objective=prediction
     transfer.calibration.session_s=90 transfer.calibration.budget=650 transfer.calibration.seed=0
     transfer.calibration.converge={tol:0.002,patience:5} transfer.calibration.n_jobs=2
     calibrate/engine@transfer.calibration.engine=submitit"
case "${1:-calibrate}" in
calibrate)
    date
    $P -m transfer.calibrate.study calibrations --out $R/calibrations.json experiment=lightbump_transfer \
        adviser=bank real=clemson_lightbump paths.root=$R $CAL
    date ;;
nominal|calibrated)
    date
    A="experiment=lightbump_transfer real=clemson_lightbump real.path=$(ls $D/*.txt | paste -sd, -) paths.root=$R
       learner.alpha=0.3 progress=false plot.enabled=false hydra/launcher=joblib hydra.launcher.n_jobs=2"
    if [ "$1" = nominal ]; then
        $P -m transfer.app -m $A adviser=none,bank transfer.sweep=c25-nominal
    else
        $P -m transfer.app -m $A adviser=bank transfer.sweep=c25-calibrated $CAL
    fi
    date ;;
esac
