"""Structured configs: the schema of the Hydra config tree in ``conf/``.

Registered with Hydra's ConfigStore as ``base_config``; ``conf/config.yaml`` lists it first in its defaults, so the
composed config is typed and closed: an unknown key or a value of the wrong type fails at start-up, naming the key.

:func:`transfer_inputs` and :func:`adviser_plan` resolve a composed config into the typed inputs of the transfer
pipeline (``transfer.sim2real``), once, for the offline experiment and the live loop alike: below them nothing reads
the config.
"""
from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, ListConfig, OmegaConf
from omegaconf.errors import ConfigKeyError, ValidationError

from gvf.topology import FeaturesDef, LayerDef, LearnerDef
from irobot.paths import shipped_log
from transfer.control.reflex import ReflexDef as ReflexConfig
from transfer.sim2real.inputs import RolloutPlan as RolloutsConfig
from transfer.sim2real.inputs import Variation as VariationConfig
from transfer.sim2real.questions import Question as QuestionConfig

__all__ = ["Config", "PathsConfig", "ExperimentConfig", "QuestionConfig", "AdviserConfig", "TransferConfig", "FeatureDefaults", "TopologyConfig", "TrackingConfig", "EvaluationConfig",
           "PulsesConfig", "PlotConfig", "ReflexConfig", "ControlConfig", "register", "check_schema",
           "ConfigError", "unknown_key_message", "key_message", "schema_node"]


@dataclass
class ExperimentConfig:
    name: str = "pulses_boosting"
    family: str = "pulses"  # which module of transfer.experiments runs it
    description: str = ""
    headline: List[str] = field(default_factory=list)  # GVFs whose NRMSE the end of a run prints


@dataclass
class FeatureDefaults:
    tilings: int = 4
    tiles: int = 8
    pair_tiles: Optional[int] = None
    history: int = 0


@dataclass
class TopologyConfig:
    name: str = ""
    layers: List[LayerDef] = field(default_factory=list)


@dataclass
class PathsConfig:
    """Where generated output goes; everything under ``root`` (git ignores ``runs/``)."""

    root: str = "runs"
    cache: str = "${paths.root}/cache"  # simulated sessions and trained advisers, shared by parallel jobs
    reports: str = "${paths.root}/reports"  # python -m transfer.report output, one folder per sweep
    artifacts: str = "${paths.root}/mlartifacts"  # MLflow artifacts of the embedded store
    data: str = "${paths.root}/data"  # downloaded real logs (python -m transfer.logs fetch)


@dataclass
class TrackingConfig:
    enabled: bool = True
    uri: str = "sqlite:///${paths.root}/mlflow.db"  # relative sqlite paths are taken from the working directory
    artifact_root: Optional[str] = "${paths.artifacts}"  # where new experiments keep artifacts (null: the server decides)
    experiment_name: Optional[str] = None  # default: the experiment's name
    run_name: Optional[str] = None  # default: <experiment>-seed<seed>
    retries: int = 5  # on "database is locked"


@dataclass
class EvaluationConfig:
    window: int = 200  # steps per point of a learning curve
    checkpoints: List[int] = field(default_factory=lambda: [1000, 5000, 10000])
    eps_tail: float = 0.01  # mask steps whose truncated return misses more than this share of its weight


@dataclass
class PlotConfig:
    enabled: bool = True
    gvfs: List[str] = field(default_factory=list)  # GVFs drawn like the paper's Fig. 5 (default: all)
    last_steps: int = 150  # the window of the signal plot, at the end of the run


@dataclass
class PulsesConfig:
    steps: int = 20000
    width: int = 10  # deterministic pulses: on for `width` steps every `period` steps
    period: int = 30
    offsets: List[int] = field(default_factory=lambda: [0, 3, 6])  # S1, S2, S3
    stochastic: bool = False  # random pulse lengths and gaps, then the same train shifted by `offsets`
    width_range: List[int] = field(default_factory=lambda: [6, 14])
    gap_range: List[int] = field(default_factory=lambda: [10, 30])


@dataclass
class CombineConfig:
    """One online combination (gvf.mixture.Hedge): its learning rate on range-normalised losses (a number > 0,
    or `adaptive`: AdaHedge, no rate to choose), which GVFs share a weight per member (all | group | gvf), forgetting
    (half-life in steps; null: none), the targets' horizon (timescale: each GVF's 1/(1-gamma) steps, return: the
    complete return, or a number of steps) and, off-policy, their control variate (null | member | combination)."""

    eta: Any = 1.0  # a number > 0 | adaptive
    pool: str = "all"
    half_life: Optional[float] = None
    horizon: Optional[str] = None  # timescale (null) | return | a number of steps
    # off-policy targets with control variates (gvf.mixture: "Coverage, and control variates"): null (none) | member
    # (each member's own prediction is V) | combination (the combination's)
    control_variate: Optional[str] = None


