# Primary config of `python -m transfer.live` (typed by transfer/live/config.py: the main config plus the live keys).
#   python -m transfer.live experiment=lightbump_transfer adviser=frozen port=/dev/ttyUSB0 [duration_s=60]
#       [behaviour=spin_constant] [out=runs/live/session.oi]
# The experiment, adviser, learner, tracking groups compose as for `python -m transfer.app`.
defaults:
  - live_base_config
  - learner: accumulating
  - features: default
  - topology: pulses_boosting
  - tracking: sqlite
  - adviser: none
  - experiment: lightbump_transfer
  - override hydra/help: live     # conf/hydra/help/live.yaml: what the session does, its keys, examples, exit codes
  - _self_

seed: 0
progress: false
out: ${paths.root}/live/${experiment.name}-${adviser.arm}-${now:%Y%m%d-%H%M%S}.oi

hydra:
  run:
    dir: ${paths.root}/live/hydra/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
  job_logging:
    formatters:
      simple:
        format: "[%(asctime)s] %(message)s"
        datefmt: "%H:%M:%S"
