# A shared MLflow tracking server (start one with `make mlflow-server`): the mode for parallel and cluster sweeps,
# where many jobs write at once.  Artifacts go through the server (--artifacts-destination).
enabled: true
uri: http://127.0.0.1:5000
artifact_root: null
experiment_name: null
run_name: null
retries: 5
