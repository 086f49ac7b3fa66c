"""The sim-to-real transfer experiment (Sherstan & Pilarski, Sec. V.A and Fig. 6).

The pipeline is the library room ``transfer.sim2real``; this module reads the config (``transfer.config``'s
``transfer_inputs`` / ``adviser_plan``), loads the real log and composes the stages, each its own MLflow run (tag
``stage``; the ``real`` run in the experiment, the others in ``<experiment>/stages``: ``transfer.infra.dashboard``):

1. ``simulate``: the simulated sessions an adviser learns from, cached under ``runs/cache/`` (``transfer.sim2real.simcache``);
2. ``adviser``: GVFs for the questions learn on the sim logs, on features of signals that exist in both sim and real
   logs; frozen, saved and registered (``gvf.advisers``); cached too, by a hash of what it was trained on;
3. ``real``: GVFs for the same questions learn online on the real log, in one of the arms of ``transfer.sim2real.arms``, which
   differ in one thing: ``none`` (own features: the from-scratch baseline), ``frozen`` (own features + the frozen
   adviser's outputs, computed online on the real stream and tile coded), ``warm_start`` (own features, weights
   initialised from the adviser), ``prior`` (the adviser's prediction as a prior whose weight learns), ``ensemble``
   (own features + the outputs of several advisers from differently randomised simulations).

With ``transfer.calibration.mode=loo`` and ``nested=true`` a job also makes the nested selection runs of
``transfer.sim2real.calibration.plan`` (``stage=real``, tag ``selection_for``), before its scoring run.

Learning speed is measured against the ideal prediction on the real log (NRMSE curves, area under them, steps to
within 10 % of final, NRMSE after 15 s, 1, 2, 5 minutes); ``python -m transfer.report`` pairs the arms.
"""
from __future__ import annotations

import hashlib
import logging
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from gvf.evaluation import nrmse
from irobot.provenance import git_commit
from transfer.config import adviser_plan, transfer_inputs
from transfer.experiments.common import (
    evaluate,
    learn,
    log_outcome,
    log_results,
    run_name,
    run_params,
    run_tags,
    stage_tracker,
    sweep_name,
    tracker_for,
    write_outputs,
)
from transfer.infra.plots import plot_weights
from transfer.infra.tracking import sweep_tag
from transfer.sim2real import arm_topology, obtain_advisers, question_table, run_variants
from transfer.sim2real.diagnostics import advice, adviser_ids, bank_summary, weight_points, zero_shot_metrics
from transfer.sim2real.growth import grow_bank
from transfer.sim2real.reallogs import read_real_log

log = logging.getLogger(__name__)

#: What the log of a run is (``transfer.log_role``; ``transfer.report.stats``): ``real``, a robot log the report
#: scores; ``sim``, a simulated session used only to choose hyperparameters; ``validation``, a log (typically
#: simulated) of a scene the bank's hypotheses do not cover, used only to choose safety settings, never scored.
LOG_ROLES = ("real", "sim", "validation")

__all__ = ["run", "load_real", "stage_tags"]


def stage_tags(cfg, inputs, plan, stage: str, extra=None) -> dict:
    """The tags of every run of a transfer job: its stage, setting, arm, seed, sweep (and membership), sim domain."""
    sweep = sweep_name(cfg)
    return {"stage": stage, "setting": inputs.setting, "arm": inputs.arm.name, "seed": str(cfg.seed),
            "sweep": sweep, sweep_tag(sweep): "1", "experiment": cfg.experiment.name, "git_commit": git_commit(),
            "sim_domain": plan.sim_domain, **(extra or {})}


def load_real(cfg):
    """``(table, report, path)``: the scored log of ``real.path``, read as ``real`` describes it."""
    if cfg.real is None or not cfg.real.get("path"):
        raise ValueError("real.path: no real log given (e.g. real=clemson_lightbump real.path=FILE)")
    node = OmegaConf.to_container(cfg.real, resolve=True)
    path = Path(node["path"])
    table, report = read_real_log(path, node, cfg.transfer.real_max_s)
    return table, report, path


