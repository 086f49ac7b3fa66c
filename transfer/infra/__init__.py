"""Infrastructure shared by the pipeline and the apps: :mod:`~transfer.infra.tracking` (MLflow stores and runs),
:mod:`~transfer.infra.resume` (skip a job that already finished), :mod:`~transfer.infra.locks` (file locks for
parallel jobs), :mod:`~transfer.infra.console` (the quiet job and sweep console), :mod:`~transfer.infra.dashboard`
(the MLflow dashboard's views and links), :mod:`~transfer.infra.plots` (one way to save a figure).  It imports
:mod:`irobot` at most."""
