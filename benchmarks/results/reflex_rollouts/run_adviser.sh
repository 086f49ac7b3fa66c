#!/bin/bash
# Issue 26, item 4, declared 2026-12-25 12:12 before any episode of it ran, after reading the tuning report of
# run.sh (h26h-tune, seeds 50-53), not its held seeds: the reflex reading the rollout-fitted adviser itself
# (adviser=frozen adviser.fit=rollouts reflex.source=adviser: "frozen (on the adviser)"), not warm_start's real GVF,
# which learns on by off-policy TD(lambda) with importance sampling from the adviser's weights. Why: on the tuning
# seeds warm_start with the rollout adviser was no better than with the TD adviser (9.5 avoided at its tau 0.6);
# the diagnostics of run.sh's header put the rollout fit's error on the reality robot below the online learner's.
# The advisers are those of run.sh (the same cache key: the arm is not part of it). Tuning seeds 50-53, tau in
# 0.3..0.7, the same rule; held: seeds 128-139 (as run.sh and ../reflex_oracle): no reflex, the adviser at its tau,
# the random reflex matched per seed to it (h26i-held).
set -e
cd "${WORKTREE:-.}"
P=${PYTHON:-.venv/bin/python}
R=${ROOT:-$PWD/runs/h26h}
NEAR=$(for i in 0 1 2 3 4 5; do printf "transfer.features.signals.$i.high=1000 "; done)
O="control.duration_s=120 hydra/launcher=joblib hydra.launcher.n_jobs=2 paths.root=$R progress=false plot.enabled=false"
F="adviser.fit=rollouts"
rep() { $P -m transfer.control.report $1 --tracking-uri sqlite:///$R/mlflow.db --out $R/reports --no-log 2>&1 | tail -3; }
tau() { $P -c "import json,sys; print(json.load(open(sys.argv[1]))['chosen'][sys.argv[2]]['threshold'])" "$1" "$2"; }
date
S="transfer.sweep=h26i-tune"
$P -m transfer.app -m experiment=reflex_control adviser=none reflex=none seed=50,51,52,53 $S $O $NEAR
$P -m transfer.app -m experiment=reflex_control adviser=frozen $F reflex=bump reflex.source=adviser reflex.threshold=0.3,0.4,0.5,0.6,0.7 seed=50,51,52,53 $S $O $NEAR
rep h26i-tune
T=$(tau $R/reports/h26i-tune/operating_points.json 'frozen (on the adviser)')
echo "frozen on the rollout adviser: tau $T"
date
SEEDS=128,129,130,131,132,133,134,135,136,137,138,139
S="transfer.sweep=h26i-held"
$P -m transfer.app -m experiment=reflex_control adviser=none reflex=none seed=$SEEDS $S $O $NEAR
$P -m transfer.app -m experiment=reflex_control adviser=frozen $F reflex=bump reflex.source=adviser reflex.threshold=$T seed=$SEEDS $S $O $NEAR
$P -m transfer.app -m experiment=reflex_control adviser=none reflex=random reflex.match_sweep=h26i-held reflex.match_arm=frozen reflex.match_source=adviser reflex.match_threshold=$T seed=$SEEDS $S $O $NEAR
rep h26i-held
date
