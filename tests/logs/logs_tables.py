"""Shared helpers of the tests/logs suite: random valid tables and the real-log folder."""

from pathlib import Path

import numpy as np
import pandas as pd
from real_data import CLEMSON, CLEMSON_FILES, needs_real_logs  # noqa: F401  (re-exported)

from irobot.logs.schema import FIELDS, conform

PROJECT_ROOT = Path(__file__).resolve().parents[2]
#: the real Roomba logs: ../shared/real/clemson-roomba-lightbump beside the project (never copied into it), else
#: runs/data/clemson-roomba after `make real-data` (tests/real_data.py)
CLEMSON_DIR = CLEMSON
needs_clemson = needs_real_logs


def random_table(robot: str, n: int = 400, seed: int = 0, derived: bool = True) -> pd.DataFrame:
    """A valid table with every field of ``robot``: times on a 15 ms nanosecond grid, encoder counts
    that cross the 16-bit wrap, values spanning each field's range."""
    rng = np.random.default_rng(seed)
    cols = {"t": (np.arange(n) * 15_000_000 + 3_000_000) / 1e9}
    for name, f in FIELDS.items():
        if name == "t" or robot not in f.robots or (f.derived and not derived):
            continue
        if f.is_bool:
            cols[name] = rng.random(n) < 0.3
        elif name.endswith("encoder_counts"):
            cols[name] = 32000 + np.cumsum(rng.integers(-40, 120, n))
        elif f.derived and not f.is_integer:  # wheel speeds within the OI limit; mu in 0..1
            cols[name] = rng.uniform(max(f.low, -450.0), min(f.high, 450.0), n)
        else:
            cols[name] = rng.integers(int(f.low), int(f.high) + 1, n)
    return conform(pd.DataFrame(cols), robot=robot)
