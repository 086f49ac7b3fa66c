"""The pieces every topology experiment combines once it has a signal table: build the topology, learn online,
evaluate against the ideal, write the outputs (predictions, plots, config, ``summary.json``) and log the MLflow run.

:func:`run_topology_experiment` is the plain composition (the pulse and create_multilayer experiments); the transfer
experiment combines the same pieces around its own topology and learners."""
from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from ..evaluation import ideal_prediction, learning_curve, nrmse, summarize_curve, valid_mask
from ..plots import plot_learning_curves, plot_predictions
from ..provenance import git_commit
from ..resume import resume_tags
from ..topology import Topology, TopologyResult
from ..tracking import Tracker, flatten, sweep_tag, tracker_from

log = logging.getLogger(__name__)

__all__ = ["build_topology", "learn", "Learned", "evaluate", "checkpoints_of", "run_tags", "write_outputs",
           "log_results", "log_outcome", "run_topology_experiment", "tracker_for", "sweep_name"]


def build_topology(cfg, recorded, signal_ranges) -> Topology:
    topo = OmegaConf.to_object(cfg.topology)
    learner = OmegaConf.to_object(cfg.learner)
    return Topology(topo.layers, recorded=recorded, signal_ranges=signal_ranges, learner=learner,
                    feature_defaults=OmegaConf.to_container(cfg.features))


@dataclass
class Learned:
    result: TopologyResult
    seconds: float

    @property
    def Y(self) -> np.ndarray:
        return self.result.predictions

    def metrics(self) -> dict:
        """Clipped-input shares per layer/signal and the learning speed in steps per second."""
        T = self.Y.shape[0]
        out = {f"clipped/{k}": v / T for k, v in self.result.clipped.items()}
        out["perf/steps_per_s"] = (T - 1) / self.seconds if self.seconds > 0 else float("nan")
        return out


def learn(topology: Topology, table: Mapping[str, np.ndarray], hordes: list | None = None,
          progress: bool = False) -> Learned:
    """Every layer learns online over the table (``Topology.run``); timed."""
    t0 = time.perf_counter()
    result = topology.run(table, progress=progress, hordes=hordes)
    return Learned(result, time.perf_counter() - t0)