@dataclass
class GrowConfig:
    """adviser.bank.grow: a bank that grows while the log plays (transfer/sim2real/growth.py).  When the bank's
    combination explains less than `explained` of the energy of its own completed targets (against predicting 0)
    over the last `window_s` seconds (not before `min_s`), the scene is fitted to the stream so far (at least `fit_min_s` of it; the statistics
    objective, the robot fixed) among the candidates -- the product of `scenes`, `arenas` and `behaviours`, plus
    `also` (the bank's syntax) --, an adviser is trained in the best one not already in the bank (`session_s`
    simulated seconds) and joins the bank's combination when it would be ready on the robot: after the fit's and the
    training's measured wall time (`latency_s: null`) or a given latency; at most `max_new` of them."""

    enabled: bool = False
    window_s: float = 4.0
    min_s: float = 6.0
    explained: float = 0.0
    fit_min_s: float = 10.0
    scenes: Dict[str, List[float]] = field(default_factory=dict)
    arenas: List[str] = field(default_factory=list)
    behaviours: List[str] = field(default_factory=list)
    also: List[Dict[str, Any]] = field(default_factory=list)
    session_s: float = 60.0
    max_new: int = 1
    latency_s: Optional[float] = None


@dataclass
class BankConfig:
    """adviser=bank | safe: one adviser per scene hypothesis, the product of `scenes` (dotted sim settings -> values;
    `*` for every item of a list, e.g. arena.walls.*.distance) and `arenas` (conf/sim/arena names; empty: the
    experiment's arena) plus the hypotheses listed in `also`, weighted online by `combine`; safe also learns from
    scratch beside it and combines the two by `safe`, with prior weight `scratch_prior` on learning from scratch."""

    scenes: Dict[str, List[float]] = field(default_factory=dict)
    arenas: List[str] = field(default_factory=list)
    # more hypotheses, one by one: {arena: NAME, behaviour: NAME, dotted.setting: value} (any of them)
    also: List[Dict[str, Any]] = field(default_factory=list)
    # the bank: one weight per adviser for all GVFs (the scene is one for all sensors), targets at each GVF's timescale
    combine: CombineConfig = field(default_factory=lambda: CombineConfig(eta=10.0, pool="all"))
    # safe: a weight per GVF, on complete returns, at AdaHedge's adaptive rate (gvf/mixture.py: its regret to
    # learning from scratch is bounded by the mixability gap); measured on the five real logs and eight surrogate logs
    # of other scenes (README, "A bank of advisers and a safe arm"), against sign-flipped and wrong-scene advisers
    # (tests/test_bank.py)
    safe: CombineConfig = field(default_factory=lambda: CombineConfig(eta="adaptive", pool="gvf", horizon="return"))
    scratch_prior: float = 0.99
    grow: GrowConfig = field(default_factory=GrowConfig)


@dataclass
class AdviserConfig:
    arm: str = "none"  # frozen | none | warm_start | ensemble
    uri: Optional[str] = None  # an existing adviser (folder, runs:/RUN/adviser, models:/NAME/VERSION); else trained
    ensemble_size: int = 3  # advisers from differently randomised simulations (arm=ensemble)
    tiles: int = 8  # tile coding of each adviser output as a feature of the real GVFs
    register: bool = True  # register trained advisers in the MLflow model registry
    # the advisers' own learner (in simulation); the real GVFs' `learner` can be swept without retraining them
    learner: LearnerDef = field(default_factory=LearnerDef)
    bank: BankConfig = field(default_factory=BankConfig)  # adviser=bank | safe
    # what the advisers learn from: sim (simulated sessions), logs (the recorded robot logs `logs`, read like the
    # scored log: other sessions, another robot) or sim+logs (both); with logs_loo a log whose content is the scored
    # log's is left out (leave-one-log-out; transfer.calibration.nested=true adds the nested selection runs)
    source: str = "sim"
    logs: List[str] = field(default_factory=list)
    logs_loo: bool = True
    # how the advisers learn in simulation: td (their learner on the sessions' packets) | rollouts (least squares on
    # the true returns of forward rollouts from sampled states: an off-policy question without importance sampling)
    fit: str = "td"
    rollouts: RolloutsConfig = field(default_factory=RolloutsConfig)


