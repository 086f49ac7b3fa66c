"""Simulated sessions, cached under ``runs/cache/`` by a hash of the resolved simulator config, so sweeps do not
re-simulate.  Several jobs may ask for the same session at once: a per-entry file lock makes one of them simulate
while the others wait, and the entry is written to a temporary file and renamed into place (atomic)."""
from __future__ import annotations

import hashlib
import json
import logging
import os
from pathlib import Path

import pandas as pd

from irobot.logs.schema import read_parquet, write_parquet
from irobot.provenance import code_version
from sim.config import load
from sim.simulation import Simulation
from transfer.infra.locks import locked

log = logging.getLogger(__name__)

__all__ = ["sim_key", "simulate_cached", "cache_path"]


def sim_key(node: dict) -> str:
    """A stable hash of a resolved simulator config (a plain dict)."""
    return hashlib.sha256(json.dumps(node, sort_keys=True, default=str).encode()).hexdigest()[:16]


def cache_path(node: dict, cache_dir: Path) -> Path:
    """Where the log of the simulation ``node`` describes is cached (it may not be there yet)."""
    node = {**node, "gui": False}
    key = sim_key({**node, "code_version": code_version()})  # a fix of the simulator is a new session
    return Path(cache_dir) / f"sim-{key}.parquet"


def simulate_cached(node: dict, cache_dir: Path, progress: bool = False) -> tuple[pd.DataFrame, str, bool]:
    """The log of the simulation ``node`` describes (a resolved ``sim`` config dict): (table, key, was_cached)."""

    node = dict(node)
    node["gui"] = False
    path = cache_path(node, cache_dir)
    key = path.stem[len("sim-"):]
    with locked(path):
        if path.exists():
            table, _ = read_parquet(path)
            return table, key, True

        cfg = load(node)
        with Simulation(cfg) as s:
            table = s.run(cfg.duration, progress=progress)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        write_parquet(table, tmp, {"robot": cfg.robot.name, "source_format": "sim", "source_file": str(path),
                                   "notes": f"cached simulation {key}", "sim_config": node})
        os.replace(tmp, path)
        log.info("simulated %.0f s (%d packets) -> %s", cfg.duration, len(table), path)
        return table, key, False
