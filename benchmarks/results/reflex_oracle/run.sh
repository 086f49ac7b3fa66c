#!/bin/bash
# Issue 26, item 4, declared 2026-12-25 11:55 before any episode of it ran: the oracle reflex, the control that
# bounds every arm from above -- the same reflex and response reading the true return of its question (the simulator
# drives forward from each state and comes back: reflex.source=oracle) instead of a learned prediction. tau 0.5 (the
# reflex's default) fixed, not tuned: the oracle fires iff the first bump under forward is <= 23 packets (0.35 s)
# ahead, so it cannot make a false alarm (horizon 33 packets). Why: it says whether the response and the question can
# reach the goal at all, i.e. whether what is left is the prediction. Held: seeds 128-139, never used before: no
# reflex, warm_start near at its tau of ../reflex_bank_tuning/h26b-tune-near (0.5), the oracle at 0.5 (h26g-held-near).
set -e
cd "${WORKTREE:-.}"
P=${PYTHON:-.venv/bin/python}
R=${ROOT:-$PWD/runs/h26g}
NEAR=$(for i in 0 1 2 3 4 5; do printf "transfer.features.signals.$i.high=1000 "; done)
O="control.duration_s=120 hydra/launcher=joblib hydra.launcher.n_jobs=2 paths.root=$R progress=false plot.enabled=false"
rep() { $P -m transfer.control.report $1 --tracking-uri sqlite:///$R/mlflow.db --out $R/reports --no-log 2>&1 | tail -3; }
date
SEEDS=128,129,130,131,132,133,134,135,136,137,138,139
S="transfer.sweep=h26g-held-near"
$P -m transfer.app -m experiment=reflex_control adviser=none reflex=none seed=$SEEDS $S $O $NEAR
$P -m transfer.app -m experiment=reflex_control adviser=warm_start reflex=bump reflex.threshold=0.5 seed=$SEEDS $S $O $NEAR
$P -m transfer.app -m experiment=reflex_control adviser=none reflex=bump reflex.source=oracle reflex.threshold=0.5 seed=$SEEDS $S $O $NEAR
rep h26g-held-near
date
