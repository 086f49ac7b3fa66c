#!/bin/bash
# Issue 26, item 4, declared 2026-12-25 14:30 after reading run.sh's and run_wheels.sh's reports (held seeds 140-151
# included), before any episode of this script: is the drive command's false alarms the online learner's, or the
# sim-trained adviser's?  One cell: the reflex on the frozen adviser of experiment=reflex_control_motion_wheels
# (adviser=frozen reflex.source=adviser: the adviser learned in simulation, never learning on the robot).
# Why: the ridge fits of run.sh's diagnostics (wander episodes) had no more false positives with the drive command;
# in h26j-tune-motion 62 of 107 false alarms came while the behaviour was driving forward, not after the reflex's turn.
# Tuning seeds 50-53, tau in 0.3..0.7, the rule as in run.sh.  Held: FRESH seeds 152-163 (140-151 have been read):
# no reflex, the cell at its tau, a random reflex matched per seed to it, and the control warm_start near
# (experiment=reflex_control, light bumps over [0, 1000]) at tau 0.5 on the same seeds.
set -e
cd "${WORKTREE:-.}"
P=${PYTHON:-.venv/bin/python}
R=${ROOT:-$PWD/runs/h26l}
NEAR=$(for i in 0 1 2 3 4 5; do printf "transfer.features.signals.$i.high=1000 "; done)
O="control.duration_s=120 hydra/launcher=joblib hydra.launcher.n_jobs=2 paths.root=$R progress=false plot.enabled=false"
E=experiment=reflex_control_motion_wheels
A="adviser=frozen reflex=bump reflex.source=adviser"
rep() { $P -m transfer.control.report $1 --tracking-uri sqlite:///$R/mlflow.db --out $R/reports --no-log 2>&1 | tail -3; }
tau() { $P -c "import json,sys; print(json.load(open(sys.argv[1]))['chosen'][sys.argv[2]]['threshold'])" "$1" "$2"; }
date
S="transfer.sweep=h26l-tune"
$P -m transfer.app -m $E adviser=none reflex=none seed=50,51,52,53 $S $O
$P -m transfer.app -m $E $A reflex.threshold=0.3,0.4,0.5,0.6,0.7 seed=50,51,52,53 $S $O
rep h26l-tune
T=$(tau $R/reports/h26l-tune/operating_points.json "frozen (on the adviser)")
echo "frozen on the adviser: tau $T"
date
SEEDS=152,153,154,155,156,157,158,159,160,161,162,163
S="transfer.sweep=h26l-held"
$P -m transfer.app -m $E adviser=none reflex=none seed=$SEEDS $S $O
$P -m transfer.app -m $E $A reflex.threshold=$T seed=$SEEDS $S $O
$P -m transfer.app -m $E adviser=none reflex=random reflex.match_sweep=h26l-held reflex.match_arm=frozen reflex.match_source=adviser reflex.match_threshold=$T seed=$SEEDS $S $O
rep h26l-held
S="transfer.sweep=h26l-held-near"
$P -m transfer.app -m experiment=reflex_control adviser=none reflex=none seed=$SEEDS $S $O $NEAR
$P -m transfer.app -m experiment=reflex_control adviser=warm_start reflex=bump reflex.threshold=0.5 seed=$SEEDS $S $O $NEAR
rep h26l-held-near
date
