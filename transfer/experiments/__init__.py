"""Experiment families.  Each is a module with a plain function ``run(cfg, out_dir) -> metrics``; the Hydra app picks
one by ``cfg.experiment.family``."""
from __future__ import annotations

import importlib
import json
import logging
from pathlib import Path

from omegaconf import OmegaConf

from transfer.config import ConfigError, check_inputs, check_schema
from transfer.experiments.common import FILE_ONLY, sweep_name, tracker_for
from transfer.infra.resume import find_finished, resume_tags

FAMILIES = {
    "pulses": "transfer.experiments.pulses",
    "transfer": "transfer.experiments.transfer",
    "smoke": "transfer.experiments.smoke",
    "create_multilayer": "transfer.experiments.create_multilayer",
    "reflex_control": "transfer.experiments.reflex_control",
}

__all__ = ["FAMILIES", "run"]


RESUMABLE = ("pulses", "transfer", "create_multilayer")  # families whose job is one main MLflow run


def run(cfg, out_dir: Path) -> dict:
    """Check the config against the schema and its input files exist (``transfer.config``), then run the family's
    experiment (unless ``resume`` finds its result in the tracking store)."""

    check_schema(cfg)
    family = cfg.experiment.family
    if family not in FAMILIES:
        raise ConfigError(f"experiment.family: unknown family '{family}' (known: {sorted(FAMILIES)})")
    check_inputs(cfg)
    if cfg.resume and cfg.tracking.enabled and family in RESUMABLE:
        done = _finished_before(cfg, Path(out_dir))
        if done is not None:
            return done
    return importlib.import_module(FAMILIES[family]).run(cfg, Path(out_dir))


def _finished_before(cfg, out_dir: Path) -> dict | None:
    """resume=true: the metrics of a FINISHED run with this job's resume key (config, input files, code), if any."""

    tracker = tracker_for(cfg)
    tags = resume_tags(OmegaConf.to_container(cfg, resolve=True))
    r = find_finished(tracker, tags)
    if r is None:
        return None
    tracker.add_to_sweep(r.info.run_id, sweep_name(cfg))
    log = logging.getLogger(__name__)
    log.info("resume: %s already FINISHED (run %s): skipped (resume=false runs it again)", r.info.run_name,
             r.info.run_id[:8])  # the console's line; the log file's says why
    log.info("resume: config %s with the same input files and code (resume key %s) already has FINISHED run %s (%s)",
             tags["config_hash"], tags["resume_key"], r.info.run_id, r.info.run_name, extra=FILE_ONLY)
    metrics = dict(r.data.metrics)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "summary.json").write_text(json.dumps({
        "experiment": cfg.experiment.name, "mlflow_run_id": r.info.run_id, "resumed": True,
        "metrics": {k: v for k, v in metrics.items() if k.startswith(("nrmse/", "auc_nrmse/"))}}, indent=1))
    return metrics
