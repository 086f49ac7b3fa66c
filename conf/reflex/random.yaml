# reflex=random: the control for firing itself.  The same response as reflex=bump (back off for 0.3 s, turn in place
# left or right at random for 0.45 s: conf/reflex/bump.yaml, taken whole below), fired at random times: at every
# packet on which it is idle, with probability q whatever the prediction (its own coin), so that it fires
# rate_per_min times a minute on average, q = r / (N - r (L - 1)) (N packets a minute, L packets a response;
# transfer/control/reflex.py).  It answers "how much of an arm's cut comes from backing off and turning that often,
# rather than from predicting when?".  mu stays exact: at an idle packet mu(a) = q [a = backward] + (1 - q) mu_b(a).
#   python -m transfer.app experiment=reflex_control adviser=none reflex=random reflex.rate_per_min=20 seed=10
# matched per seed: the firings per minute of the reference cell's run with the same seed in sweep SWEEP, read from
# the MLflow store (tags stage=control, arm, reflex_source, reflex_threshold, seed, sweep/SWEEP); run it first:
#   python -m transfer.app experiment=reflex_control adviser=none reflex=random reflex.match_sweep=SWEEP seed=10
defaults:
  - bump
  - _self_

name: random
kind: random
source: real           # the prediction is not read (only recorded as `watched`): the arm's own GVF, in any arm
rate_per_min: null     # firings per minute; null: the reference cell's rate on the same seed (match_sweep)
match_sweep: null      # the sweep (transfer.sweep) holding the reference cell's runs
match_arm: frozen      # the reference cell: its arm (adviser=...) ...
match_source: adviser  # ... what its reflex read (reflex.source) ...
match_threshold: null  # ... and its threshold (reflex.threshold; null: the only one in the sweep for that seed)
