"""Calibration objectives: how one simulated session is scored against the real logs (lower is better).

One module per objective, registered by name in :data:`OBJECTIVES`.  An objective is a settings dataclass (its
fields are ``calibrate.objective``; they are hashed into :func:`transfer.sim2real.calibration.cache.calibration_key` with
``dataclasses.asdict``, so whatever changes the score must be a field) with the shape of
:class:`CalibrationObjective`, which is all the search (:func:`transfer.sim2real.calibration.search.calibrate`,
:func:`transfer.sim2real.calibration.search.evaluate_on`) uses of it:

* ``from_node(node)`` -- the settings from a config node (a clear error naming the key for a bad one);
* ``prepare(logs, node, fixed=None)`` -- once, in the parent process: a :class:`Target` with what the objective
  needs of the real logs (``read_logs`` dicts) for simulations of the resolved ``sim`` node, and how long each
  simulation runs; ``fixed``: the ``settings`` of an earlier calibration, to score on exactly its terms;
* ``score(table, target)`` -- in a worker: the simulated log table against every real log of ``target``, one
  dict per log with the weighted ``total`` and the named terms (the search averages each over the logs).

Objectives:

* :mod:`.statistics` (``statistics``) -- distribution, correlation and encoder-rate statistics of the light-bump
  spin, invariant to the unknown start phase;
* :mod:`.prediction` (``prediction``) -- the zero-shot NRMSE on each real log of an adviser trained on the
  simulated session (the experiment's questions, features and advisers' learner).

The scene of each log is not the objective's business: the search simulates each candidate at the scenes it
profiles (:mod:`transfer.sim2real.calibration.scene`) and asks the objective to score each simulation against every log.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Protocol

__all__ = ["Target", "CalibrationObjective", "OBJECTIVES", "DEFAULT", "get", "from_node"]


@dataclass
class Target:
    """What an objective made of the real logs (``prepare``); sent to every worker, so plain picklable values."""

    duration_s: float  # how long each candidate is simulated
    settings: dict  # what the score depends on besides the objective's fields (CalibrationResult.settings)
    per_log: list  # the objective's numbers for each real log, in the order of the logs
    context: dict = field(default_factory=dict)  # anything else the score needs (statistics: the robot geometry)


class CalibrationObjective(Protocol):
    """The common shape of the objectives (see the module docstring)."""

    name: ClassVar[str]

    @classmethod
    def from_node(cls, node: dict | None) -> "CalibrationObjective": ...

    def prepare(self, logs: list[dict], node: dict, fixed: dict | None = None) -> Target: ...

    def score(self, table, target: Target) -> list[dict]: ...


from transfer.sim2real.calibration.objectives.prediction import Prediction as _Prediction  # noqa: E402  (they import Target from here)
from transfer.sim2real.calibration.objectives.statistics import Objective as _Statistics  # noqa: E402

OBJECTIVES: dict[str, type] = {_Statistics.name: _Statistics, _Prediction.name: _Prediction}
DEFAULT = _Statistics.name


def get(name: str) -> type:
    """The objective class registered as ``name``."""
    if name not in OBJECTIVES:
        raise ValueError(f"calibrate.objective.name: unknown objective {name!r} (known: {sorted(OBJECTIVES)})")
    return OBJECTIVES[name]


def from_node(node: dict | None):
    """The objective a ``calibrate.objective`` node describes: ``name`` (default ``statistics``) picks it from
    :data:`OBJECTIVES`, the other keys are its settings."""
    node = dict(node or {})
    return get(str(node.pop("name", DEFAULT))).from_node(node)
