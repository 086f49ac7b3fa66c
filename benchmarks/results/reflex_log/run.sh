#!/bin/bash
# Issue 26, item 4, declared 2026-12-25 11:21 before any episode of it ran: warm_start with each light bump tile coded
# in ln(x + 20) instead of x (experiment=reflex_control_log; the same signals, pairs, tilings and tiles, one transform
# changed). Why: in the records of held seeds already read (92-95, warm_start near), 10 of the 14 missed first-minute
# collisions had a light bump above 1000 counts in the last 10 packets (the near features put every reading above
# 1000 in one tile), 10 of 14 the brightest a side sensor; and ln x resolves equal steps of ln(d + d0), finest close
# to an obstacle (conf/experiment/reflex_control_log.yaml). The looming features (../reflex_looming, run before this
# was declared) raised the false alarms.
# Tuning seeds 50-53, tau in 0.3..0.7, the standard response; the rule (most first-minute collisions avoided at <= 1
# false alarm a minute, ties to the larger tau) chooses tau. Held: seeds 116-127, never used before: no reflex,
# warm_start log at its tau and the random reflex matched per seed to it (h26f-held); no reflex and warm_start near,
# the control, at its tau of ../reflex_bank_tuning/h26b-tune-near (0.5) (h26f-held-near).
set -e
cd "${WORKTREE:-.}"
P=${PYTHON:-.venv/bin/python}
R=${ROOT:-$PWD/runs/h26f}
NEAR=$(for i in 0 1 2 3 4 5; do printf "transfer.features.signals.$i.high=1000 "; done)
O="control.duration_s=120 hydra/launcher=joblib hydra.launcher.n_jobs=2 paths.root=$R progress=false plot.enabled=false"
L="experiment=reflex_control_log"
rep() { $P -m transfer.control.report $1 --tracking-uri sqlite:///$R/mlflow.db --out $R/reports --no-log 2>&1 | tail -3; }
tau() { $P -c "import json,sys; print(json.load(open(sys.argv[1]))['chosen'][sys.argv[2]]['threshold'])" "$1" "$2"; }
date
S="transfer.sweep=h26f-tune"
$P -m transfer.app -m $L adviser=none reflex=none seed=50,51,52,53 $S $O
$P -m transfer.app -m $L adviser=warm_start reflex=bump reflex.threshold=0.3,0.4,0.5,0.6,0.7 seed=50,51,52,53 $S $O
rep h26f-tune
T=$(tau $R/reports/h26f-tune/operating_points.json warm_start)
echo "log: tau $T"
date
SEEDS=116,117,118,119,120,121,122,123,124,125,126,127
S="transfer.sweep=h26f-held"
$P -m transfer.app -m $L adviser=none reflex=none seed=$SEEDS $S $O
$P -m transfer.app -m $L adviser=warm_start reflex=bump reflex.threshold=$T seed=$SEEDS $S $O
$P -m transfer.app -m $L adviser=none reflex=random reflex.match_sweep=h26f-held reflex.match_arm=warm_start reflex.match_source=real reflex.match_threshold=$T seed=$SEEDS $S $O
rep h26f-held
S="transfer.sweep=h26f-held-near"
$P -m transfer.app -m experiment=reflex_control adviser=none reflex=none seed=$SEEDS $S $O $NEAR
$P -m transfer.app -m experiment=reflex_control adviser=warm_start reflex=bump reflex.threshold=0.5 seed=$SEEDS $S $O $NEAR
rep h26f-held-near
date
