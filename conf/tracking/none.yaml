# No MLflow: summary.json, plots and predictions are still written to the Hydra run folder.
enabled: false
