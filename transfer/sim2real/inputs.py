"""The resolved inputs of a transfer run, as plain typed values: built once from a composed config by
``transfer.config.transfer_inputs`` / ``adviser_plan`` (offline and live alike), then passed down as they are."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import List, Optional

from gvf.topology import FeaturesDef, LearnerDef
from transfer.sim2real.arms import Arm
from transfer.sim2real.bank import BankPlan
from transfer.sim2real.questions import Question

__all__ = ["TransferInputs", "AdviserPlan", "CalibrationPlan", "Variation", "MODES", "OBJECTIVES", "FITS",
           "RolloutPlan"]

MODES = ("none", "loo", "all")
OBJECTIVES = ("statistics", "prediction")  # transfer.sim2real.calibration.objectives


@dataclass
class CalibrationPlan:
    """``transfer.calibration`` resolved: the mode, the pool of real logs, the search's budget/seed/parallelism, the
    pool's CSV mapping (None for self-describing formats), the cache folder, whether to run nested selection runs, and
    the objective (with the ``prediction`` objective's inputs: ``questions``, ``features``, ``learner``,
    ``feature_defaults``, ``eps_tail`` as plain values), and, resolved from ``conf/calibrate/``, what it fits
    (``params``, ``scene_search``) and the complete ``objective_node``."""

    mode: str = "none"
    logs: List[Path] = field(default_factory=list)
    budget: int = 60
    seed: int = 0
    n_jobs: int = 1
    max_s: Optional[float] = None
    mapping: Optional[dict] = None
    cache_dir: Path = Path("runs/cache/calibrations")
    nested: bool = False
    popsize: Optional[int] = None  # CMA-ES population (None: 4 + 3 ln d)
    sigma0: float = 0.25  # CMA-ES initial step size in the unit box
    converge: Optional[dict] = None  # the convergence test {tol, patience}; None: the budget decides
    engine: Optional[dict] = None  # a calibrate.engine node (None: local, n_jobs workers)
    shipped_dir: Optional[Path] = None  # committed calibrations taken on a cache miss (conf/calibrations/; None: none)
    objective: str = "statistics"
    prediction: Optional[dict] = None
    # resolved from conf/calibrate/ by transfer.config.adviser_plan when mode != none: the parameter ranges
    # (transfer.sim2real.calibration.Param), the per-log scene search and the complete objective node
    params: Optional[list] = None
    scene_search: Optional[object] = None
    objective_node: Optional[dict] = None

    def label(self) -> str:
        """What the calibration adds to the simulator domain's name: ``calibrated-<mode>`` (``-prediction`` for that
        objective), so the report keeps the objectives apart."""
        return f"calibrated-{self.mode}" + ("-prediction" if self.objective == "prediction" else "")

    def check(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"transfer.calibration.mode: '{self.mode}' (expected none, loo or all)")
        if self.objective not in OBJECTIVES:
            raise ValueError(f"transfer.calibration.objective: '{self.objective}' (expected statistics or prediction)")
        if self.mode != "none" and self.objective == "prediction" and not (self.prediction or {}).get("questions"):
            raise ValueError("transfer.calibration.objective=prediction: no questions for the adviser it trains "
                             "(transfer.questions)")
        if self.mode != "none" and not self.logs:
            raise ValueError("transfer.calibration.logs: no logs to calibrate on (give the pool of real logs)")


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


#: how an adviser learns its questions in simulation: td (the advisers' learner on the sessions' packets) | rollouts
#: (least squares on the true returns of forward rollouts: transfer.sim2real.rollouts)
FITS = ("td", "rollouts")


@dataclass
class RolloutPlan:
    """``adviser.rollouts`` (``adviser.fit=rollouts``, :mod:`transfer.sim2real.rollouts`): a forward rollout's return
    every ``every`` packets of the advisers' sessions; the ridge of the least-squares fit chosen from ``ridge`` on the
    last ``validate`` fraction of them (in simulation).  Also the config schema's node."""

    every: int = 32
    ridge: List[float] = field(default_factory=lambda: [1.0, 10.0, 100.0, 1000.0])
    validate: float = 0.2

    def check(self) -> None:
        if not (isinstance(self.every, int) and self.every >= 1):
            raise ValueError(f"adviser.rollouts.every: expected packets >= 1, got {self.every!r}")
        if not self.ridge or not all(isinstance(x, (int, float)) and x > 0 for x in self.ridge):
            raise ValueError(f"adviser.rollouts.ridge: expected a list of numbers > 0, got {self.ridge!r}")
        if not 0.0 < self.validate < 1.0:
            raise ValueError(f"adviser.rollouts.validate: expected a fraction in (0, 1), got {self.validate!r}")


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
    fit: str = "td"  # FITS: td | rollouts
    rollouts: RolloutPlan = field(default_factory=RolloutPlan)