def evaluate(topology: Topology, table: Mapping[str, np.ndarray], Y: np.ndarray, window: int,
             checkpoints: Mapping[str, int], eps_tail: float, only: Sequence[str] | None = None):
    """Per GVF (or only the named ones): ideal, mask, learning curve, summaries; ``checkpoints`` maps a label to a
    step.  Returns (metrics, per-GVF details)."""
    T = Y.shape[0]
    col = {n: i for i, n in enumerate(topology.names)}
    metrics, details = {}, {}
    for j, g in enumerate(topology.gvfs):
        if only is not None and g.name not in only:
            continue
        c = Y[:, col[g.target]] if g.target in col else np.asarray(table[g.target], dtype=np.float64)
        ideal = ideal_prediction(c, g.gamma, g.form)
        mask = valid_mask(T, g.gamma, eps_tail)
        curve = learning_curve(Y[:, j], ideal, mask, window)
        s = summarize_curve(curve, list(checkpoints.values()))
        metrics[f"nrmse/{g.name}"] = nrmse(Y[:, j], ideal, mask, start=T // 2, scale=curve.scale)
        metrics[f"auc_nrmse/{g.name}"] = s["auc"]
        metrics[f"steps_to_10pct/{g.name}"] = s["steps_to_10pct"]
        for label, step in checkpoints.items():
            if f"at_{int(step)}" in s:
                metrics[f"nrmse_at_{label}/{g.name}"] = s[f"at_{int(step)}"]
        details[g.name] = {"signal": c, "ideal": ideal, "mask": mask, "curve": curve, "target": g.target}
    return metrics, details


def checkpoints_of(cfg) -> dict:
    """The evaluation checkpoints of ``cfg.evaluation.checkpoints`` (steps), labelled by their step."""
    return {str(int(c)): int(c) for c in cfg.evaluation.checkpoints}


def sweep_name(cfg) -> str:
    """The sweep a job belongs to: ``transfer.sweep`` if set, else the Hydra multirun folder's name, else "single"."""
    explicit = OmegaConf.select(cfg, "transfer.sweep")
    if explicit:
        return str(explicit)
    try:
        from hydra.core.hydra_config import HydraConfig
        from hydra.types import RunMode

        hc = HydraConfig.get()
        if hc.mode == RunMode.MULTIRUN:
            return Path(hc.sweep.dir).name
    except (ValueError, ImportError):
        pass
    return "single"


def tracker_for(cfg, name: str | None = None) -> Tracker:
    """The Tracker of ``cfg.tracking`` for this experiment (or ``name``)."""
    return tracker_from(OmegaConf.to_object(cfg.tracking), name or cfg.experiment.name)


def run_tags(cfg, extra: Mapping[str, str] | None = None) -> dict:
    """The tags of a job's main run: what it is, which sweep it belongs to, and its resume identity."""
    sweep = sweep_name(cfg)
    return {"experiment": cfg.experiment.name, "family": cfg.experiment.family, "seed": str(cfg.seed),
            "git_commit": git_commit(), "sweep": sweep, sweep_tag(sweep): "1", **resume_tags(OmegaConf.to_container(cfg, resolve=True)), **(extra or {})}


def write_outputs(cfg, out_dir: Path, topology: Topology, table: Mapping[str, np.ndarray], learned: Learned,
                  metrics: Mapping[str, float], details: Mapping, run_id: str | None = None,
                  tracking_uri: str | None = None, extra_summary: Mapping | None = None) -> list:
    """predictions.parquet, the Fig. 5-like plot and the learning curves, config.yaml, topology.json and
    summary.json in ``out_dir``; returns the files."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    name = cfg.experiment.name
    Y, names = learned.Y, learned.result.names
    T = Y.shape[0]
    frame = {"step": np.arange(T)}
    frame.update({n: np.asarray(table[n], dtype=np.float64) for n in table})
    for j, n in enumerate(names):
        frame[f"pred/{n}"] = Y[:, j]
        if n in details:
            frame[f"ideal/{n}"] = details[n]["ideal"]
    files = [out_dir / "predictions.parquet"]
    pd.DataFrame(frame).to_parquet(files[0], index=False)
    if cfg.plot.enabled:
        chosen = [n for n in cfg.plot.gvfs if n in details] or list(details)
        lo = max(0, T - int(cfg.plot.last_steps))
        panels = [{"name": n, "target": details[n]["target"], "signal": details[n]["signal"][lo:],
                   "prediction": Y[lo:, names.index(n)], "ideal": details[n]["ideal"][lo:],
                   "nrmse": metrics[f"nrmse/{n}"]} for n in chosen]
        files.append(out_dir / f"{name}_predictions.png")
        plot_predictions(files[-1], np.arange(lo, T), panels, title=f"{name} (seed {cfg.seed}): last {T - lo} steps")
        files.append(out_dir / f"{name}_learning_curves.png")
        plot_learning_curves(files[-1], {n: (d["curve"].steps, d["curve"].nrmse) for n, d in details.items()},
                             title=f"{name}: NRMSE learning curves", highlight=chosen)
    files.append(out_dir / "config.yaml")
    files[-1].write_text(OmegaConf.to_yaml(cfg, resolve=True))
    files.append(out_dir / "topology.json")
    files[-1].write_text(json.dumps(topology.describe(), indent=1))
    summary = {"experiment": name, "mlflow_run_id": run_id, "tracking_uri": tracking_uri,
               "metrics": {k: (float(v) if np.isfinite(v) else None) for k, v in metrics.items()
                           if k.startswith(("nrmse/", "auc_nrmse/", "adviser/", "bank/", "safe/"))}, **(extra_summary or {})}
    files.append(out_dir / "summary.json")
    files[-1].write_text(json.dumps(summary, indent=1))
    return files


def log_results(run, metrics: Mapping[str, float], details: Mapping, files: Sequence[Path]) -> None:
    """Every learning-curve point (``curve/nrmse/<gvf>``), the finite summary metrics and the output files."""
    run.log_points((f"curve/nrmse/{n}", float(y), int(s)) for n, d in details.items()
                   for s, y in zip(d["curve"].steps, d["curve"].nrmse))
    run.log_metrics({k: v for k, v in metrics.items() if np.isfinite(v)})
    for p in files:
        run.log_artifact(p)


def log_outcome(cfg, run, metrics: Mapping[str, float], out_dir: Path, learned: Learned) -> None:
    """The end-of-job lines: where the run, the plot and the summary are, and the headline GVFs' errors."""
    log.info("%s: learned %d GVFs over %d steps in %.1f s", cfg.experiment.name, len(learned.result.names),
             learned.Y.shape[0], learned.seconds)
    if run.enabled:
        log.info("MLflow run %s in %s; artifacts at %s", run.run_id, run.tracker.uri, run.artifact_uri())
    log.info("summary: %s", Path(out_dir) / "summary.json")
    for n in cfg.experiment.headline:
        if f"nrmse/{n}" in metrics:
            log.info("  NRMSE (second half) %-16s %.4f   AUC %.4f", n, metrics[f"nrmse/{n}"], metrics[f"auc_nrmse/{n}"])


def run_topology_experiment(cfg, table: Mapping[str, np.ndarray], signal_ranges, out_dir: Path,
                            extra_tags: Mapping[str, str] | None = None) -> dict:
    """Learn ``cfg.topology`` online on ``table``; evaluate, write the outputs, track; return the metrics (also in
    summary.json)."""
    topology = build_topology(cfg, recorded=list(table), signal_ranges=signal_ranges)
    topology.check_table(table)  # NaN / missing signals stop here, before any learning
    tracker = tracker_for(cfg)
    ev = cfg.evaluation
    with tracker.run(cfg.tracking.run_name or f"{cfg.experiment.name}-seed{cfg.seed}", run_tags(cfg, extra_tags)) as run:
        run.log_params(flatten(OmegaConf.to_container(cfg, resolve=True)))
        learned = learn(topology, table, progress=cfg.progress)
        metrics, details = evaluate(topology, table, learned.Y, ev.window, checkpoints_of(cfg), ev.eps_tail)
        metrics.update(learned.metrics())
        files = write_outputs(cfg, out_dir, topology, table, learned, metrics, details, run.run_id, tracker.uri)
        log_results(run, metrics, details, files)
    log_outcome(cfg, run, metrics, out_dir, learned)
    metrics["_summary_path"] = str(Path(out_dir) / "summary.json")
    return metrics
