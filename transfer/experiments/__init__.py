"""Experiment families.  Each is a module with a plain function ``run(cfg, out_dir) -> metrics``; the Hydra app picks
one by ``cfg.experiment.family``."""
from __future__ import annotations

import importlib
from pathlib import Path

FAMILIES = {
    "pulses": "transfer.experiments.pulses",
    "transfer": "transfer.experiments.transfer",
    "smoke": "transfer.experiments.smoke",
    "create_multilayer": "transfer.experiments.create_multilayer",
}

__all__ = ["FAMILIES", "run"]


def run(cfg, out_dir: Path) -> dict:
    family = cfg.experiment.family
    if family not in FAMILIES:
        raise ValueError(f"experiment.family: unknown family '{family}' (known: {sorted(FAMILIES)})")
    return importlib.import_module(FAMILIES[family]).run(cfg, Path(out_dir))
