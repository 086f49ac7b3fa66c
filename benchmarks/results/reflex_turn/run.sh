#!/bin/bash
# Issue 26, item 4, declared 2026-12-25 06:31 before any episode of it ran: warm_start with the near features and a
# longer turn in the reflex's response (reflex.turn_s = 0.9 s, about 66 degrees, instead of 0.45 s, about 33).
# Why: on the held seeds read so far (60-71, 80-91) about a third of the remaining first-minute collisions began while
# the response was under way (python -m transfer.control.causes): after a 33-degree turn the robot often drives back
# into the same wall or corner.  The random reflex matched to it makes the same response, so driving less is
# controlled for.  Tuning seeds 50-53, tau in 0.3..0.7; the rule (most first-minute collisions avoided at <= 1 false
# alarm a minute, ties to the larger tau) chooses tau.  Held: seeds 92-103, never used before: no reflex,
# warm_start near with the standard turn at its tau of h26b-tune-near (0.5: the control), the longer turn at its tau,
# and the random reflex matched per seed to the longer turn.
set -e
cd "${WORKTREE:-.}"
P=${PYTHON:-.venv/bin/python}
R=${ROOT:-$PWD/runs/h26d}
NEAR=$(for i in 0 1 2 3 4 5; do printf "transfer.features.signals.$i.high=1000 "; done)
O="control.duration_s=120 hydra/launcher=joblib hydra.launcher.n_jobs=2 paths.root=$R progress=false plot.enabled=false"
rep() { $P -m transfer.control.report $1 --tracking-uri sqlite:///$R/mlflow.db --out $R/reports --no-log 2>&1 | tail -3; }
tau() { $P -c "import json,sys; print(json.load(open(sys.argv[1]))['chosen'][sys.argv[2]]['threshold'])" "$1" "$2"; }
date
S="transfer.sweep=h26d-tune"
$P -m transfer.app -m experiment=reflex_control adviser=none reflex=none seed=50,51,52,53 $S $O $NEAR
$P -m transfer.app -m experiment=reflex_control adviser=warm_start reflex=bump reflex.turn_s=0.9 reflex.threshold=0.3,0.4,0.5,0.6,0.7 seed=50,51,52,53 $S $O $NEAR
rep h26d-tune
T=$(tau $R/reports/h26d-tune/operating_points.json warm_start)
echo "longer turn: tau $T"
date
SEEDS=92,93,94,95,96,97,98,99,100,101,102,103
S="transfer.sweep=h26d-held"
$P -m transfer.app -m experiment=reflex_control adviser=none reflex=none seed=$SEEDS $S $O $NEAR
$P -m transfer.app -m experiment=reflex_control adviser=warm_start reflex=bump reflex.turn_s=0.9 reflex.threshold=$T seed=$SEEDS $S $O $NEAR
$P -m transfer.app -m experiment=reflex_control adviser=none reflex=random reflex.turn_s=0.9 reflex.match_sweep=h26d-held reflex.match_arm=warm_start reflex.match_source=real reflex.match_threshold=$T seed=$SEEDS $S $O $NEAR
rep h26d-held
S="transfer.sweep=h26d-held-std"
$P -m transfer.app -m experiment=reflex_control adviser=none reflex=none seed=$SEEDS $S $O $NEAR
$P -m transfer.app -m experiment=reflex_control adviser=warm_start reflex=bump reflex.threshold=0.5 seed=$SEEDS $S $O $NEAR
rep h26d-held-std
date
