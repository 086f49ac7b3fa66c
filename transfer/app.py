"""Hydra entry point: ``python -m transfer.app [experiment=NAME] [key=value ...]`` (``-m`` for sweeps).

Composes ``conf/config.yaml`` (typed by ``transfer.config``), runs the experiment family's ``run(cfg, out_dir)`` and
leaves ``summary.json``, plots and predictions in the Hydra run folder under ``runs/``.
"""
from __future__ import annotations

import logging
import signal
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from . import config as _config  # noqa: F401  (registers the structured config schema)
from .experiments import run


def _terminate(signum, frame):  # SIGTERM (a scheduler's kill): unwind, so open MLflow runs end KILLED
    raise SystemExit(128 + signum)


@hydra.main(config_path="../conf", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> float | None:
    signal.signal(signal.SIGTERM, _terminate)
    try:
        metrics = run(cfg, Path(HydraConfig.get().runtime.output_dir))
    except Exception as e:  # say what went wrong in the job's own log too (Hydra's trace may be shortened)
        logging.getLogger("transfer.app").error("job failed: %s: %s", type(e).__name__, e)
        raise
    head = [metrics.get(f"nrmse/{n}") for n in cfg.experiment.headline]
    return head[0] if head else None


if __name__ == "__main__":
    main()
