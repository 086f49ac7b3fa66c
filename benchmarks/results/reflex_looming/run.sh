#!/bin/bash
# Issue 26, item 4, declared 2026-12-25 11:10 before any episode of it ran: warm_start with the light bumps' log rates
# among its features (experiment=reflex_control_looming: each light bump's reading over [0, 1000] counts, as the near
# features, and its log rate over 5 packets, ln((x_t + 20) / (x_{t-5} + 20)), tile coded alone and with the reading).
# Why: on the held seeds read so far most remaining first-minute collisions were "missed" (driving forward, the
# prediction below tau throughout: 3.33 of 4.92 in ../reflex_turn/h26d-held); in their records the prediction climbs
# only to 0.1-0.45 in the last 0.3 s before the bump. A light bump's reading confounds the distance with the sensor's
# gain and the surface's reflectance; its log rate does not (conf/experiment/reflex_control_looming.yaml).
# Tuning seeds 50-53, tau in 0.3..0.7, the standard response (back off 0.3 s, turn 0.45 s); the rule (most
# first-minute collisions avoided at <= 1 false alarm a minute, ties to the larger tau) chooses tau. Held: seeds
# 104-115, never used before: no reflex, warm_start looming at its tau and the random reflex matched per seed to it
# (h26e-held); no reflex and warm_start near, the control without the rates, at its tau of
# ../reflex_bank_tuning/h26b-tune-near (0.5) (h26e-held-near).
set -e
cd "${WORKTREE:-.}"
P=${PYTHON:-.venv/bin/python}
R=${ROOT:-$PWD/runs/h26e}
NEAR=$(for i in 0 1 2 3 4 5; do printf "transfer.features.signals.$i.high=1000 "; done)
O="control.duration_s=120 hydra/launcher=joblib hydra.launcher.n_jobs=2 paths.root=$R progress=false plot.enabled=false"
L="experiment=reflex_control_looming"
rep() { $P -m transfer.control.report $1 --tracking-uri sqlite:///$R/mlflow.db --out $R/reports --no-log 2>&1 | tail -3; }
tau() { $P -c "import json,sys; print(json.load(open(sys.argv[1]))['chosen'][sys.argv[2]]['threshold'])" "$1" "$2"; }
date
S="transfer.sweep=h26e-tune"
$P -m transfer.app -m $L adviser=none reflex=none seed=50,51,52,53 $S $O
$P -m transfer.app -m $L adviser=warm_start reflex=bump reflex.threshold=0.3,0.4,0.5,0.6,0.7 seed=50,51,52,53 $S $O
rep h26e-tune
T=$(tau $R/reports/h26e-tune/operating_points.json warm_start)
echo "looming: tau $T"
date
SEEDS=104,105,106,107,108,109,110,111,112,113,114,115
S="transfer.sweep=h26e-held"
$P -m transfer.app -m $L adviser=none reflex=none seed=$SEEDS $S $O
$P -m transfer.app -m $L adviser=warm_start reflex=bump reflex.threshold=$T seed=$SEEDS $S $O
$P -m transfer.app -m $L adviser=none reflex=random reflex.match_sweep=h26e-held reflex.match_arm=warm_start reflex.match_source=real reflex.match_threshold=$T seed=$SEEDS $S $O
rep h26e-held
S="transfer.sweep=h26e-held-near"
$P -m transfer.app -m experiment=reflex_control adviser=none reflex=none seed=$SEEDS $S $O $NEAR
$P -m transfer.app -m experiment=reflex_control adviser=warm_start reflex=bump reflex.threshold=0.5 seed=$SEEDS $S $O $NEAR
rep h26e-held-near
date
