#!/bin/bash
# issue 26 item 4, declared 2026-12-25 05:10 before any episode of it ran: the bank over robot hypotheses with the
# near features, its reflex on the bank's combination, with the off-policy targets' control variates
# (adviser.bank.combine.control_variate = member | combination; null, the per-decision targets of 39dd963, as the
# control).  Why: per-decision importance sampling needs coverage; at a firing mu(forward) = 0, so the targets of the
# states just before a firing are cut to 0 -- the bank learns that the states the reflex judged dangerous are safe.
# Tuning seeds 50-53, tau in 0.2..0.7; the rule (most first-minute collisions avoided at <= 1 false alarm a minute,
# ties to the larger tau) chooses tau per variant and the variant among the three.  Held: seeds 80-91, never used
# before: no reflex, the per-decision bank near at its tau, warm_start near at its tau of h26b-tune-near, the chosen
# control-variate variant at its tau, and the random reflex matched per seed to each bank cell.
set -e
cd /work/h26c-wt
P=/work/main/.venv/bin/python
R=/work/main/runs/h26c
NEAR=$(for i in 0 1 2 3 4 5; do printf "transfer.features.signals.$i.high=1000 "; done)
O="control.duration_s=120 hydra/launcher=joblib hydra.launcher.n_jobs=2 paths.root=$R progress=false plot.enabled=false"
TAUS=0.2,0.3,0.4,0.5,0.6,0.7
rep() { $P -m transfer.control.report $1 --tracking-uri sqlite:///$R/mlflow.db --out $R/reports --no-log 2>&1 | tail -3; }
tau() { $P -c "import json,sys; print(json.load(open(sys.argv[1]))['chosen'][sys.argv[2]]['threshold'])" "$1" "$2"; }
date
for V in pd member comb; do
  case $V in pd) CV="";; member) CV="adviser.bank.combine.control_variate=member";; comb) CV="adviser.bank.combine.control_variate=combination";; esac
  S="transfer.sweep=h26c-tune-$V"
  $P -m transfer.app -m experiment=reflex_control adviser=none reflex=none seed=50,51,52,53 $S $O $NEAR
  $P -m transfer.app -m experiment=reflex_control adviser=bank reflex=bump reflex.source=bank reflex.threshold=$TAUS seed=50,51,52,53 $S $O $NEAR $CV
  rep h26c-tune-$V
  date
done
BEST=$($P - $R/reports <<'PY'
import json, sys
c = {}
for v in ("pd", "member", "comb"):
    ch = json.load(open(f"{sys.argv[1]}/h26c-tune-{v}/operating_points.json"))["chosen"]["bank (on the bank)"]
    print(v, ch, file=sys.stderr)
    if ch["meets_bound"]:
        c[v] = ch
cv = {k: v for k, v in c.items() if k != "pd"}
best = max(c, key=lambda k: c[k]["avoided_first_min"])
bestcv = max(cv, key=lambda k: cv[k]["avoided_first_min"])
print(best, bestcv, c["pd"]["threshold"], cv[bestcv]["threshold"])
PY
)
echo "chosen: $BEST"
read B BCV TPD TCV <<< "$BEST"
TWN=$(tau /work/main/benchmarks/results/reflex_bank_tuning/h26b-tune-near/operating_points.json warm_start)
echo "per-decision tau $TPD; control variate $BCV tau $TCV; warm_start near tau $TWN"
SEEDS=80,81,82,83,84,85,86,87,88,89,90,91
case $BCV in member) CV="adviser.bank.combine.control_variate=member";; comb) CV="adviser.bank.combine.control_variate=combination";; esac
S="transfer.sweep=h26c-held-cv"
$P -m transfer.app -m experiment=reflex_control adviser=none reflex=none seed=$SEEDS $S $O $NEAR
$P -m transfer.app -m experiment=reflex_control adviser=bank reflex=bump reflex.source=bank reflex.threshold=$TCV seed=$SEEDS $S $O $NEAR $CV
$P -m transfer.app -m experiment=reflex_control adviser=none reflex=random reflex.match_sweep=h26c-held-cv reflex.match_arm=bank reflex.match_source=bank reflex.match_threshold=$TCV seed=$SEEDS $S $O $NEAR
rep h26c-held-cv
date
S="transfer.sweep=h26c-held-pd"
$P -m transfer.app -m experiment=reflex_control adviser=none reflex=none seed=$SEEDS $S $O $NEAR
$P -m transfer.app -m experiment=reflex_control adviser=bank reflex=bump reflex.source=bank reflex.threshold=$TPD seed=$SEEDS $S $O $NEAR
$P -m transfer.app -m experiment=reflex_control adviser=none reflex=random reflex.match_sweep=h26c-held-pd reflex.match_arm=bank reflex.match_source=bank reflex.match_threshold=$TPD seed=$SEEDS $S $O $NEAR
$P -m transfer.app -m experiment=reflex_control adviser=warm_start reflex=bump reflex.threshold=$TWN seed=$SEEDS $S $O $NEAR
rep h26c-held-pd
date
