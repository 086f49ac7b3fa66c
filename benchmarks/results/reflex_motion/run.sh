#!/bin/bash
# Issue 26, item 4, declared 2026-12-25 13:55 before any episode of it ran: the robot's motion among the features.
# Two cells, each warm_start (the real GVF starts from the sim-trained adviser and learns on by off-policy TD(lambda)
# with importance sampling):
#   motion: experiment=reflex_control_motion -- the near light bumps and the drive command in effect (requested left
#           and right wheel velocities, OI packets 41-42), tile coded alone and each with every light bump; advisers
#           learned in the nominal simulation, as before;
#   wheels: experiment=reflex_control_motion_wheels -- the same features, the advisers' simulator with the wheel
#           speed gains of conf/sim/domain/calibrated.yaml (transfer.calibrate on two real logs, 2026-12-16), the
#           rest nominal.
# Why: the oracle (../reflex_oracle) says the prediction is what is left.  Diagnostics before this was declared (not
# results; reality episodes of seeds 60 and 62, already read; one 10-minute simulated session per variant): the
# least-squares fit of forward-rollout returns on the near features had NRMSE 0.58-0.70 against the true return; with
# the drive command 0.56-0.66; with it and the adviser's wheels 1.2x nominal 0.49-0.61 (the calibrated wheels
# 0.51-0.61).  Among forward-driving states about to bump (G > 0.5), the fit's share above 0.4: 0.57-0.61 -> 0.71-0.77.
# Tuning seeds 50-53, tau in 0.3..0.7; the rule (most first-minute collisions avoided at <= 1 false alarm a minute,
# ties to the larger tau) chooses each cell's tau.  The cell with more first-minute collisions avoided on the tuning
# seeds at its tau is the candidate for the goal; both are reported.  Held: seeds 140-151, never used before: no
# reflex, each cell at its tau, a random reflex matched per seed to each, and the control on the same seeds:
# warm_start near (experiment=reflex_control, light bumps over [0, 1000], no drive command, nominal advisers) at
# tau 0.5, its tau by the same rule on the same tuning seeds (../reflex_bank_tuning).
set -e
cd "${WORKTREE:-.}"
P=${PYTHON:-.venv/bin/python}
R=${ROOT:-$PWD/runs/h26j}
NEAR=$(for i in 0 1 2 3 4 5; do printf "transfer.features.signals.$i.high=1000 "; done)
O="control.duration_s=120 hydra/launcher=joblib hydra.launcher.n_jobs=2 paths.root=$R progress=false plot.enabled=false"
TAUS=0.3,0.4,0.5,0.6,0.7
rep() { $P -m transfer.control.report $1 --tracking-uri sqlite:///$R/mlflow.db --out $R/reports --no-log 2>&1 | tail -3; }
tau() { $P -c "import json,sys; print(json.load(open(sys.argv[1]))['chosen'][sys.argv[2]]['threshold'])" "$1" "$2"; }
avoided() { $P -c "import json,sys; print(json.load(open(sys.argv[1]))['chosen'][sys.argv[2]]['avoided_first_min'])" "$1" "$2"; }
date
for C in motion wheels; do
  E=reflex_control_motion; [ $C = wheels ] && E=reflex_control_motion_wheels
  S="transfer.sweep=h26j-tune-$C"
  $P -m transfer.app -m experiment=$E adviser=none reflex=none seed=50,51,52,53 $S $O
  $P -m transfer.app -m experiment=$E adviser=warm_start reflex=bump reflex.threshold=$TAUS seed=50,51,52,53 $S $O
  rep h26j-tune-$C
done
TM=$(tau $R/reports/h26j-tune-motion/operating_points.json warm_start)
TW=$(tau $R/reports/h26j-tune-wheels/operating_points.json warm_start)
echo "motion: tau $TM, avoided $(avoided $R/reports/h26j-tune-motion/operating_points.json warm_start)"
echo "wheels: tau $TW, avoided $(avoided $R/reports/h26j-tune-wheels/operating_points.json warm_start)"
date
SEEDS=140,141,142,143,144,145,146,147,148,149,150,151
for C in motion wheels; do
  E=reflex_control_motion; T=$TM; [ $C = wheels ] && E=reflex_control_motion_wheels && T=$TW
  S="transfer.sweep=h26j-held-$C"
  $P -m transfer.app -m experiment=$E adviser=none reflex=none seed=$SEEDS $S $O
  $P -m transfer.app -m experiment=$E adviser=warm_start reflex=bump reflex.threshold=$T seed=$SEEDS $S $O
  $P -m transfer.app -m experiment=$E adviser=none reflex=random reflex.match_sweep=h26j-held-$C reflex.match_arm=warm_start reflex.match_source=real reflex.match_threshold=$T seed=$SEEDS $S $O
  rep h26j-held-$C
done
S="transfer.sweep=h26j-held-near"
$P -m transfer.app -m experiment=reflex_control adviser=none reflex=none seed=$SEEDS $S $O $NEAR
$P -m transfer.app -m experiment=reflex_control adviser=warm_start reflex=bump reflex.threshold=0.5 seed=$SEEDS $S $O $NEAR
rep h26j-held-near
date
