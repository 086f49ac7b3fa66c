"""A composed config resolved into the transfer pipeline's typed inputs, once, for the offline experiment and the
live loop alike (:func:`transfer_inputs`, :func:`adviser_plan`): below this nothing reads the config."""
from __future__ import annotations

from pathlib import Path

from omegaconf import OmegaConf

from gvf.mixture import CONTROL_VARIATES
from irobot.paths import conf_dir
from transfer.sim2real import AdviserPlan, CalibrationPlan, TransferInputs
from transfer.sim2real.arms import get_arm
from transfer.sim2real.bank import BankPlan, Combine, GrowPlan, hypotheses, named_groups
from transfer.sim2real.calibration import objectives
from transfer.sim2real.calibration.engine import Engine
from transfer.sim2real.calibration.params import parse_params
from transfer.sim2real.calibration.scene import SceneSearch
from transfer.sim2real.calibration.search import Converge
from transfer.sim2real.inputs import FITS
from transfer.sim2real.questions import Question
from transfer.sim2real.rollouts import check_rollout_questions
from transfer.sim2real.sessions import check_variation

__all__ = ["transfer_inputs", "adviser_plan", "bank_named_nodes", "calibration_defaults", "objective_node"]


def transfer_inputs(cfg):
    """The :class:`transfer.sim2real.TransferInputs` of a composed config: the arm (resolved once), the questions, the
    real GVFs' features and learner (plain dataclasses, not config nodes)."""

    if not cfg.transfer.questions:
        raise ValueError("transfer.questions: no questions")
    return TransferInputs(setting=str(cfg.transfer.setting), arm=get_arm(cfg.adviser.arm),
                          questions=list(OmegaConf.to_object(cfg.transfer.questions)),
                          features=OmegaConf.to_object(cfg.transfer.features), learner=OmegaConf.to_object(cfg.learner),
                          feature_defaults=OmegaConf.to_container(cfg.features), adviser_tiles=int(cfg.adviser.tiles))


def bank_named_nodes(hyps) -> dict:
    """The sim config nodes the bank's hypotheses name (``conf/sim/<group>/<name>.yaml``, resolved), keyed
    ``"<group>/<name>"``: the bank receives them as values (:func:`transfer.sim2real.bank.apply_hypothesis`)."""
    out = {}
    for group, name in named_groups(hyps):
        f = conf_dir() / "sim" / group / f"{name}.yaml"
        if not f.is_file():
            raise ValueError(f"adviser.bank: no {group} '{name}' ({f} not found)")
        out[f"{group}/{name}"] = OmegaConf.to_container(OmegaConf.load(f), resolve=True)
    return out


def calibration_defaults(setting: str = "lightbump") -> dict:
    """What ``conf/calibrate/<setting>.yaml`` says the calibration fits and how it searches each log's scene:
    ``{"params": [Param, ...], "scene_search": SceneSearch}`` (the ``transfer.calibration`` pipeline uses these;
    ``python -m transfer.calibrate`` composes the same file with Hydra)."""

    f = conf_dir() / "calibrate" / f"{setting}.yaml"
    if not f.is_file():
        raise ValueError(f"calibrate: no setting '{setting}' ({f} not found)")
    node = OmegaConf.to_container(OmegaConf.load(f), resolve=True)
    if "params" not in node:
        raise ValueError(f"{f}: no `params` (the parameter ranges the calibration fits)")
    return {"params": parse_params(node["params"]), "scene_search": SceneSearch.from_node(node.get("scene_search"))}


def objective_node(name: str = objectives.DEFAULT, **settings) -> dict:
    """A complete ``calibrate.objective`` node: ``conf/calibrate/objective/<name>.yaml`` with ``settings`` on top (a
    setting given as None keeps the file's)."""

    objectives.get(name)  # a clear error for an unknown name
    f = conf_dir() / "calibrate" / "objective" / f"{name}.yaml"
    node = (OmegaConf.to_container(OmegaConf.load(f), resolve=True) or {}) if f.is_file() else {}
    node.update({k: v for k, v in settings.items() if v is not None})
    node["name"] = name
    return node


