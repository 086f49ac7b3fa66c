# `python -m transfer.app --help`
app_name: transfer.app
header: |
  transfer.app: learn multilayer general value functions online and compare them against the ideal prediction.
  Every run is an MLflow run (default store sqlite:///runs/mlflow.db) plus a Hydra run folder under runs/hydra/
  holding summary.json, plots and predictions.parquet.
footer: |
  Examples:
    python -m transfer.app                                        # the default experiment
    python -m transfer.app experiment=pulses_stochastic seed=3 learner=true_online
    python -m transfer.app -m experiment=pulses_stochastic seed=0,1,2 hydra/launcher=joblib
    python -m transfer.app tracking=none pulses.steps=5000         # no MLflow, a short run
    python -m transfer.app --cfg job                              # print the composed config
  Compare runs: mlflow ui --backend-store-uri sqlite:///runs/mlflow.db
template: |
  ${hydra.help.header}
  Config groups (choose with group=option):
  $APP_CONFIG_GROUPS
  ${hydra.help.footer}
