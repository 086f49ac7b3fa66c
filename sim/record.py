"""Record a simulated session as a robot log (Parquet, the table of :mod:`irobot.logs.schema`).

    python -m sim.record robot=create1 arena=tape_floor behaviour=spin_random_speed duration_s=1200 seed=0 out=PATH
    python -m sim.record arena=box_room behaviour=wander duration_s=60 out=PATH    # logs action and mu too

A Hydra app on ``conf/record.yaml``; the work is done by :func:`record` (config -> table) and :func:`write_log`
(table -> file with the simulator config, seed and git commit in its metadata), which tests call in-process.
"""
from __future__ import annotations

import dataclasses
import datetime as _dt
import logging
from pathlib import Path

import hydra
import pandas as pd
from omegaconf import DictConfig

from irobot.logs.schema import conform, write_parquet
from irobot.paths import conf_dir
from irobot.provenance import git_commit
from sim.behaviour import action_metadata
from sim.cli import rewrite_argv
from sim.config import SimConfig, load
from sim.simulation import Simulation

__all__ = ["record", "write_log", "metadata", "git_commit", "main"]

log = logging.getLogger(__name__)


def record(cfg: SimConfig | DictConfig | dict, progress: bool = False) -> pd.DataFrame:
    """Simulate one session and return its robot log (conformed to the schema).

    ``cfg`` is a :class:`sim.config.SimConfig` or a composed ``sim`` node (``compose([...]).sim``).
    """
    sim_cfg = load(cfg)
    with Simulation(sim_cfg) as sim:
        df = sim.run(progress=progress)
    return conform(df, robot=sim_cfg.robot.name)


def metadata(sim_cfg: SimConfig, source_file: str = "", notes: str = "") -> dict:
    """File metadata of a simulated log: the standard keys plus the resolved simulator config, seed, commit."""
    return {
        "robot": sim_cfg.robot.name,
        "source_format": "sim",
        "source_file": source_file,
        "recorded_at": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "notes": notes,
        "sim_config": dataclasses.asdict(sim_cfg),
        "seed": sim_cfg.seed,
        "git_commit": git_commit(),
        "domain": sim_cfg.domain.name,
        "arena": sim_cfg.arena.name,
        "behaviour": sim_cfg.behaviour.name,
        **action_metadata(sim_cfg.behaviour),  # a behaviour that logs actions: their names by code, wheel commands
    }


def write_log(df: pd.DataFrame, path: str | Path, cfg: SimConfig | DictConfig | dict, notes: str = "") -> Path:
    """Write ``df`` (a log from :func:`record`) to ``path`` as Parquet with the simulator's metadata."""
    sim_cfg = load(cfg)
    return write_parquet(df, path, metadata(sim_cfg, source_file=str(path), notes=notes))


@hydra.main(config_path=str(conf_dir()), config_name="record", version_base="1.3")
def _hydra_main(cfg: DictConfig) -> None:
    sim_cfg = load(cfg.sim)
    df = record(sim_cfg, progress=cfg.progress)
    path = write_log(df, cfg.out, sim_cfg, notes=cfg.notes)
    log.info("wrote %s: %d packets, %.1f s of %s in %s (%s, domain %s, seed %d)", path, len(df),
             df["t"].iloc[-1] - df["t"].iloc[0], sim_cfg.behaviour.name, sim_cfg.arena.name, sim_cfg.robot.name,
             sim_cfg.domain.name, sim_cfg.seed)


def main() -> None:
    rewrite_argv()
    _hydra_main()


if __name__ == "__main__":
    main()
