"""The resolved inputs of a transfer run, as plain typed values: built once from a composed config by
``transfer.config.transfer_inputs`` / ``adviser_plan`` (offline and live alike), then passed down as they are."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import List, Optional

from ..arms import Arm
from ..topology import FeaturesDef, LearnerDef
from .bank import BankPlan
from .calibration import CalibrationPlan
from .questions import Question

__all__ = ["TransferInputs", "AdviserPlan", "Variation"]


@dataclass
class Variation:
    """One simulator setting that the seed varies between the advisers' sessions: a dotted path into the sim config
    (e.g. ``arena.robot_start.yaw_deg``, ``arena.walls.0.distance``), drawn uniformly from [low, high]."""

    path: str = ""
    low: float = 0.0
    high: float = 0.0


@dataclass
class TransferInputs:
    """What the real GVFs of one arm learn, and from what: the arm (resolved once), the questions, the real GVFs' own
    features (also the advisers' features), their learner and the feature defaults, and the tile count of each
    adviser output used as a feature."""

    setting: str
    arm: Arm
    questions: List[Question]
    features: FeaturesDef
    learner: LearnerDef
    feature_defaults: dict = field(default_factory=dict)
    adviser_tiles: int = 8


@dataclass
class AdviserPlan:
    """Where the arm's ``n`` advisers come from: the ``uris`` of existing ones, else trained in the simulator ``sim``
    (a resolved sim config with the arm's domain; ``None`` when no simulator is configured) on ``sessions`` sessions of
    ``duration_s`` each, varied by ``variation`` and ``seed``, with the advisers' own ``learner``; cached under
    ``cache_dir``, registered in the MLflow model registry as ``register_name`` (None: not registered)."""

    n: int
    uris: List[str] = field(default_factory=list)
    sim: Optional[dict] = None
    sim_domain: str = ""
    sessions: int = 1
    duration_s: float = 1200.0
    variation: List[Variation] = field(default_factory=list)
    seed: int = 0
    learner: LearnerDef = field(default_factory=LearnerDef)
    register_name: Optional[str] = None
    cache_dir: Path = Path("runs/cache")
    calibration: CalibrationPlan = field(default_factory=CalibrationPlan)
    progress: bool = False
    bank: Optional[BankPlan] = None  # the bank arms: one adviser per hypothesis
    source: str = "sim"  # sim | logs | sim+logs: what the advisers learn from
    logs: List[Path] = field(default_factory=list)  # the recorded logs of source logs / sim+logs
    logs_loo: bool = True  # leave out a log whose content is the scored log's
    real: Optional[dict] = None  # the `real` config node: how to read the logs
