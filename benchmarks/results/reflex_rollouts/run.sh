#!/bin/bash
# Issue 26, item 4, declared 2026-12-25 12:00 before any episode of it ran: warm_start near whose adviser is fitted to
# the true returns of forward rollouts in simulation (adviser.fit=rollouts: every 32 packets of its 20-minute nominal
# session the simulator drives forward from that state and comes back; the adviser is the ridge least-squares fit of
# those returns on the real GVFs' own features, the ridge chosen from {1, 10, 100, 1000} on the last fifth of the
# sampled states; transfer/sim2real/rollouts.py), instead of TD(lambda) with importance sampling on the session.
# Why: the oracle (../reflex_oracle) says the prediction is what is left; in simulation an off-policy question can be
# answered without importance sampling. Diagnostics before this was declared (not results): on two wander episodes
# of the reality robot (seeds 60, 62, already read), a ridge fit of such returns from 8 nominal minutes had NRMSE
# 0.54-0.75 against the true return, the TD advisers about 0.81 (../reflex_offpolicy_error.md).
# Tuning seeds 50-53, tau in 0.3..0.7; the rule (most first-minute collisions avoided at <= 1 false alarm a minute,
# ties to the larger tau) chooses tau. Held: seeds 128-139, never used before this run and ../reflex_oracle (run at the
# same time, declared before): no reflex, warm_start near rollouts at its tau, and the random reflex matched per seed
# to it (h26h-held). The control, warm_start near with the TD adviser at 0.5 on the same seeds, is
# ../reflex_oracle's h26g-held-near.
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
S="transfer.sweep=h26h-tune"
$P -m transfer.app -m experiment=reflex_control adviser=none reflex=none seed=50,51,52,53 $S $O $NEAR
$P -m transfer.app -m experiment=reflex_control adviser=warm_start $F reflex=bump reflex.threshold=0.3,0.4,0.5,0.6,0.7 seed=50,51,52,53 $S $O $NEAR
rep h26h-tune
T=$(tau $R/reports/h26h-tune/operating_points.json warm_start)
echo "rollouts: tau $T"
date
SEEDS=128,129,130,131,132,133,134,135,136,137,138,139
S="transfer.sweep=h26h-held"
$P -m transfer.app -m experiment=reflex_control adviser=none reflex=none seed=$SEEDS $S $O $NEAR
$P -m transfer.app -m experiment=reflex_control adviser=warm_start $F reflex=bump reflex.threshold=$T seed=$SEEDS $S $O $NEAR
$P -m transfer.app -m experiment=reflex_control adviser=none reflex=random reflex.match_sweep=h26h-held reflex.match_arm=warm_start reflex.match_source=real reflex.match_threshold=$T seed=$SEEDS $S $O $NEAR
rep h26h-held
date
