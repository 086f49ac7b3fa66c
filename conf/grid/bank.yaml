# @package _global_
# grid=bank: the declared grid of the bank arm's combination settings (python -m transfer.app -m ... grid=bank).
# The report selects each scored log's values leave-one-log-out from these runs, as it selects learner.alpha: the
# values with the best mean AUC on the other real logs (transfer/report/stats.py).  Declared 2026-12-25, before any
# run of this grid was read; the defaults of conf/experiment/lightbump_transfer.yaml (eta 10, pool all, the three
# behaviour hypotheses) were set in earlier sessions after looking at the five real logs, so they are candidates
# here, not the answer.
#   eta    1: the exp-concavity bound's order (gvf/mixture.py); 10: the default (finds a scene within seconds);
#          adaptive: AdaHedge, no rate
#   pool   all: one weight per adviser (the scene is one for all sensors); gvf: one per GVF
#   also   [] or the three behaviour hypotheses of the experiment (box_room spin, box_room wander, wander by the wall)
# Fixed, with their reasons: horizon = timescale (a GVF's own 1/(1-gamma) steps: the weights get a signal after 8-32
# steps on 46-s logs, not the ~150 of the complete return); half_life = none (the advisers are frozen: a member does
# not get better later); the scene distances and arenas (the robot's light-bump range, docs/bank.md).
hydra:
  sweeper:
    params:
      adviser: bank
      learner.alpha: 0.1,0.3,1.0
      adviser.bank.combine.eta: 1.0,10.0,adaptive
      adviser.bank.combine.pool: all,gvf
      adviser.bank.also: "[],[{arena:box_room,behaviour:spin_constant},{arena:box_room,behaviour:wander},{behaviour:wander}]"