def _grow_plan(G) -> GrowPlan:
    """adviser.bank.grow resolved and checked (each key named in its error): the candidates are the product of its
    scenes, arenas and behaviours, then its `also`."""
    if not G.enabled:
        return GrowPlan()
    for key, ok, want in (("window_s", G.window_s > 0, "> 0 s"), ("min_s", G.min_s >= 0, ">= 0 s"),
                          ("fit_min_s", G.fit_min_s > 0, "> 0 s"), ("session_s", G.session_s > 0, "> 0 s"),
                          ("max_new", isinstance(G.max_new, int) and G.max_new >= 1, "an integer >= 1"),
                          ("explained", G.explained <= 1, "<= 1 (a fraction of variance explained)"),
                          ("latency_s", G.latency_s is None or G.latency_s >= 0, "null (measured) or >= 0 s")):
        if not ok:
            raise ValueError(f"adviser.bank.grow.{key}: expected {want}, got {getattr(G, key)!r}")
    base = hypotheses(G.scenes, G.arenas)
    cands = [{**h, "behaviour": str(b)} for b in G.behaviours for h in base] if G.behaviours else \
        (base if (G.scenes or G.arenas) else [])
    cands += hypotheses({}, (), G.also)[1:] if G.also else []  # hypotheses({}) starts with the empty one
    if not cands:
        raise ValueError("adviser.bank.grow: no candidate scenes (give scenes, arenas, behaviours or also)")
    return GrowPlan(enabled=True, window_s=float(G.window_s), min_s=float(G.min_s), explained=float(G.explained),
                    fit_min_s=float(G.fit_min_s), candidates=cands, session_s=float(G.session_s),
                    max_new=int(G.max_new), latency_s=None if G.latency_s is None else float(G.latency_s))


def _node(x):
    """A config node as a plain dict (None stays None)."""
    return None if x is None else OmegaConf.to_container(x, resolve=True) if OmegaConf.is_config(x) else x


