# objective=prediction (short for calibrate/objective=prediction): the zero-shot NRMSE on each calibration log of an
# adviser trained on the simulated session (sim/calibrate/objectives/prediction.py documents it).
# The questions, features and learner are the experiment's (transfer.questions, transfer.features, adviser.learner,
# features.*, evaluation.eps_tail); null here = take them from the experiment.
name: prediction
questions: null
features: null
learner: null
feature_defaults: null
eps_tail: null
session_s: 45.0       # simulated seconds the adviser learns from (the experiment's advisers: transfer.sim_duration_s)
