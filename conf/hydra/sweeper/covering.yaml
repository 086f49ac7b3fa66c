# Hydra's basic sweeper, checking a covering set of each batch (every swept value composed once) before launching
# it instead of every job: hydra_plugins/transfer_sweeper/covering.py says why.  hydra/sweeper=basic: every job.
_target_: hydra_plugins.transfer_sweeper.covering.CoveringSweeper
max_batch_size: null
params: null
