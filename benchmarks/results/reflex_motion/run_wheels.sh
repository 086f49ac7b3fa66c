#!/bin/bash
# Issue 26, item 4, declared 2026-12-25 14:00 before any episode of it ran, after reading ../reflex_motion's first
# tuning report (h26j-tune-motion: with the drive command among the features, no tau met the bound of one false alarm
# a minute; 8.1 at tau 0.7), not any held episode: the advisers' simulator wheels calibrated, without the drive
# command.  One cell: warm_start near with experiment=reflex_control_wheels (the near light bumps, as the control's;
# advisers learned in the nominal simulation with the wheel speed gains of conf/sim/domain/calibrated.yaml).
# Why: in the diagnostics of run.sh's header, the adviser's wheels 1.2x nominal alone took the fit's share of
# forward-driving states about to bump above 0.4 from 0.57-0.61 to 0.68-0.72, at no more false positives; and the
# drive command, the other change, reads what the behaviour did, which the reflex changes (its own turns are followed
# by states that, under wander, came after bumps).
# Tuning seeds 50-53, tau in 0.3..0.7, the rule as in run.sh.  Held: seeds 140-151 (as run.sh's): no reflex, the cell
# at its tau, a random reflex matched per seed to it.  The control, warm_start near with nominal advisers at 0.5 on
# the same seeds, is run.sh's h26j-held-near.
set -e
cd "${WORKTREE:-.}"
P=${PYTHON:-.venv/bin/python}
R=${ROOT:-$PWD/runs/h26k}
O="control.duration_s=120 hydra/launcher=joblib hydra.launcher.n_jobs=2 paths.root=$R progress=false plot.enabled=false"
E=experiment=reflex_control_wheels
rep() { $P -m transfer.control.report $1 --tracking-uri sqlite:///$R/mlflow.db --out $R/reports --no-log 2>&1 | tail -3; }
tau() { $P -c "import json,sys; print(json.load(open(sys.argv[1]))['chosen'][sys.argv[2]]['threshold'])" "$1" "$2"; }
date
S="transfer.sweep=h26k-tune"
$P -m transfer.app -m $E adviser=none reflex=none seed=50,51,52,53 $S $O
$P -m transfer.app -m $E adviser=warm_start reflex=bump reflex.threshold=0.3,0.4,0.5,0.6,0.7 seed=50,51,52,53 $S $O
rep h26k-tune
T=$(tau $R/reports/h26k-tune/operating_points.json warm_start)
echo "wheels near: tau $T"
date
SEEDS=140,141,142,143,144,145,146,147,148,149,150,151
S="transfer.sweep=h26k-held"
$P -m transfer.app -m $E adviser=none reflex=none seed=$SEEDS $S $O
$P -m transfer.app -m $E adviser=warm_start reflex=bump reflex.threshold=$T seed=$SEEDS $S $O
$P -m transfer.app -m $E adviser=none reflex=random reflex.match_sweep=h26k-held reflex.match_arm=warm_start reflex.match_source=real reflex.match_threshold=$T seed=$SEEDS $S $O
rep h26k-held
date
