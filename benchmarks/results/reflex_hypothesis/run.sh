#!/bin/bash
# Issue 26, item 4, declared 2026-12-25 16:00 (commit 00fb509; first written here as 16:25, a wrong clock reading)
# after reading every earlier report (../reflex_motion included), before any episode of this script: the advisers'
# robot chosen by the protocol.  The bank (../reflex_bank_*) weighed nine robot hypotheses online and reached
# 72-76 %; calibrating the wheels to two real logs gave 73 % at 0.04 false alarms
# a minute.  Here the same nine hypotheses (conf/experiment/reflex_control.yaml, adviser.bank.scenes, fixed before
# any bank episode from what is known of the real Roombas: both wheels' speed gain 1.0 / 1.2 / 1.4, light-bump gain
# 3010 / 4300 / 6020, i.e. x0.7 / x1 / x1.4 of nominal) are each one warm_start arm with the near features (light bumps
# over [0, 1000], the control's), and the tuning seeds choose one hypothesis and its tau together, by the rule:
#   the most first-minute collisions avoided at <= 1 false alarm a minute (means over seeds 50-53), over every
#   (hypothesis, tau) pair; ties: the larger tau, then the hypothesis nearest nominal (|ln w| + |ln(g / 4300)|);
#   none within the bound: the fewest false alarms.
# Why: the missed collisions begin while driving forward below tau (3.3 of 4.3 a minute in ../reflex_motion's
# h26k-held): the adviser under-predicts the robot, and a hypothesis of a faster robot or dimmer sensors predicts a
# bump sooner at the same reading.  A hypothesis is chosen as tau is, on robot episodes of the tuning seeds; the
# held seeds choose nothing.
# Tuning seeds 50-53, tau in 0.3..0.8 (0.8: the brighter-bump hypotheses predict higher).  Held: FRESH seeds 164-175:
# no reflex, the chosen cell, a random reflex matched per seed to it; and the control, warm_start near with nominal
# advisers at tau 0.5 (the rule's on the same tuning seeds, ../reflex_bank_tuning), on the same seeds.
set -e
cd "${WORKTREE:-.}"
P=${PYTHON:-.venv/bin/python}
R=${ROOT:-$PWD/runs/h26m}
NEAR=$(for i in 0 1 2 3 4 5; do printf "transfer.features.signals.$i.high=1000 "; done)
O="control.duration_s=120 hydra/launcher=joblib hydra.launcher.n_jobs=2 paths.root=$R progress=false plot.enabled=false"
E=experiment=reflex_control
TAUS=0.3,0.4,0.5,0.6,0.7,0.8
rep() { $P -m transfer.control.report $1 --tracking-uri sqlite:///$R/mlflow.db --out $R/reports --no-log 2>&1 | tail -3; }
hyp() { echo "sim.domain.name=robot_w$1_g$2 sim.domain.wheels.speed_gain_left=$1 sim.domain.wheels.speed_gain_right=$1 sim.domain.light_bump.gain=$2"; }
date
for W in 1.0 1.2 1.4; do
  for G in 3010.0 4300.0 6020.0; do
    S="transfer.sweep=h26m-tune-w$W-g$G"
    $P -m transfer.app -m $E adviser=none reflex=none seed=50,51,52,53 $S $O $NEAR
    $P -m transfer.app -m $E adviser=warm_start reflex=bump reflex.threshold=$TAUS seed=50,51,52,53 $S $O $NEAR $(hyp $W $G)
    rep h26m-tune-w$W-g$G
  done
done
read W G T < <($P - "$R/reports" <<'PY'
import json, math, pathlib, sys
rows = []
for f in sorted(pathlib.Path(sys.argv[1]).glob("h26m-tune-w*-g*/operating_points.json")):
    w, g = f.parent.name.removeprefix("h26m-tune-w").split("-g")
    c = json.load(open(f))["chosen"]["warm_start"]
    rows.append((float(w), float(g), c))
    print(f"  w {w} g {g}: tau {c['threshold']}, avoided {c['avoided_first_min']}, FA {c['false_alarms_per_min']}, "
          f"within the bound {c['meets_bound']}", file=sys.stderr)
near = lambda r: abs(math.log(r[0])) + abs(math.log(r[1] / 4300.0))
within = [r for r in rows if r[2]["meets_bound"]]
if within:
    best = min(within, key=lambda r: (-r[2]["avoided_first_min"], -r[2]["threshold"], near(r)))
else:
    best = min(rows, key=lambda r: (r[2]["false_alarms_per_min"], near(r)))
print(best[0], best[1], best[2]["threshold"])
PY
)
echo "chosen: wheels $W, light-bump gain $G, tau $T"
date
SEEDS=164,165,166,167,168,169,170,171,172,173,174,175
S="transfer.sweep=h26m-held"
$P -m transfer.app -m $E adviser=none reflex=none seed=$SEEDS $S $O $NEAR
$P -m transfer.app -m $E adviser=warm_start reflex=bump reflex.threshold=$T seed=$SEEDS $S $O $NEAR $(hyp $W $G)
$P -m transfer.app -m $E adviser=none reflex=random reflex.match_sweep=h26m-held reflex.match_arm=warm_start reflex.match_source=real reflex.match_threshold=$T seed=$SEEDS $S $O $NEAR
rep h26m-held
S="transfer.sweep=h26m-held-near"
$P -m transfer.app -m $E adviser=none reflex=none seed=$SEEDS $S $O $NEAR
$P -m transfer.app -m $E adviser=warm_start reflex=bump reflex.threshold=0.5 seed=$SEEDS $S $O $NEAR
rep h26m-held-near
date