def checkpoints_s(cfg, t: np.ndarray) -> dict:
    """``transfer.checkpoints_s`` as steps of the real log (label -> step), those inside it."""
    dt = float(np.median(np.diff(t)))
    out = {}
    for s in cfg.transfer.checkpoints_s:
        if s / dt < len(t):
            out[f"{int(s)}s" if s < 60 else f"{s / 60:g}min"] = int(round(s / dt))
    return out


def jumpstart(details: dict, learned, topo, n_steps: int) -> dict:
    """``jumpstart_nrmse/<gvf>``: the NRMSE over the valid steps of the first ``n_steps`` (``transfer.jumpstart_s``),
    normalised like the learning curve (Taylor & Stone 2009's jumpstart, as an error)."""
    out = {}
    for name, d in details.items():
        mask = d["mask"].copy()
        mask[n_steps:] = False
        out[f"jumpstart_nrmse/{name}"] = nrmse(learned.Y[:, topo.names.index(name)], d["ideal"], mask,
                                               scale=d["curve"].scale)
    return out


def mean_learning_curve(details: dict) -> tuple[np.ndarray, np.ndarray]:
    """The learning curve averaged over the evaluated GVFs, on the windows every GVF has (``curve/nrmse_mean``)."""
    curves = [d["curve"] for d in details.values()]
    steps = sorted(set.intersection(*(set(c.steps.tolist()) for c in curves)))
    ys = [np.asarray([dict(zip(c.steps.tolist(), c.nrmse))[s] for s in steps]) for c in curves]
    return np.asarray(steps), np.mean(ys, axis=0)


def run(cfg, out_dir: Path) -> dict:
    T = cfg.transfer
    if T.log_role not in LOG_ROLES:  # before anything is built: a misspelt role fails at once
        raise ValueError(f"transfer.log_role: '{T.log_role}' (expected one of {', '.join(map(repr, LOG_ROLES))}: a "
                         "scored robot log, a simulated session to choose hyperparameters on, a scene the bank does "
                         "not cover to choose safety settings on)")
    inputs = transfer_inputs(cfg)
    plan = adviser_plan(cfg, inputs.arm)
    log_table, report, path = load_real(cfg)
    table, ranges = question_table(log_table, inputs.questions, inputs.features, str(path))
    tracker = tracker_for(cfg)
    variants = run_variants(plan, path)
    # selection runs first: a job whose scoring run FINISHED is skipped whole by resume, so its selection runs exist
    for selection_for, exclude in variants[1:]:
        _real_stage(cfg, inputs, plan, log_table, table, ranges, path, tracker, Path(out_dir) / f"selection-{selection_for}",
                    exclude, selection_for)
    selection_for, exclude = variants[0]
    return _real_stage(cfg, inputs, plan, log_table, table, ranges, path, tracker, Path(out_dir), exclude, selection_for)


def _selection_tags(tags: dict, selection_for: str) -> dict:
    """A selection run is its own config for the report and for resume: its config hash and resume key are qualified
    by the log it serves."""
    if not selection_for:
        return tags
    out = dict(tags)
    for k in ("config_hash", "resume_key"):
        if k in out:
            out[k] = hashlib.sha256(f"{out[k]}|selection_for={selection_for}".encode()).hexdigest()[:20]
    return out


