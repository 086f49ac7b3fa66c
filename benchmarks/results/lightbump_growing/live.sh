#!/bin/bash
# Issue 25, Deliver 3, live: the growing bank through sim.serve.  Declared 2026-12-25 09:45, before any of these runs.
# Each scene of set C (record_set_c.sh: uncovered, fixed by 1ee3a67) and of set V (lightbump_safety/
# record_validation.sh) is played by the virtual Create -- `python -m sim.serve`, domain=reality, realtime (a frame
# every 15 ms by the wall clock), the scene's seed -- and a live session (`python -m transfer.live`) drives it for
# 46 s with the scene's behaviour and learns with adviser=safe and conf/experiment/lightbump_transfer.yaml's growth
# (declared 07:56), the real GVFs' step size 0.3 as offline, at two thresholds:
#   explained=0.25: what set V selected for both arms (select_on_v.sh): the protocol's setting;
#   explained=0.75: where V's logs grew offline: the live machinery measured where it acts.
# The fit and the training run in the growth's worker process on this 2-core machine beside the virtual robot and
# the learner, so the latency is what it costs here.  Then every capture is replayed offline (transfer.app
# real=oi_stream) with the same settings, none / safe with growth at the same threshold, in sweeps g25-live-<thr>:
# the offline growth's trigger and join on the same stream, and the AUC ratios.  live_compare.py tabulates.
# 09:50, after 4 sessions: the replays now pass each session's seed (it seeds the advisers' simulated sessions too, so
# with seed 0 the replay's bank was not the session's); the sessions already recorded are kept (not re-run).
# 10:01: a replay that fails (a session the safety stop ended at frame 0) no longer ends the script.
set -e
cd "${WORKTREE:-.}"
P=${PYTHON:-.venv/bin/python}
R=${ROOT:-$PWD/runs/g25live}
O="experiment=lightbump_transfer learner.alpha=0.3 paths.root=$R"
mkdir -p $R/live
# name | sim.serve scene | live behaviour | seed
SCENES=(
  "c_wall036|arena=wall sim.arena.walls.0.distance=0.36|spin_random_speed|31"
  "c_corner034|arena=corner sim.arena.walls.0.distance=0.34 sim.arena.walls.1.distance=0.34|spin_constant|32"
  "c_corner022_040|arena=corner sim.arena.walls.0.distance=0.22 sim.arena.walls.1.distance=0.40|spin_constant|33"
  "c_wall045|arena=wall sim.arena.walls.0.distance=0.45|spin_random_speed|34"
  "v_wall040|arena=wall sim.arena.walls.0.distance=0.40|spin_constant|21"
  "v_corner|arena=corner|spin_random_speed|22"
  "v_box_room|arena=box_room sim.arena.robot_start.x=0.25 sim.arena.robot_start.y=-0.25|spin_random_speed|23"
  "v_wall012|arena=wall sim.arena.walls.0.distance=0.12|spin_random_speed|24"
)
date
# the advisers first (trained once, cached: every session and replay below finds them)
$P -m transfer.app $O adviser=safe real=shipped real.path=$(ls ${SETC:-$PWD/runs/sim/set_c}/*.parquet | head -1) \
   progress=false plot.enabled=false transfer.sweep=g25-live-warm > $R/warm.log 2>&1
date
for thr in 0.25 0.75; do
  for s in "${SCENES[@]}"; do
    IFS='|' read -r name scene beh seed <<< "$s"
    [ -f $R/live/$name-$thr.oi.summary.json ] && continue  # recorded already (a restart)
    $P -m sim.serve robot=create2 domain=reality realtime=true seed=$seed $scene > $R/live/$name-$thr.serve.txt 2>&1 &
    SPID=$!
    for i in $(seq 50); do grep -q "^port: " $R/live/$name-$thr.serve.txt && break; sleep 0.2; done
    PORT=$(grep "^port: " $R/live/$name-$thr.serve.txt | head -1 | cut -d' ' -f2)
    $P -m transfer.live $O adviser=safe adviser.bank.grow.enabled=true adviser.bank.grow.explained=$thr \
       port=$PORT duration_s=46 behaviour=$beh seed=$seed out=$R/live/$name-$thr.oi > $R/live/$name-$thr.live.txt 2>&1 || true
    kill -INT $SPID; wait $SPID || true
    grep -E "grow|stopped|ended|reason" $R/live/$name-$thr.live.txt | tail -4
  done
  date
  for s in "${SCENES[@]}"; do  # the session's seed: its advisers' too (the same bank offline)
    IFS='|' read -r name scene beh seed <<< "$s"
    $P -m transfer.app -m $O real=oi_stream real.path=$R/live/$name-$thr.oi seed=$seed adviser=none,safe \
       adviser.bank.grow.enabled=true adviser.bank.grow.explained=$thr progress=false plot.enabled=false \
       transfer.sweep=g25-live-$thr hydra/launcher=joblib hydra.launcher.n_jobs=2 >> $R/replay-$thr.log 2>&1 || \
       echo "$name-$thr: no replay (a session stopped at its first frames has too few to learn on)"
  done
  $P -m transfer.report g25-live-$thr --tracking-uri sqlite:///$R/mlflow.db --out $R/reports --no-log 2>&1 | tail -12
  date
done
$P benchmarks/results/lightbump_growing/live_compare.py --root $R --out benchmarks/results/lightbump_growing/live.md
