"""Horde throughput at the scale of the nexting robot (Modayil, White & Sutton, Adaptive Behavior 2014).

6,000 GVFs (1,000 signals x 6 timescales, 0.1-8 s at 10 Hz, i.e. 1-80 steps) over 6,065 binary features with 457
active per step: a bias unit plus 57 tile coders (8 tilings; 17 with 13 tiles, 40 with 12) of smooth random-walk
signals.  lambda = 0.9, float64, exact traces.  Baseline: the same workload through the plain per-GVF loop of
``gvf.learners.reference`` (dense traces, one GVF at a time).

    python benchmarks/horde.py [--steps N] [--naive-steps N] [--json PATH]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from gvf.features import FeatureSpec, SignalRange  # noqa: E402
from gvf.learners import Horde, gamma_from_steps  # noqa: E402
from gvf.learners.reference import PlainHorde  # noqa: E402

N_SIGNALS, N_TIMESCALES, TILINGS = 1000, 6, 8


def workload(n_steps: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    # smooth random walks in [0, 1]: an AR(1)-filtered Gaussian walk, reflected into the box
    x = np.cumsum(rng.normal(0, 0.02, size=(n_steps + 1, N_SIGNALS)), axis=0)
    x = np.abs(np.mod(x + 1.0, 2.0) - 1.0)
    tiles = [13] * 17 + [12] * 40
    spec = FeatureSpec([SignalRange(f"s{i}", 0.0, 1.0, t) for i, t in enumerate(tiles)], tilings=TILINGS)
    active = spec.encode_table({f"s{i}": x[:, i] for i in range(len(tiles))})
    steps = np.geomspace(1, 80, N_TIMESCALES)
    gamma = np.tile(gamma_from_steps(steps), N_SIGNALS)
    cumulants = np.repeat(x, N_TIMESCALES, axis=1)  # GVF k*6+j predicts signal k at timescale j
    return spec, active, gamma, cumulants


def rate(learner, active, cumulants, n_steps: int, warmup: int) -> float:
    """Steady-state updates per second: ``warmup`` untimed steps first (JIT compilation, first touch of the weight
    pages, one epoch rescale per trace group), then ``n_steps`` timed ones."""
    for t in range(warmup):
        learner.update(active[t], active[t + 1], cumulants[t + 1])
    t0 = time.perf_counter()
    for t in range(warmup, warmup + n_steps):
        learner.update(active[t], active[t + 1], cumulants[t + 1])
    return n_steps / (time.perf_counter() - t0)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=300, help="timed steps of the vectorized Horde (default 300)")
    p.add_argument("--naive-steps", type=int, default=3, help="timed steps of the plain loop (default 3)")
    p.add_argument("--traces", default="accumulating,replacing,true_online")
    p.add_argument("--json", type=Path, help="write the results here")
    a = p.parse_args(argv)
    warmup = 100
    n = max(a.steps, a.naive_steps) + warmup + 2
    spec, active, gamma, cumulants = workload(n)
    print(f"workload: {gamma.size} GVFs, {spec.n_features} features, {spec.n_active} active/step, "
          f"cores visible {os.cpu_count()}", flush=True)
    results = []
    for trace in a.traces.split(","):
        h = Horde(spec.n_features, gamma, lam=0.9, alpha=0.1, trace=trace)
        ups = rate(h, active, cumulants, a.steps, warmup)
        del h
        naive = rate(PlainHorde(spec.n_features, gamma, 0.9, 0.1, trace=trace), active, cumulants, a.naive_steps, 1)
        r = {"trace": trace, "dtype": "float64", "exact": True, "n_gvf": int(gamma.size),
             "n_features": spec.n_features, "n_active": spec.n_active,
             "updates_per_s": round(ups, 2), "naive_updates_per_s": round(naive, 3)}
        results.append(r)
        print(f"{trace:>13}: {ups:8.1f} updates/s   plain loop {naive:6.2f} updates/s   "
              f"speed-up {ups / naive:6.0f}x", flush=True)
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps({"results": results}, indent=1))
        print(f"wrote {a.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