@dataclass
class CalibrationConfig:
    """Advisers from a simulator calibrated to real logs (``transfer.sim2real.calibration``), without test leakage."""

    mode: str = "none"  # none | loo (calibrated on the other logs of `logs`, never the scored one) | all (optimistic)
    # what the calibration minimises (transfer.sim2real.calibration.objectives): statistics (signal statistics) | prediction (the
    # zero-shot NRMSE on the calibration logs of an adviser for this experiment's questions)
    objective: str = "statistics"
    # objective=prediction: the simulated seconds its adviser learns from (null: transfer.sim_duration_s); 90 ranks
    # robot candidates as 180 does with Spearman 0.79 at half the cost (docs/calibration.md: what the study measured)
    session_s: Optional[float] = None
    logs: List[str] = field(default_factory=list)  # the pool of real logs (the experiment's `real` mapping reads them)
    budget: int = 60  # robot candidates per calibration (each simulates its scene profile: ~9-13 simulations)
    seed: int = 0  # CMA-ES seed; a calibration is cached by its logs' content, ranges, budget and seed
    n_jobs: int = 1  # parallel simulations inside one job (a sweep already runs jobs in parallel)
    max_s: Optional[float] = None  # calibrate on the first seconds of each log only
    # with mode=loo: also run, for every other log A of `logs`, a selection run calibrated without A and the scored
    # log (tag selection_for=A), so that the report can choose A's step size without A ever being read
    nested: bool = False
    # the search (as `python -m transfer.calibrate`'s calibrate.*; docs/calibration.md): the CMA-ES population (null:
    # 4 + 3 ln d), its initial step size in the unit box, a convergence test ({tol: T, patience: P}; null: the budget
    # decides; with it the budget is the most it may spend) and where the candidates run (the engine: null is local
    # with n_jobs workers; calibrate/engine@transfer.calibration.engine=submitit for submitit, SLURM on a cluster)
    popsize: Optional[int] = None
    sigma0: float = 0.25
    converge: Optional[Any] = None
    engine: Optional[Any] = None
    # take a calibration committed in conf/calibrations/ (calib-<key>.json: the same logs' content, ranges, objective
    # and search, made by the same calibration code) instead of searching again; false: always search
    shipped: bool = True


@dataclass
class TransferConfig:
    setting: str = "create_transfer"
    questions: List[QuestionConfig] = field(default_factory=list)
    features: FeaturesDef = field(default_factory=FeaturesDef)  # the real GVFs' own features (in sim and real logs)
    sim_duration_s: float = 1200.0  # per simulated session
    sim_sessions: int = 1  # sessions per adviser
    checkpoints_s: List[float] = field(default_factory=lambda: [15.0, 60.0, 120.0, 300.0])
    sweep: Optional[str] = None  # tag grouping the runs of one sweep (default: the Hydra sweep folder's name)
    real_max_s: Optional[float] = None  # learn from the first seconds of the real log only
    arms: List[str] = field(default_factory=lambda: ["none", "frozen"])  # the arms experiment=smoke runs in-process
    # what the scored log is: "real" (a robot log; the report scores it), "sim" (a simulated session, used only to
    # choose hyperparameters before any real data exists: the report's "chosen in simulation" rule) or "validation"
    # (a log, typically simulated, of a scene the bank's hypotheses do not cover, used only to choose safety settings
    # such as adviser.bank.scratch_prior by their worst case there; never scored: transfer/report/stats.py)
    log_role: str = "real"
    jumpstart_s: float = 5.0  # the transfer metric "jumpstart": NRMSE over the first seconds of the log
    # per-seed variation of the simulated sessions the advisers learn from, each setting uniform in [low, high];
    # `transfer.session_variation=[]`: none
    session_variation: List[VariationConfig] = field(default_factory=list)
    calibration: CalibrationConfig = field(default_factory=CalibrationConfig)


@dataclass
class ControlConfig:
    """Prediction-driven control (``experiment=reflex_control``, ``transfer.control``): the virtual robot the reflex
    meets, how long, whether each firing is checked against the counterfactual, which hazards stop a live session."""

    domain: Any = None  # the robot's domain (a conf/sim/domain profile; the advisers learn in sim.domain)
    duration_s: float = 600.0  # simulated seconds of an episode
    counterfactual: bool = True  # at each firing: save the simulation, drive forward for the horizon, restore
    # hazards that stop a live session (transfer.live): null = every one of transfer.live.reader.HAZARDS (bumps, wheel
    # drops, cliffs), as without a reflex; reflex_control leaves bumps to the behaviour and the reflex
    live_stop_on: Optional[List[str]] = None


