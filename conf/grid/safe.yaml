# @package _global_
# grid=safe: the declared grid of the safe arm (python -m transfer.app -m ... grid=safe): the bank's grid (grid=bank,
# whose comment says why these values) jointly with the prior weight on learning from scratch.  Leave-one-log-out
# selects them together per scored log, with learner.alpha (scratch_prior: below).  Declared 2026-12-25, before any
# run of it was read.
#   scratch_prior  0.5: the uniform prior; 0.9; 0.99: the default (set after looking at the five logs)
# scratch_prior is a safety setting (transfer/report/stats.py, SAFETY_SETTINGS): on logs the bank covers the less
# weight on scratch the better, so selected there it picks the least safety.  With validation runs of the sweep
# (transfer.log_role=validation, on logs of scenes the bank does not cover) the report chooses it by its worst AUC
# ratio to learning from scratch there, and every rule selects the other settings at that value; without them,
# leave-one-log-out selects it on the covered logs with the rest, and the report warns.
# Fixed, with their reasons (gvf/mixture.py): the safe combination's eta = adaptive (AdaHedge: its regret to learning
# from scratch is bounded with no rate to choose), pool = gvf (the bound holds per GVF: each prediction is safe on
# its own), horizon = return (the loss is then exactly the error the NRMSE curves score).
defaults:
  - bank
  - _self_
hydra:
  sweeper:
    params:
      adviser: safe
      adviser.bank.scratch_prior: 0.5,0.9,0.99