def adviser_plan(cfg, arm=None):
    """The :class:`transfer.sim2real.AdviserPlan` of a composed config: how many advisers the arm needs, from where
    (``adviser.uri``, else trained in the arm's simulator domain: ``sim.domain``, or ``ensemble_domain`` for the
    ensemble), the sessions, their variation, the advisers' learner, the calibration."""

    arm = arm or get_arm(cfg.adviser.arm)
    T, A = cfg.transfer, cfg.adviser
    bank = None
    if arm.bank:

        B = OmegaConf.to_object(A.bank)
        for name in ("combine", "safe"):
            eta = getattr(B, name).eta
            if eta != "adaptive" and not (isinstance(eta, (int, float)) and not isinstance(eta, bool) and eta > 0):
                raise ValueError(f"adviser.bank.{name}.eta: expected a number > 0 or 'adaptive', got {eta!r}")
            cv = getattr(B, name).control_variate
            if cv not in CONTROL_VARIATES:
                raise ValueError(f"adviser.bank.{name}.control_variate: expected null, member or combination, got "
                                 f"{cv!r}")
        hyps = hypotheses(B.scenes, B.arenas, B.also)
        grow = _grow_plan(B.grow)
        bank = BankPlan(hypotheses=hyps, named=bank_named_nodes(hyps + grow.candidates),
                        combine=Combine(**vars(B.combine)), safe=Combine(**vars(B.safe)),
                        scratch_prior=float(B.scratch_prior), grow=grow)
    n = int(A.ensemble_size) if arm.n_advisers == "ensemble_size" else len(bank.hypotheses) \
        if arm.n_advisers == "bank" else int(arm.n_advisers)
    sim, domain_name = None, ""
    if arm.sim_domain is not None and cfg.sim is not None:
        if arm.sim_domain == "ensemble" and cfg.ensemble_domain is None:
            raise ValueError(f"adviser={arm.name} needs `ensemble_domain` (a conf/sim/domain profile with randomize "
                             "ranges)")
        domain = cfg.ensemble_domain if arm.sim_domain == "ensemble" else cfg.sim.domain
        sim = OmegaConf.to_container(cfg.sim, resolve=True)
        sim["domain"] = OmegaConf.to_container(domain, resolve=True)
        domain_name = str(sim["domain"].get("name", ""))
    variation = list(OmegaConf.to_object(T.session_variation))
    if sim is not None:
        check_variation(sim, variation)  # a domain's scene and the session variation must not name one setting
    C = T.calibration
    mapping = OmegaConf.to_container(cfg.real, resolve=True) if cfg.get("real") is not None else None
    calibration = CalibrationPlan(mode=str(C.mode), logs=[Path(p) for p in C.logs], budget=int(C.budget),
                                  seed=int(C.seed), n_jobs=int(C.n_jobs), max_s=C.max_s,
                                  mapping=mapping if mapping and "options" in mapping else None,
                                  cache_dir=Path(cfg.paths.cache) / "calibrations", nested=bool(C.nested),
                                  popsize=None if C.popsize is None else int(C.popsize), sigma0=float(C.sigma0),
                                  converge=_node(C.converge), engine=_node(C.engine),
                                  shipped_dir=conf_dir() / "calibrations" if C.shipped else None,
                                  objective=str(C.objective),
                                  # what the prediction objective's adviser learns: this experiment's questions,
                                  # features and the advisers' learner, scored with the evaluation's mask
                                  prediction={"questions": OmegaConf.to_container(T.questions, resolve=True),
                                              "features": OmegaConf.to_container(T.features, resolve=True),
                                              "learner": OmegaConf.to_container(A.learner, resolve=True),
                                              "feature_defaults": OmegaConf.to_container(cfg.features, resolve=True),
                                              "eps_tail": float(cfg.evaluation.eps_tail),
                                              "session_s": float(T.sim_duration_s if C.session_s is None
                                                                 else C.session_s)})
    if n and not A.uri:
        calibration.check()
    if calibration.mode != "none":  # what the calibration fits and scores with (conf/calibrate/), resolved here
        # the search's settings are checked here, before any adviser is trained
        Converge.from_node(calibration.converge, "transfer.calibration.converge")
        Engine.from_node(calibration.engine, "transfer.calibration.engine")
        if calibration.popsize is not None and calibration.popsize < 2:
            raise ValueError(f"transfer.calibration.popsize: expected an integer >= 2 or null, got "
                             f"{calibration.popsize}")
        if C.session_s is not None and not float(C.session_s) > 0:
            raise ValueError(f"transfer.calibration.session_s: expected simulated seconds > 0 or null, got "
                             f"{C.session_s}")
        if not calibration.sigma0 > 0:
            raise ValueError(f"transfer.calibration.sigma0: expected a step size > 0, got {calibration.sigma0}")
        defaults = calibration_defaults()
        calibration.params, calibration.scene_search = defaults["params"], defaults["scene_search"]
        calibration.objective_node = objective_node(
            calibration.objective, **((calibration.prediction or {}) if calibration.objective == "prediction" else {}))
    if domain_name and calibration.mode != "none":
        domain_name = f"{domain_name}-{calibration.label()}"
    uris = [u.strip() for u in str(A.uri).split(",")] if A.uri else []
    source = str(A.source)
    if source not in ("sim", "logs", "sim+logs"):
        raise ValueError(f"adviser.source: '{source}' (expected sim, logs or sim+logs)")
    if n and "logs" in source:
        if not A.logs:
            raise ValueError(f"adviser.source={source}: no logs to train the advisers on (adviser.logs=[A.txt,B.txt])")
        if arm.bank or n > 1:
            raise ValueError(f"adviser.source={source}: adviser={arm.name} needs {n} advisers from simulated "
                             f"variations; an adviser from logs is one (use frozen, warm_start or prior)")
        tag = "logs-loo" if A.logs_loo else "logs"
        domain_name = tag if source == "logs" else f"{domain_name}+{tag}"
    if n and not A.uri and calibration.nested and calibration.mode != "loo" and not ("logs" in source and A.logs_loo):
        raise ValueError(f"transfer.calibration.nested=true needs a leave-one-out pipeline: transfer.calibration.mode="
                         f"loo, or adviser.source=logs|sim+logs with adviser.logs_loo=true (got mode '{calibration.mode}', "
                         f"source '{source}'): only those can let a log into another's step-size selection")
    fit = str(A.fit)
    if fit not in FITS:
        raise ValueError(f"adviser.fit: '{fit}' (expected one of {list(FITS)})")
    rollouts = OmegaConf.to_object(A.rollouts)
    if n and not A.uri and fit == "rollouts":
        rollouts.check()
        if source != "sim":
            raise ValueError(f"adviser.fit=rollouts: the advisers learn from simulated rollouts (adviser.source=sim), "
                             f"got adviser.source={source}")
        check_rollout_questions([q if isinstance(q, Question) else Question(**q)
                                 for q in OmegaConf.to_container(T.questions, resolve=True)])
        domain_name = f"{domain_name}-rollouts"
    return AdviserPlan(n=n, uris=uris, sim=sim, sim_domain=domain_name, sessions=int(T.sim_sessions),
                       duration_s=float(T.sim_duration_s), variation=variation,
                       seed=int(cfg.seed), learner=OmegaConf.to_object(A.learner),
                       register_name=f"{T.setting}_adviser" if A.register else None, cache_dir=Path(cfg.paths.cache),
                       calibration=calibration, progress=bool(cfg.progress), bank=bank, source=source,
                       logs=[Path(p) for p in A.logs], logs_loo=bool(A.logs_loo),
                       real=OmegaConf.to_container(cfg.real, resolve=True) if cfg.get("real") is not None else None,
                       fit=fit, rollouts=rollouts)
