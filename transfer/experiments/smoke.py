"""``experiment=smoke``: the whole transfer pipeline in one invocation, small: a short simulation, an adviser, the
arms of ``transfer.sim2real.arms`` (default ``none`` and ``frozen``) on the real log, and the comparison report.  The test
suite runs it, so CI runs a real experiment every time."""
from __future__ import annotations

import copy
import json
import logging
import time
from pathlib import Path

from omegaconf import open_dict

from transfer.experiments import transfer
from transfer.report import report

log = logging.getLogger(__name__)


def run(cfg, out_dir: Path) -> dict:

    if not cfg.tracking.enabled:
        raise ValueError("experiment=smoke needs MLflow tracking (its report reads the runs back): drop tracking=none")
    sweep = cfg.transfer.sweep or f"smoke-{time.strftime('%Y%m%d-%H%M%S')}-seed{cfg.seed}"
    metrics = {}
    for arm in cfg.transfer.arms:
        c = copy.deepcopy(cfg)
        with open_dict(c):
            c.adviser.arm = arm
            c.transfer.sweep = sweep
        m = transfer.run(c, Path(out_dir) / arm)
        metrics.update({f"{arm}/{k}": v for k, v in m.items() if not k.startswith("_")})
    df, rep_metrics, rep_dir = report(sweep, cfg.tracking.uri, Path(cfg.paths.reports))
    cols = ["setting", "arm", "runs_finished", "runs_failed", "n_logs", "auc_nrmse", "nrmse_final", "auc_ratio_loo"]
    log.info("smoke report (%s):\n%s", rep_dir, df[cols].to_string(index=False, float_format="%.3f"))
    metrics.update(rep_metrics)
    summary = {"experiment": cfg.experiment.name, "sweep": sweep, "report": str(rep_dir),
               "metrics": {k: v for k, v in rep_metrics.items()}}
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    (Path(out_dir) / "summary.json").write_text(json.dumps(summary, indent=1))
    return metrics
