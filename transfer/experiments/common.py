"""What every topology experiment does once it has a signal table: validate, learn online, evaluate against the
ideal, log to MLflow, plot, and write ``summary.json``."""
from __future__ import annotations

import json
import logging
import subprocess
import time
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from ..evaluation import ideal_prediction, learning_curve, nrmse, summarize_curve, valid_mask
from ..plots import plot_learning_curves, plot_predictions
from ..topology import Topology
from ..resume import config_hash
from ..tracking import Tracker, flatten

log = logging.getLogger(__name__)

__all__ = ["build_topology", "evaluate", "run_topology_experiment", "git_commit", "tracker_for", "sweep_name"]


def git_commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
                              cwd=Path(__file__).resolve().parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def build_topology(cfg, recorded, signal_ranges) -> Topology:
    topo = OmegaConf.to_object(cfg.topology)
    learner = OmegaConf.to_object(cfg.learner)
    return Topology(topo.layers, recorded=recorded, signal_ranges=signal_ranges, learner=learner,
                    feature_defaults=OmegaConf.to_container(cfg.features))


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
    tr = cfg.tracking
    return Tracker(tr.uri, tr.experiment_name or name or cfg.experiment.name, tr.artifact_root, enabled=tr.enabled,
                   retries=tr.retries)


def run_topology_experiment(cfg, table: Mapping[str, np.ndarray], signal_ranges, out_dir: Path,
                            extra_tags: Mapping[str, str] | None = None, topology: Topology | None = None,
                            hordes: list | None = None, run_name: str | None = None,
                            checkpoints: Mapping[str, int] | None = None, extra_metrics: Mapping | None = None,
                            tracker: Tracker | None = None, evaluate_only: Sequence[str] | None = None) -> dict:
    """Learn ``cfg.topology`` (or ``topology``, with optional pre-built ``hordes``) online on ``table``; evaluate,
    track, plot; return the metrics (also in summary.json).  ``checkpoints`` maps labels to steps (default: the
    steps of ``cfg.evaluation.checkpoints``)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    name = cfg.experiment.name
    if topology is None:
        topology = build_topology(cfg, recorded=list(table), signal_ranges=signal_ranges)
    topology.check_table(table)  # NaN / missing signals stop here, before any learning
    tracker = tracker or tracker_for(cfg)
    run_name = run_name or cfg.tracking.run_name or f"{name}-seed{cfg.seed}"
    tags = {"experiment": name, "family": cfg.experiment.family, "seed": str(cfg.seed), "git_commit": git_commit(),
            "sweep": sweep_name(cfg), **(extra_tags or {})}
    tags.update({"config_hash": config_hash(cfg), "sweeps": f",{tags['sweep']},"})
    resolved = OmegaConf.to_container(cfg, resolve=True)
    ev = cfg.evaluation
    if checkpoints is None:
        checkpoints = {str(int(c)): int(c) for c in ev.checkpoints}
    with tracker.run(run_name, tags):
        tracker.log_params(flatten(resolved))
        t0 = time.perf_counter()
        result = topology.run(table, progress=cfg.progress, hordes=hordes)
        learn_s = time.perf_counter() - t0
        Y = result.predictions
        T = Y.shape[0]
        metrics, details = evaluate(topology, table, Y, ev.window, checkpoints, ev.eps_tail, only=evaluate_only)
        metrics.update(extra_metrics or {})
        for k, v in result.clipped.items():
            metrics[f"clipped/{k}"] = v / T
        metrics["perf/steps_per_s"] = (T - 1) / learn_s
        tracker.log_points((f"curve/nrmse/{n}", float(y), int(s)) for n, d in details.items()
                           for s, y in zip(d["curve"].steps, d["curve"].nrmse))
        tracker.log_metrics({k: v for k, v in metrics.items() if np.isfinite(v)})

        # artifacts: predictions, plots, config
        frame = {"step": np.arange(T)}
        frame.update({n: np.asarray(table[n], dtype=np.float64) for n in table})
        for j, n in enumerate(result.names):
            frame[f"pred/{n}"] = Y[:, j]
            if n in details:
                frame[f"ideal/{n}"] = details[n]["ideal"]
        pred_path = out_dir / "predictions.parquet"
        pd.DataFrame(frame).to_parquet(pred_path, index=False)
        plot_path = out_dir / f"{name}_predictions.png"
        chosen = [n for n in cfg.plot.gvfs if n in details] or list(details)
        if cfg.plot.enabled:
            lo = max(0, T - int(cfg.plot.last_steps))
            steps = np.arange(lo, T)
            panels = [{"name": n, "target": details[n]["target"], "signal": details[n]["signal"][lo:],
                       "prediction": Y[lo:, result.names.index(n)], "ideal": details[n]["ideal"][lo:],
                       "nrmse": metrics[f"nrmse/{n}"]} for n in chosen]
            plot_predictions(plot_path, steps, panels, title=f"{name} (seed {cfg.seed}): last {T - lo} steps")
            plot_learning_curves(out_dir / f"{name}_learning_curves.png",
                                 {n: (d["curve"].steps, d["curve"].nrmse) for n, d in details.items()},
                                 title=f"{name}: NRMSE learning curves", highlight=chosen)
        (out_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
        (out_dir / "topology.json").write_text(json.dumps(topology.describe(), indent=1))
        summary = {"experiment": name, "mlflow_run_id": tracker.run_id, "tracking_uri": tracker.uri,
                   "metrics": {k: (float(v) if np.isfinite(v) else None) for k, v in metrics.items()
                               if k.startswith(("nrmse/", "auc_nrmse/"))}}
        (out_dir / "summary.json").write_text(json.dumps(summary, indent=1))
        for p in sorted(out_dir.glob("*")):
            if p.is_file() and p.suffix in (".png", ".parquet", ".yaml", ".json"):
                tracker.log_artifact(p)
        artifact_uri = tracker.artifact_uri()
    log.info("%s: learned %d GVFs over %d steps in %.1f s", name, len(result.names), T, learn_s)
    if tracker.enabled:
        log.info("MLflow run %s (%s) in %s; artifacts at %s", tracker.run_id, run_name, tracker.uri, artifact_uri)
    log.info("plot: %s", plot_path if cfg.plot.enabled else "(disabled)")
    log.info("summary: %s", out_dir / "summary.json")
    for n in cfg.experiment.headline:
        if f"nrmse/{n}" in metrics:
            log.info("  NRMSE (second half) %-16s %.4f   AUC %.4f", n, metrics[f"nrmse/{n}"], metrics[f"auc_nrmse/{n}"])
    metrics["_summary_path"] = str(out_dir / "summary.json")
    return metrics