@dataclass
class Config:
    experiment: ExperimentConfig = field(default_factory=ExperimentConfig)
    learner: LearnerDef = field(default_factory=LearnerDef)
    features: FeatureDefaults = field(default_factory=FeatureDefaults)
    topology: TopologyConfig = field(default_factory=TopologyConfig)
    paths: PathsConfig = field(default_factory=PathsConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)
    plot: PlotConfig = field(default_factory=PlotConfig)
    pulses: PulsesConfig = field(default_factory=PulsesConfig)
    transfer: TransferConfig = field(default_factory=TransferConfig)
    adviser: AdviserConfig = field(default_factory=AdviserConfig)
    reflex: ReflexConfig = field(default_factory=ReflexConfig)  # conf/reflex: none | bump
    control: ControlConfig = field(default_factory=ControlConfig)
    sim: Any = None  # the simulator's config (conf/sim/*), for experiments that simulate
    ensemble_domain: Any = None  # the randomised domain of the ensemble's simulations
    real: Any = None  # the real log: a conf/real/* mapping or format, plus `path`
    seed: int = 0
    progress: bool = True
    resume: bool = True  # skip a job whose resolved config already has a FINISHED run in the tracking store


class ConfigError(ValueError):
    """A config that the schema or its input files refuse; the message names the key and what was expected (the app
    prints it without a traceback)."""


def schema_node(path: list[str]):
    """The schema node at ``path`` (dotted key parts) and how far it got: ``(node, depth, free)``; ``free``: the path
    went into a node the schema leaves open (``sim``, ``real``, ``ensemble_domain``, a list), where it cannot say."""

    node = OmegaConf.structured(Config)
    for i, part in enumerate(path):
        if isinstance(node, ListConfig):
            etype = node._metadata.element_type
            if not part.isdigit() or not (isinstance(etype, type) and hasattr(etype, "__dataclass_fields__")):
                return node, i, True
            node = OmegaConf.structured(etype)
            continue
        if not isinstance(node, DictConfig) or node._is_none() or OmegaConf.get_type(node) is dict:
            return node, i, True
        if part not in node:
            return node, i, False
        child = node._get_node(part)
        node = child if isinstance(child, (DictConfig, ListConfig)) else None
        if node is None:
            return None, i + 1, i + 1 < len(path)  # a leaf: nothing below it
    return node, len(path), False


def key_message(key: str, depth: int, keys, added: bool = False) -> str:
    """The one message for an unknown key ``key`` whose first ``depth`` dotted parts exist and whose next part is not
    among ``keys`` (that node's keys): the closest valid key and the valid keys of the node."""

    parts = key.split(".")
    parent = ".".join(parts[:depth])
    keys = sorted(str(k) for k in keys)
    near = difflib.get_close_matches(parts[min(depth, len(parts) - 1)], keys, n=1, cutoff=0.5)
    where = f"'{parent}'" if parent else "the top level"
    msg = f"config: unknown key '{key}'" + (f": did you mean '{'.'.join(parts[:depth] + near)}'?" if near else ".")
    msg += f" Valid keys of {where}: {', '.join(keys)}"
    if added:
        msg += f" ('+' cannot add keys there: the config is checked against its schema, transfer/config/schema.py)"
    return msg


def unknown_key_message(key: str, added: bool = False) -> str | None:
    """:func:`key_message` for ``key`` if the schema refuses it; None when the key is valid or lies in a part the
    schema leaves open (``sim``, ``real``, ``ensemble_domain``, lists: only the composed config can tell there).
    ``added``: the key came with ``+``, which cannot add keys to the closed schema."""
    parts = key.split(".")
    node, depth, free = schema_node(parts)
    if free or depth == len(parts):
        return None
    return key_message(key, depth, node.keys(), added)


def check_schema(cfg) -> None:
    """Refuse keys the schema does not know, also those appended with Hydra's ``+key=value`` (which bypasses the
    closed structured config): merge into a fresh ``Config``; a :class:`ConfigError` names the offending key, the
    closest valid one and the valid keys of its node."""

    try:
        OmegaConf.merge(OmegaConf.structured(Config), OmegaConf.to_container(cfg, resolve=False))
    except ConfigKeyError as e:
        key = getattr(e, "full_key", None) or "?"
        raise ConfigError(unknown_key_message(key) or f"config: unknown key '{key}': {getattr(e, 'msg', e)}") \
            from None
    except ValidationError as e:
        key = getattr(e, "full_key", None) or "?"
        raise ConfigError(f"config: wrong type at '{key}': {getattr(e, 'msg', e)}") from None


def register() -> None:
    """The schema as Hydra's ``base_config``, and the resolver ``${shipped_log:NAME}`` (the path of a robot log
    shipped with the project, in a checkout or an install: :func:`irobot.paths.shipped_log`)."""
    cs = ConfigStore.instance()
    cs.store(name="base_config", node=Config)
    OmegaConf.register_new_resolver("shipped_log", lambda name: str(shipped_log(name)), replace=True)


register()
