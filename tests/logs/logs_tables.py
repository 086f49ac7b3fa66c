"""Shared helpers of the tests/logs suite: random valid tables and the real-log folder."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from irobot.logs.schema import FIELDS, conform

PROJECT_ROOT = Path(__file__).resolve().parents[2]
#: ../shared/real/clemson-roomba-lightbump relative to the project root (never copied into the project).
CLEMSON_DIR = PROJECT_ROOT.parent / "shared" / "real" / "clemson-roomba-lightbump"
CLEMSON_FILES = sorted(CLEMSON_DIR.glob("LightBump_*.txt")) if CLEMSON_DIR.is_dir() else []
needs_clemson = pytest.mark.skipif(not CLEMSON_FILES, reason=f"real Roomba logs not found in {CLEMSON_DIR}")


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
