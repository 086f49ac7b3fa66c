"""The transfer pipeline and everything above it, on the GVF core (:mod:`gvf`), the simulator (:mod:`sim`) and the
robot (:mod:`irobot`).  Bottom up (the import-linter contract in ``pyproject.toml`` keeps the order):

* :mod:`transfer.infra` -- tracking (MLflow), resume, locks, console, dashboard, plots;
* :mod:`transfer.sim2real` -- the pipeline: questions, arms, advisers (sources, training, their MLflow store), the
  simulated sessions and their cache, the bank, the real-to-sim calibration (:mod:`transfer.sim2real.calibration`);
* :mod:`transfer.control` (reflexes, the closed loop) and :mod:`transfer.report` (a sweep -> the comparison);
* :mod:`transfer.config` -- the config schema, its rules, its resolution into the pipeline's typed inputs;
* :mod:`transfer.experiments` (one module per experiment family) and :mod:`transfer.live` (the serial-port session);
* the command lines: :mod:`transfer.app`, :mod:`transfer.calibrate`, :mod:`transfer.logs`.
"""
