"""The paper's robot experiment (Sherstan & Pilarski, Sec. IV.A, Fig. 4) in the simulator.

A Create spins counter-clockwise over tape for 20 minutes, a new random speed every 2 minutes.  Primary GVFs
predict the thresholded Left, Front-Left, Front-Right cliff sensors -- and the Right one, as the reference -- at 4
and 30 timesteps from the sensor features; a secondary GVF predicts the Right cliff sensor from *only* the outputs of
the L / FL / FR primaries (tile coded individually and in pairs, with history).  The session comes from
:func:`transfer.sim2real.simcache.simulate_cached` (the simulator, cached by config); learning, evaluation against the ideal
predictions, MLflow, plots and ``summary.json`` are :func:`transfer.experiments.common.run_topology_experiment`'s,
as for the pulse experiments.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from irobot.logs.schema import FIELDS
from transfer.experiments.common import run_topology_experiment
from transfer.sim2real.simcache import simulate_cached

__all__ = ["signal_table", "run"]


def signal_table(log) -> tuple[dict, dict]:
    """A robot log -> (signals as float arrays, their (low, high) ranges from the schema)."""
    table, ranges = {}, {}
    for name in log.columns:
        f = FIELDS.get(name)
        if f is None or name == "t":
            continue
        table[name] = log[name].to_numpy(dtype=np.float64)
        lo = 0.0 if f.low is None else float(f.low)
        hi = float(table[name].max()) if f.high is None else float(f.high)
        ranges[name] = (lo, hi if hi > lo else lo + 1.0)
    return table, ranges


def run(cfg, out_dir: Path) -> dict:
    if cfg.sim is None:
        raise ValueError("create_multilayer needs a simulator config (`sim`: the conf/sim groups)")
    node = OmegaConf.to_container(cfg.sim, resolve=True)
    node["seed"] = int(cfg.seed)
    log, key, cached = simulate_cached(node, Path(cfg.paths.cache), progress=cfg.progress)
    table, ranges = signal_table(log)
    return run_topology_experiment(cfg, table, ranges, out_dir,
                                   extra_tags={"sim_key": key, "sim_cached": str(cached), "robot": log.attrs.get(
                                       "robot", node["robot"]["name"])})
