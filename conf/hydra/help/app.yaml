# `python -m transfer.app --help`
app_name: transfer.app
header: |
  transfer.app: learn multilayer general value functions online and compare them against the ideal prediction.
  Every job is an MLflow run (default store sqlite:///runs/mlflow.db; the transfer experiments' simulate/adviser
  stages in the experiment <name>/stages, reports in <name>/reports) plus a run folder holding summary.json, plots,
  predictions.parquet and the job's log: runs/hydra/<experiment>/<time>/ for one job, runs/multirun/<experiment>/
  <time>/<job number>/ for each job of a sweep (-m).
footer: |
  Examples:
    python -m transfer.app                                        # the default experiment
    python -m transfer.app experiment=pulses_stochastic seed=3 learner=true_online
    python -m transfer.app -m experiment=pulses_stochastic seed=0,1,2 hydra/launcher=joblib
    python -m transfer.app -m experiment=create_transfer adviser=none,frozen seed=0,1 transfer.sweep=mine
    python -m transfer.report mine                                # the paired comparison of that sweep
    python -m transfer.app tracking=none pulses.steps=5000         # no MLflow, a short run
    python -m transfer.app --cfg job                              # print the composed config
  Unknown keys are refused with the closest valid one; HYDRA_FULL_ERROR=1 shows the full trace of an error.
  Dashboard: .venv/bin/mlflow ui --backend-store-uri sqlite:///runs/mlflow.db --workers 1 (or: make ui), then open
  http://127.0.0.1:5000 (a report prints the links to its runs and its report run).
template: |
  ${hydra.help.header}
  Config groups (choose with group=option):
  $APP_CONFIG_GROUPS
  ${hydra.help.footer}
