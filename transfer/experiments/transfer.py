"""The sim-to-real transfer experiment (Sherstan & Pilarski, Sec. V.A and Fig. 6).

Stages, each its own MLflow run (tag ``stage``):

1. ``simulate``: the simulated sessions an adviser learns from, cached under ``runs/cache/`` (``transfer.simcache``);
2. ``adviser``: GVFs for the questions learn on the sim logs, on features of signals that exist in both sim and real
   logs; frozen, saved and registered (``transfer.advisers``); cached too, by a hash of what it was trained on;
3. ``real``: GVFs for the same questions learn online on the real log, in one of four arms that differ in one thing:
   ``none`` (own features: the from-scratch baseline), ``frozen`` (own features + the frozen adviser's outputs,
   computed online on the real stream and tile coded), ``warm_start`` (own features, weights initialised from the
   adviser), ``ensemble`` (own features + the outputs of several advisers from differently randomised simulations).

Learning speed is measured against the ideal prediction on the real log (NRMSE curves, area under them, steps to
within 10 % of final, NRMSE after 15 s, 1, 2, 5 minutes); ``python -m transfer.report`` pairs the arms.
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from ..advisers import Adviser, AdviserError, load_adviser, log_adviser
from ..simcache import locked, sim_key, simulate_cached
from ..topology import FeatureSignal, FeaturesDef, GroupDef, LayerDef, Topology, gvf_name
from ..tracking import flatten
from .common import git_commit, run_topology_experiment, sweep_name, tracker_for

log = logging.getLogger(__name__)

__all__ = ["run", "question_table", "train_adviser", "real_topology", "ARMS"]

ARMS = ("none", "frozen", "warm_start", "ensemble")


# --------------------------------------------------------------------------------------------------- signals
def question_column(q) -> str:
    return f"q/{q.name}"


def question_table(log_table, questions, features: FeaturesDef, source: str) -> tuple[dict, dict]:
    """The learning table (feature signals + one cumulant column per question) and the ranges of its columns."""
    from transfer.logs.schema import FIELDS

    cols = list(log_table.columns)
    need = [s.name for s in features.signals] + [q.target for q in questions]
    missing = sorted({n for n in need if n not in cols})
    if missing:
        raise KeyError(f"{source}: lacks the column(s) {missing} that the transfer questions/features use "
                       f"(has {cols})")
    table, ranges = {}, {}
    for s in features.signals:
        table[s.name] = log_table[s.name].to_numpy(dtype=np.float64)
        f = FIELDS.get(s.name)
        lo = s.low if s.low is not None else (f.low if f is not None and f.low is not None else None)
        hi = s.high if s.high is not None else (f.high if f is not None and f.high is not None else None)
        if lo is None or hi is None:
            raise KeyError(f"transfer.features: signal '{s.name}' has no range in the log schema; give low and high")
        ranges[s.name] = (float(lo), float(hi))
    for q in questions:
        x = log_table[q.target].to_numpy(dtype=np.float64)
        name = question_column(q)
        if q.threshold is not None:
            table[name] = (x > q.threshold).astype(np.float64)
            ranges[name] = (0.0, 1.0)
        else:
            table[name] = x / q.scale
            f = FIELDS.get(q.target)
            lo = f.low / q.scale if f is not None and f.low is not None else float(np.min(table[name]))
            hi = f.high / q.scale if f is not None and f.high is not None else float(np.max(table[name]))
            ranges[name] = (float(lo), float(hi))
    return table, ranges


def _groups(questions, prefix: str = ""):
    return [GroupDef(f"{prefix}{q.name}", question_column(q), list(q.timescales)) for q in questions]


def _features_of(adviser: Adviser) -> FeaturesDef:
    sp = adviser.spec
    return FeaturesDef(signals=[FeatureSignal(s["name"], s["low"], s["high"], s["tiles"], s.get("single", True))
                                for s in sp["signals"]], pairs=[list(p) for p in sp.get("pairs", [])],
                       tilings=sp["tilings"], history=sp.get("history", 0), pair_tiles=sp.get("pair_tiles"))


# --------------------------------------------------------------------------------------------------- stages
def simulate_sessions(cfg, tracker, member: int) -> list:
    """The simulated logs of adviser ``member`` (ensemble members use the randomised domain)."""
    T = cfg.transfer
    node = OmegaConf.to_container(cfg.sim, resolve=True)
    if cfg.adviser.arm == "ensemble":
        if cfg.ensemble_domain is None:
            raise ValueError("adviser=ensemble needs `ensemble_domain` (a conf/sim/domain profile with randomize ranges)")
        node["domain"] = OmegaConf.to_container(cfg.ensemble_domain, resolve=True)
    tables = []
    for k in range(T.sim_sessions):
        node = dict(node, seed=int(cfg.seed) * 1000 + member * 100 + k, duration_s=float(T.sim_duration_s), gui=False)
        key = sim_key(dict(node))
        with tracker.run(f"{T.setting}-simulate-{key}", _tags(cfg, "simulate", {"sim_key": key})):
            table, key, cached = simulate_cached(node, Path(T.cache_dir), progress=cfg.progress)
            tracker.set_tags({"cached": str(cached)})
            tracker.log_params(flatten({"sim": node}))
            tracker.log_metrics({"sim/packets": len(table), "sim/duration_s": float(table["t"].iloc[-1])})
        tables.append((table, key))
    return tables


def train_adviser(cfg, sim_tables, member: int, tracker) -> Adviser:
    """Learn the questions on the sim logs (one stream per session), freeze, save, log and register."""
    T = cfg.transfer
    learn = []
    ranges = None
    for i, (tab, _) in enumerate(sim_tables):
        table, ranges = question_table(tab, T.questions, T.features, f"simulated session {i}")
        learn.append(table)
    layer = LayerDef("adviser", T.features, _groups(T.questions, "adv_"))
    topo = Topology([layer], recorded=list(learn[0]), signal_ranges=ranges, learner=OmegaConf.to_object(cfg.learner),
                    feature_defaults=OmegaConf.to_container(cfg.features))
    akey = sim_key({"layer": topo.describe(), "learner": OmegaConf.to_container(cfg.learner),
                    "sims": [k for _, k in sim_tables], "member": member})
    folder = Path(T.cache_dir) / "advisers" / akey
    with locked(folder):  # parallel jobs needing the same adviser: one trains it, the others wait and load it
        if (folder / "adviser.json").exists():
            log.info("adviser %s from the cache (%s)", akey, folder)
            return Adviser.load(folder)
        return _train_and_log(cfg, topo, learn, folder, akey, member, tracker, sim_tables)


def _train_and_log(cfg, topo, learn, folder, akey, member, tracker, sim_tables) -> Adviser:
    T = cfg.transfer
    with tracker.run(f"{T.setting}-adviser-{akey}", _tags(cfg, "adviser", {"adviser_key": akey})):
        hordes = topo.build_hordes()
        for table in learn:
            for h in hordes:
                h.reset_traces()
            res = topo.run(table, progress=cfg.progress, hordes=hordes)
        adv = Adviser.from_horde(hordes[0], topo.specs[0], [g.target for g in topo.gvfs],
                                 meta={"setting": T.setting, "member": member, "adviser_key": akey,
                                       "questions": [q.name for q in T.questions], "git_commit": git_commit(),
                                       "sim_sessions": len(sim_tables)})
        name = f"{T.setting}_adviser" if cfg.adviser.register else None
        uris = log_adviser(tracker, adv, folder, registered_name=name)
        tracker.set_tags({k: v for k, v in uris.items()})
        tracker.log_metrics({"adviser/steps": float(sum(len(t[next(iter(t))]) for t in learn)),
                             "adviser/clipped": float(sum(res.clipped.values()))})
    return adv


def get_advisers(cfg, tracker) -> list:
    arm = cfg.adviser.arm
    if arm == "none":
        return []
    n = cfg.adviser.ensemble_size if arm == "ensemble" else 1
    if cfg.adviser.uri:
        uris = [u.strip() for u in str(cfg.adviser.uri).split(",")]
        return [load_adviser(u, tracking_uri=tracker.uri) for u in uris]
    if cfg.sim is None:
        raise ValueError(f"adviser={arm} needs a simulator config (`sim`) to train an adviser, or adviser.uri=...")
    return [train_adviser(cfg, simulate_sessions(cfg, tracker, k), k, tracker) for k in range(n)]


# --------------------------------------------------------------------------------------------------- real stage
def real_topology(cfg, table, ranges, advisers) -> tuple[Topology, list, list]:
    """Layers for the real log: the frozen advisers (alpha = 0) and the real GVFs; the Hordes, weights set."""
    T = cfg.transfer
    arm = cfg.adviser.arm
    fed = advisers if arm in ("frozen", "ensemble") else []  # advisers whose outputs are features
    layers = []
    own = OmegaConf.to_object(cfg.transfer.features)
    for i, adv in enumerate(fed):
        adv.check_signals(list(table), "the real log")
        layers.append(LayerDef(f"adviser{i}", _features_of(adv), _groups(T.questions, f"adv{i}_"), alpha=0.0, lam=0.0))
        own.signals = list(own.signals) + [FeatureSignal(gvf_name(f"adv{i}_{q.name}", s), tiles=cfg.adviser.tiles)
                                           for q in T.questions for s in q.timescales]
    layers.append(LayerDef("real", own, _groups(T.questions)))
    topo = Topology(layers, recorded=list(table), signal_ranges=ranges, learner=OmegaConf.to_object(cfg.learner),
                    feature_defaults=OmegaConf.to_container(cfg.features))
    hordes = topo.build_hordes()
    for i, adv in enumerate(fed):
        if (hordes[i].n_gvf, hordes[i].n_features) != adv.weights.shape:
            raise AdviserError(f"adviser {i}: weights {adv.weights.shape} do not fit the layer rebuilt from its spec "
                               f"{(hordes[i].n_gvf, hordes[i].n_features)}")
        if not np.allclose(hordes[i].gamma, adv.gammas):
            raise AdviserError(f"adviser {i} answers gammas {adv.gammas.tolist()}, the questions ask "
                               f"{hordes[i].gamma.tolist()}")
        hordes[i].weights = adv.weights
    if arm == "warm_start":
        adv = advisers[0]
        adv.check_signals(list(table), "the real log")
        if (hordes[-1].n_gvf, hordes[-1].n_features) != adv.weights.shape:
            raise AdviserError(f"warm start: the adviser's weights {adv.weights.shape} do not fit the real GVFs' "
                               f"{(hordes[-1].n_gvf, hordes[-1].n_features)}: its features differ from transfer.features")
        hordes[-1].weights = adv.weights
    real_names = [g.name for g in topo.gvfs if g.layer == len(layers) - 1]
    return topo, hordes, real_names


def _tags(cfg, stage: str, extra=None) -> dict:
    dom = ""
    if cfg.sim is not None and cfg.adviser.arm != "none":
        dom = str((cfg.ensemble_domain if cfg.adviser.arm == "ensemble" else cfg.sim.domain).get("name", ""))
    return {"stage": stage, "setting": cfg.transfer.setting, "arm": cfg.adviser.arm, "seed": str(cfg.seed),
            "sweep": sweep_name(cfg), "experiment": cfg.experiment.name, "git_commit": git_commit(), "sim_domain": dom,
            **(extra or {})}


def load_real(cfg):
    from transfer.logs import load_log

    if cfg.real is None or not cfg.real.get("path"):
        raise ValueError("real.path: no real log given (e.g. real=clemson_lightbump real.path=FILE)")
    node = OmegaConf.to_container(cfg.real, resolve=True)
    path = Path(node["path"])
    mapping = node if "options" in node else None
    table, report = load_log(path, format=None if mapping else node.get("format"), mapping=mapping)
    if cfg.transfer.real_max_s is not None:
        t = table["t"].to_numpy(dtype=float)
        table = table[t - t[0] <= float(cfg.transfer.real_max_s)].reset_index(drop=True)
    return table, report, path


def run(cfg, out_dir: Path) -> dict:
    T = cfg.transfer
    if cfg.adviser.arm not in ARMS:
        raise ValueError(f"adviser.arm: unknown arm '{cfg.adviser.arm}' (known: {list(ARMS)})")
    if not T.questions:
        raise ValueError("transfer.questions: no questions")
    log_table, report, path = load_real(cfg)
    table, ranges = question_table(log_table, T.questions, T.features, str(path))
    tracker = tracker_for(cfg)
    advisers = get_advisers(cfg, tracker)
    topo, hordes, real_names = real_topology(cfg, table, ranges, advisers)
    t = log_table["t"].to_numpy(dtype=float)
    dt = float(np.median(np.diff(t)))
    checkpoints = {}
    for s in T.checkpoints_s:
        label = f"{int(s)}s" if s < 60 else f"{s / 60:g}min"
        if s / dt < len(t):
            checkpoints[label] = int(round(s / dt))
    real_log = path.name
    tags = {k: v for k, v in _tags(cfg, "real", {"real_log": real_log}).items() if k not in ("experiment",)}
    extra = {"real/dt_s": dt, "real/steps": float(len(t)), "real/n_advisers": float(len(advisers))}
    return run_topology_experiment(cfg, table, ranges, out_dir, extra_tags=tags, topology=topo, hordes=hordes,
                                   run_name=f"{T.setting}-{cfg.adviser.arm}-{Path(real_log).stem}-seed{cfg.seed}",
                                   checkpoints=checkpoints, extra_metrics=extra, tracker=tracker,
                                   evaluate_only=real_names)
