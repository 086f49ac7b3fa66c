# objective=prediction (short for calibrate/objective=prediction): the zero-shot NRMSE on each calibration log of an
# adviser trained on the simulated session (transfer/sim2real/calibration/objectives/prediction.py documents it).
# The questions, features, learner and session are the experiment's (transfer.questions, transfer.features,
# adviser.learner, features.*, evaluation.eps_tail, transfer.sim_duration_s); null here = take them from the experiment.
name: prediction
questions: null
features: null
learner: null
feature_defaults: null
eps_tail: null
session_s: null       # simulated seconds the adviser learns from; null: the experiment's (transfer.sim_duration_s, 180
                      # s in lightbump_transfer).  Shorter sessions are cheaper but rank robot candidates differently
                      # (Spearman 0.60 at 45 s, 0.79 at 90 s against 180 s on the five real logs: see the README)
