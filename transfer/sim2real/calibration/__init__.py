"""Calibrate the simulator to real robot logs (real-to-sim): fit the robot's parameters by CMA-ES, each log's scene
profiled out.

    python -m transfer.calibrate experiment=lightbump_transfer real.path=A.txt,B.txt budget=60 seed=0 \\
        out=conf/sim/domain/calibrated_robot.yaml [objective=prediction]

A Hydra app on ``conf/calibrate.yaml`` (``--help`` lists the settings).  The parameters and their ranges are
``calibrate.params`` (``conf/calibrate/lightbump.yaml``): dotted paths into the composed ``sim`` node, each with
``[low, high]`` or ``[low, high, log]`` (searched on a log scale).  ``domain.*`` paths are the *robot*
(``domain.light_bump.d0``, ``domain.light_bump.sensor_gain.left``, ``domain.wheels.speed_gain_left``, ...): one
simulator for all the calibration logs, fitted jointly by CMA-ES.  ``arena.*`` paths are the *scene*
(``arena.walls.0.distance``), which differs from log to log: a nuisance parameter of each log, profiled out for every
robot candidate (:mod:`.scene`).  The output is the robot domain (``sim/domain=<name>``; the fitted scene settings
are not in its ``scene:``, so the session variation composes with it) with the per-log scenes and their range in
``scene_fit:`` (:class:`sim.config.SceneFitConfig`; informational, the arena does not apply it).

The package, by concern (every name below is also importable from ``transfer.sim2real.calibration``):

* :mod:`.params` -- :class:`Param`, :func:`parse_params`, :func:`split_params`, :func:`nominal_value`,
  :func:`apply_params`: the fitted settings, their ranges and the unit box.
* :mod:`.scene` -- :class:`SceneSearch`, :func:`profile`: each log's scene for one robot candidate (a grid, then
  refinement, simulations shared by the logs).
* :mod:`.objectives` -- how a simulation is scored against the real logs, one module per objective with a common
  shape (a registry by name): :mod:`.objectives.statistics` (``statistics``: :class:`Objective`, :func:`features`,
  :func:`discrepancy`, :func:`robot_geometry`, :func:`spin_period`) and :mod:`.objectives.prediction`
  (``prediction``: :class:`Prediction`, the zero-shot NRMSE of an adviser trained in the simulation).
* :mod:`.search` -- :func:`calibrate` (CMA-ES over the robot, the optimiser documented there),
  :class:`CalibrationResult`, :func:`simulate`, :func:`evaluate_on`.
* :mod:`.engine` -- :class:`Engine` (``calibrate.engine``): where a generation's candidates are evaluated, joblib's
  local workers or submitit jobs (this machine's subprocesses, or a SLURM job array per generation).
* :mod:`.checkpoint` -- the search's state after each generation on disk (atomic), so a killed search resumes.
* :mod:`.cache` -- no test leakage: :func:`calibrated` (on exactly the given logs, cached by their content),
  :func:`calibrated_loo`, :func:`calibration_key`, :data:`CAL_VERSION`, :func:`read_logs`, :func:`file_sha256`, :func:`checkpoint_path`
  (``transfer.config`` resolves the ranges, scene search and objective from ``conf/calibrate/``).
* :mod:`.domain_file` (:func:`write_domain`), :mod:`.plot` (:func:`overlay_plot`), :mod:`.tracking`
  (:func:`log_to_tracker`): the outputs.
* :mod:`.app` -- :func:`run_app`, :func:`rewrite_list_args`, :func:`main`; ``__main__`` runs :func:`main`.
"""
from __future__ import annotations

from transfer.sim2real.calibration.cache import (
           CAL_VERSION,
           calibrated,
           calibrated_loo,
           calibration_key,
           checkpoint_path,
           file_sha256,
           read_logs,
)
from transfer.sim2real.calibration.domain_file import write_domain
from transfer.sim2real.calibration.engine import Engine
from transfer.sim2real.calibration.objectives.prediction import Prediction
from transfer.sim2real.calibration.objectives.statistics import (
           LIGHT_BUMP_SIGNALS,  # noqa: F401  (a public constant, not in __all__ before)
           Objective,
           discrepancy,
           features,
           robot_geometry,
           spin_period,
)
from transfer.sim2real.calibration.params import Param, apply_params, nominal_value, parse_params, split_params
from transfer.sim2real.calibration.plot import overlay_plot
from transfer.sim2real.calibration.scene import SceneSearch, profile
from transfer.sim2real.calibration.search import CalibrationResult, calibrate, evaluate_on, simulate
from transfer.sim2real.calibration.tracking import log_to_tracker

__all__ = ["Param", "parse_params", "split_params", "nominal_value", "apply_params", "SceneSearch", "profile",
           "Objective", "Prediction", "features", "discrepancy", "robot_geometry", "spin_period", "simulate",
           "CalibrationResult", "calibrate", "evaluate_on", "read_logs", "file_sha256", "calibrated", "calibrated_loo",
           "calibration_key", "checkpoint_path", "Engine", "write_domain", "overlay_plot", "log_to_tracker",
           "CAL_VERSION", "CalibrationPlan", "CalibrationRecord", "calibrate_sim", "calibration_variants", "MODES",
           "OBJECTIVES"]