def _real_stage(cfg, inputs, plan, log_table, table, ranges, path: Path, tracker, out_dir: Path, exclude,
                selection_for: str) -> dict:
    T = cfg.transfer
    base = {"real_log": path.name, "log_role": T.log_role, "selection_for": selection_for}
    stages = stage_tracker(tracker)  # the stages and the selection runs: <experiment>/stages (transfer.infra.dashboard)
    advisers, calibration = obtain_advisers(inputs, plan, stages, stage_tags(cfg, inputs, plan, "adviser", base),
                                            exclude=exclude)
    grown = None
    if inputs.arm.bank and plan.bank is not None and plan.bank.grow.enabled:  # a bank that grows while the log plays
        advisers, grown = grow_bank(inputs, plan, advisers, table, log_table, ranges, stages,
                                    stage_tags(cfg, inputs, plan, "grow", base), exclude)
    topo, hordes, real_names = arm_topology(inputs, list(table), ranges, advisers, plan.bank,
                                            *((grown.awake_from, grown.slots) if grown else (None, 0)))
    topo.check_table(table)
    t = log_table["t"].to_numpy(dtype=float)
    ev = cfg.evaluation
    tags = {k: v for k, v in stage_tags(cfg, inputs, plan, "real", {**base, **calibration.tags()}).items()
            if k != "experiment"}
    name = run_name(cfg, inputs.arm.name, selection_for)
    with (stages if selection_for else tracker).run(name, _selection_tags(run_tags(cfg, tags), selection_for),
                                                    batch=True) as run:
        run.log_params(run_params(cfg, inputs.arm))
        learned = learn(topo, table, hordes, progress=cfg.progress)
        metrics, details = evaluate(topo, table, learned.Y, ev.window, checkpoints_s(cfg, t), ev.eps_tail,
                                    only=real_names)
        metrics.update(learned.metrics())
        dt = float(np.median(np.diff(t)))
        metrics.update({"real/dt_s": dt, "real/steps": float(len(t)), "real/n_advisers": float(len(advisers))})
        if grown is not None:
            metrics.update(grown.metrics())
            run.set_tags({"grown": grown.tag()})
        n_js = int(round(T.jumpstart_s / dt))
        metrics.update(jumpstart(details, learned, topo, n_js))
        adv = advice(topo, learned.Y, real_names, advisers, table)
        if adv is not None:
            metrics.update(zero_shot_metrics(adv, real_names, details, topo, n_js, float(T.jumpstart_s)))
        ids = adviser_ids(advisers, plan.uris)
        if ids:
            run.set_tags({"advisers": ",".join(ids)[:5000]})
        weight_files = _log_mixtures(run, learned, topo, advisers, dt, out_dir, metrics, path.stem,
                                     cfg.plot.enabled)
        files = write_outputs(cfg, out_dir, topo, table, learned, metrics, details, run.run_id, tracker.uri,
                              extra_summary={"advisers": ids}) + weight_files
        log_results(run, metrics, details, files)
        steps, mean_curve = mean_learning_curve(details)
        run.log_points(("curve/nrmse_mean", float(y), int(s)) for s, y in zip(steps, mean_curve))
    log_outcome(cfg, run, metrics, out_dir, learned, name)
    metrics["_summary_path"] = str(Path(out_dir) / "summary.json")
    return metrics


def _log_mixtures(run, learned, topo, advisers, dt: float, out_dir: Path, metrics: dict, log_name: str,
                  plot: bool = True) -> list:
    """The weights of the arm's online combinations over time: MLflow curves (``bank/weight/<i>``,
    ``safe/weight/<i>``), the bank's settle time and top hypothesis, and a figure each (``plot``: ``plot.enabled``)."""

    files = []
    named = {"scratch": "from scratch", "withbank": "with the bank"}
    for layer, (steps, W) in learned.result.mixture_weights.items():
        if not len(steps) or layer == "bankold":  # a grown bank's combination before it grew: the weights of "bank"
            continue
        prefix = "bank" if layer == "bank" else "safe"
        members = next(L.mixture.members for L in topo.layers if L.name == layer)
        labels = [a.meta.get("hypothesis", f"adviser {i}") for i, a in enumerate(advisers)] if prefix == "bank" \
            else [named.get(m[0].split("_")[0], "with the grown bank" if m[0].startswith("withgrown") else m[0])
                  for m in members]
        run.log_points(weight_points(f"{prefix}/weight", steps, W))
        if prefix == "bank":
            m, tags = bank_summary(steps, W, labels, dt)
            metrics.update(m)
            run.set_tags(tags)
        elif labels[0] == "from scratch":
            metrics["safe/final_weight_scratch"] = float(W[-1, 0, 0])
        if plot:
            files.append(plot_weights(Path(out_dir) / f"{prefix}_weights.png", steps * dt, W, labels,
                                      title=f"{log_name}: weights of the {'bank' if prefix == 'bank' else 'safe arm'}"))
    return files
