"""Resumable sweeps: a job whose resolved config already has a FINISHED run in the tracking store is skipped.

The config hash covers everything that changes a result: the resolved config without ``hydra``, ``progress``,
``tracking``, ``plot``, ``resume`` and the sweep's name (``transfer.sweep``), so re-running an interrupted sweep,
under any sweep name, completes it without recomputation.  Every main run carries the tag ``config_hash``; a skipped
job adds its sweep's name to the tag ``sweeps`` of the run it reuses, so a report by sweep name finds it.
"""
from __future__ import annotations

import hashlib
import json
import logging

from omegaconf import OmegaConf

log = logging.getLogger(__name__)

__all__ = ["config_hash", "find_finished", "add_sweep"]

VOLATILE = ("hydra", "progress", "tracking", "plot", "resume")


def config_hash(cfg) -> str:
    d = OmegaConf.to_container(cfg, resolve=True)
    for k in VOLATILE:
        d.pop(k, None)
    if isinstance(d.get("transfer"), dict):
        d["transfer"].pop("sweep", None)
    return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:20]


def find_finished(tracker, h: str):
    """The latest FINISHED run of this experiment with ``config_hash = h``, or None."""
    if not tracker.enabled:
        return None
    runs = tracker.client.search_runs([tracker.experiment_id], f"tags.config_hash = '{h}' and attributes.status = 'FINISHED'",
                                      order_by=["attributes.start_time DESC"], max_results=1)
    return runs[0] if runs else None


def add_sweep(tracker, run, sweep: str) -> None:
    sweeps = run.data.tags.get("sweeps", "")
    if f",{sweep}," not in sweeps:
        tracker.client.set_tag(run.info.run_id, "sweeps", (sweeps or ",") + f"{sweep},")
