"""Square-pulse experiments of Sherstan & Pilarski Sec. IV (deterministic, stochastic, and IV.B's boosting)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from transfer.experiments.common import run_topology_experiment

__all__ = ["make_pulses", "run"]


def make_pulses(steps: int, width: int, period: int, offsets, stochastic: bool = False, width_range=(6, 14),
                gap_range=(10, 30), seed: int = 0) -> dict:
    """Signals s1, s2, ... : one pulse train (0/1) shifted by each offset (in steps).

    Deterministic: on for ``width`` steps every ``period`` steps.  Stochastic: pulses of random length in
    ``width_range`` separated by random gaps in ``gap_range`` (inclusive, integers), from ``np.random.default_rng(seed)``.
    """
    if steps < 2:
        raise ValueError(f"pulses.steps must be >= 2, got {steps}")
    offsets = [int(o) for o in offsets]
    if any(o < 0 for o in offsets):
        raise ValueError(f"pulses.offsets must be >= 0, got {offsets}")
    n = steps + max(offsets)
    if stochastic:
        (w0, w1), (g0, g1) = width_range, gap_range
        if not (1 <= w0 <= w1 and 1 <= g0 <= g1):
            raise ValueError(f"pulses: need 1 <= width_range[0] <= width_range[1] and the same for gap_range, "
                             f"got {list(width_range)}, {list(gap_range)}")
        rng = np.random.default_rng(seed)
        base = np.zeros(n)
        t = int(rng.integers(g0, g1 + 1))
        while t < n:
            w = int(rng.integers(w0, w1 + 1))
            base[t:t + w] = 1.0
            t += w + int(rng.integers(g0, g1 + 1))
    else:
        if not (1 <= width < period):
            raise ValueError(f"pulses: need 1 <= width < period, got width={width}, period={period}")
        base = (np.mod(np.arange(n), period) < width).astype(float)
    m = max(offsets)
    # s_k(t) = base(t - offset_k): later offsets lag behind
    return {f"s{k + 1}": base[m - o: m - o + steps].copy() for k, o in enumerate(offsets)}


def run(cfg, out_dir: Path) -> dict:
    p = cfg.pulses
    table = make_pulses(p.steps, p.width, p.period, p.offsets, p.stochastic, p.width_range, p.gap_range, cfg.seed)
    ranges = {k: (0.0, 1.0) for k in table}
    return run_topology_experiment(cfg, table, ranges, out_dir)
