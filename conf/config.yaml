# Primary config of `python -m transfer.app`.  Typed by transfer/config/schema.py (base_config): unknown keys fail.
defaults:
  - base_config
  - learner: accumulating
  - features: default
  - topology: pulses_boosting
  - tracking: sqlite
  - adviser: none
  - experiment: pulses_boosting
  - grid: null  # grid=bank | safe: a declared grid the report selects from leave-one-log-out (conf/grid/)
  # where a calibration's candidates run (transfer.calibration; null: local): calibrate/engine@transfer.calibration.engine=submitit
  - /calibrate/engine@transfer.calibration.engine: null
  - override hydra/help: app
  - override hydra/sweeper: covering
  - _self_

seed: 0
progress: true

hydra:
  run:
    dir: ${paths.root}/hydra/${experiment.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: ${paths.root}/multirun/${experiment.name}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  # The console shows each job's results, warnings and errors (transfer.infra.console); its log file,
  # <run folder>/<job>.log, every record (MLflow's INFO lines too, with the logger's name).
  job_logging:
    formatters:
      simple:
        format: "[%(asctime)s] %(message)s"
        datefmt: "%H:%M:%S"
      detailed:
        format: "[%(asctime)s][%(name)s][%(levelname)s] %(message)s"
    filters:
      console:
        (): transfer.infra.console.JobConsole
    handlers:
      console:
        filters: [console]
      file:
        formatter: detailed
    loggers:
      alembic:            # the MLflow store's schema migrations
        level: WARNING
  hydra_logging:
    formatters:
      simple:
        format: "[%(asctime)s] %(message)s"
        datefmt: "%H:%M:%S"
    filters:
      sweep:
        (): transfer.infra.console.SweepConsole
    handlers:
      console:
        filters: [sweep]
