"""Calibrate the simulator to real robot logs (real-to-sim): fit named domain and scene parameters by CMA-ES.

    python -m sim.calibrate experiment=lightbump_transfer real.path=A.txt,B.txt budget=200 seed=0 \\
        out=conf/sim/domain/calibrated.yaml

A Hydra app on ``conf/calibrate.yaml`` (``--help`` lists the settings).  The parameters and their ranges are
``calibrate.params`` (``conf/calibrate/lightbump.yaml``): dotted paths into the composed ``sim`` node, each with
``[low, high]`` or ``[low, high, log]`` (searched on a log scale).  ``domain.*`` paths are domain settings
(``domain.light_bump.d0``, ``domain.light_bump.sensor_gain.left``, ``domain.wheels.speed_gain_left``, ...);
``arena.*`` paths are scene settings (``arena.walls.0.distance``), which are not part of a domain: they are written
to the domain's ``scene:`` mapping (:attr:`sim.config.DomainConfig.scene`), which :func:`sim.arena.layout` applies
to whatever arena the domain is used with, so the output stays a single file usable as ``sim/domain=<name>``.

The package, by concern (every name below is also importable from ``sim.calibrate``):

* :mod:`.params` -- :class:`Param`, :func:`parse_params`, :func:`nominal_value`, :func:`apply_params`: the fitted
  settings, their ranges and the unit box.
* :mod:`.objectives` -- how a simulation is scored against the real logs, one module per objective with a common
  shape (a registry by name); :mod:`.objectives.statistics` is the ``statistics`` objective (:class:`Objective`,
  :func:`features`, :func:`discrepancy`, :func:`robot_geometry`, :func:`spin_period`), documented there.
* :mod:`.search` -- :func:`calibrate` (CMA-ES, the optimiser documented there), :class:`CalibrationResult`,
  :func:`simulate`, :func:`evaluate_on`.
* :mod:`.cache` -- no test leakage: :func:`calibrated` (on exactly the given logs, cached by their content),
  :func:`calibrated_loo`, :func:`calibration_key`, :data:`CAL_VERSION`, :func:`read_logs`, :func:`file_sha256`.
* :mod:`.domain_file` (:func:`write_domain`), :mod:`.plot` (:func:`overlay_plot`), :mod:`.tracking`
  (:func:`log_to_tracker`): the outputs.
* :mod:`.app` -- :func:`run_app`, :func:`rewrite_list_args`, :func:`main`; ``__main__`` runs :func:`main`.
"""
from __future__ import annotations

from .app import main, rewrite_list_args, run_app
from .cache import CAL_VERSION, calibrated, calibrated_loo, calibration_key, file_sha256, read_logs
from .domain_file import write_domain
from .objectives.statistics import LIGHT_BUMP_SIGNALS  # noqa: F401  (a public constant, not in __all__ before)
from .objectives.statistics import Objective, discrepancy, features, robot_geometry, spin_period
from .params import Param, apply_params, nominal_value, parse_params
from .plot import overlay_plot
from .search import CalibrationResult, calibrate, evaluate_on, simulate
from .tracking import log_to_tracker

__all__ = ["Param", "parse_params", "nominal_value", "apply_params", "Objective", "features", "discrepancy",
           "robot_geometry", "spin_period", "simulate", "CalibrationResult", "calibrate", "evaluate_on", "read_logs",
           "file_sha256", "calibrated", "calibrated_loo", "calibration_key", "write_domain", "overlay_plot",
           "log_to_tracker", "run_app", "rewrite_list_args", "main", "CAL_VERSION"]
