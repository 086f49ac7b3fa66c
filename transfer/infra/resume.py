"""Resumable sweeps: a job whose result is already in the tracking store is skipped, and only then.

A result depends on three things, and a run carries a tag for each:

* ``config_hash`` -- the resolved config without ``hydra``, ``progress``, ``tracking``, ``plot``, ``resume``, ``paths``
  and the sweep's name (``transfer.sweep``), so re-running an interrupted sweep under any name finds its runs;
* ``inputs_hash`` -- the content (sha256) of every input file the config names: the real log (and the receive-time
  sidecar of an OI capture), a local adviser folder (``adviser.uri``), so a log rewritten in place is new input;
* ``code_version`` -- the git commit, a dirty flag and a hash of the package sources (``irobot.provenance``).

``resume_key`` hashes the three.  With ``resume=true`` a job whose ``resume_key`` has a FINISHED run reuses it; when a
FINISHED run has the same config but another key, the log says which part changed and the job runs again.  A reused
run gets the membership tag of the job's sweep (``transfer.infra.tracking.sweep_tag``), so a report by sweep finds it.
"""
from __future__ import annotations

import hashlib
import json
import logging
from pathlib import Path

from irobot.provenance import code_version, content_hash

log = logging.getLogger(__name__)

__all__ = ["config_hash", "input_files", "inputs_hash", "resume_tags", "find_finished"]

VOLATILE = ("hydra", "progress", "tracking", "plot", "resume", "paths")


def _get(d: dict, path: str):
    for part in path.split("."):
        if not isinstance(d, dict) or part not in d:
            return None
        d = d[part]
    return d


def config_hash(config: dict) -> str:
    """The hash of a resolved config (a plain dict: ``OmegaConf.to_container(cfg, resolve=True)``) without its
    volatile parts."""
    d = {k: v for k, v in config.items() if k not in VOLATILE}
    if isinstance(d.get("transfer"), dict):
        d["transfer"] = {k: v for k, v in d["transfer"].items() if k != "sweep"}
    return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:20]


def input_files(config: dict) -> list[Path]:
    """The files and folders whose content a job's result depends on, beyond its config and the code."""
    out = []
    real = _get(config, "real.path")
    if real:
        for part in str(real).split(","):
            p = Path(part.strip())
            out.append(p)
            side = p.with_name(p.name + ".times.csv")
            if side.exists():
                out.append(side)
    if _get(config, "transfer.calibration.mode") not in (None, "none"):
        out += [Path(p) for p in (_get(config, "transfer.calibration.logs") or [])]
    uri = _get(config, "adviser.uri")
    if uri:
        out += [Path(u.strip()) for u in str(uri).split(",") if Path(u.strip()).exists()]
    return out


def inputs_hash(config: dict) -> str:
    parts = [f"{p}={content_hash(p) if p.exists() else 'missing'}" for p in input_files(config)]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:20]


def resume_tags(config: dict) -> dict:
    """The tags that identify a job's result (``config``: the resolved config as a plain dict): config_hash,
    inputs_hash, code_version and resume_key."""
    tags = {"config_hash": config_hash(config), "inputs_hash": inputs_hash(config), "code_version": code_version()}
    key = "|".join(tags[k] for k in ("config_hash", "inputs_hash", "code_version"))
    tags["resume_key"] = hashlib.sha256(key.encode()).hexdigest()[:20]
    return tags


def find_finished(tracker, tags: dict):
    """The latest FINISHED run with this ``resume_key``, or None; logs why an older run of the same config is not
    reused (its inputs or the code changed)."""
    if not tracker.enabled:
        return None

    def latest(flt):
        runs = tracker.client.search_runs([tracker.experiment_id], f"{flt} and attributes.status = 'FINISHED'",
                                          order_by=["attributes.start_time DESC"], max_results=1)
        return runs[0] if runs else None

    r = latest(f"tags.resume_key = '{tags['resume_key']}'")
    if r is not None:
        return r
    old = latest(f"tags.config_hash = '{tags['config_hash']}'")
    if old is not None:
        changed = [what for key, what in (("inputs_hash", "the input files (real log / adviser folder)"),
                                          ("code_version", "the code version")) if old.data.tags.get(key) != tags[key]]
        log.info("resume: config %s has FINISHED run %s, not reused: %s changed (%s -> %s); running again",
                 tags["config_hash"], old.info.run_id, " and ".join(changed) or "its resume key",
                 ", ".join(str(old.data.tags.get(k)) for k in ("inputs_hash", "code_version")),
                 ", ".join(tags[k] for k in ("inputs_hash", "code_version")))
    else:
        log.info("resume: no FINISHED run of config %s yet: running", tags["config_hash"])
    return None
