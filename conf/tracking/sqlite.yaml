# Embedded MLflow store: a sqlite file and an artifact folder under runs/.
enabled: true
uri: sqlite:///runs/mlflow.db
artifact_root: runs/mlartifacts
experiment_name: null
run_name: null
retries: 5
