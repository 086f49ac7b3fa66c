"""AutostepHorde throughput against the fixed-step Horde on the shape of the ``lightbump_transfer`` real-log topology.

12 GVFs (six light-bump signals x timescales 8 and 32 steps, instantaneous form, lambda = 0.9, float64) over the
features that conf/experiment/lightbump_transfer.yaml builds: a bias unit, the six signals tile coded on their own
(8 tiles, 4 tilings) and the five adjacent pairs coded jointly, no history: 1,837 features, 45 active per step.
The signals are smooth random walks in [0, 1] (throughput does not depend on their values).  Each repeat runs a
fresh learner of each kind over the same ``--steps`` steps (a real log is ~3,000), the kinds interleaved; the best
repeat is reported.  The first 100 steps of every run are untimed (warm-up).

    python benchmarks/autostep.py [--steps N] [--repeats R] [--json PATH]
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
from gvf.learners import AutostepHorde, Horde, gamma_from_steps  # noqa: E402

SIGNALS = ["light_bump_left_signal", "light_bump_front_left_signal", "light_bump_center_left_signal",
           "light_bump_center_right_signal", "light_bump_front_right_signal", "light_bump_right_signal"]
TIMESCALES = [8, 32]
WARMUP = 100


def workload(n_steps: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    x = np.cumsum(rng.normal(0, 0.02, size=(n_steps + 1, len(SIGNALS))), axis=0)
    x = np.abs(np.mod(x + 1.0, 2.0) - 1.0)  # reflected into [0, 1]
    spec = FeatureSpec([SignalRange(s, 0.0, 1.0, 8) for s in SIGNALS],
                       pairs=[(a, b) for a, b in zip(SIGNALS[:-1], SIGNALS[1:])], tilings=4, history=0)
    active = spec.encode_table({s: x[:, i] for i, s in enumerate(SIGNALS)})
    gamma = np.tile(gamma_from_steps(TIMESCALES), len(SIGNALS))
    cumulants = np.repeat(x, len(TIMESCALES), axis=1)  # GVF 2k + j predicts signal k at timescale j
    return spec, active, gamma, cumulants


def rate(make, active, cumulants, n_steps: int) -> float:
    learner = make()
    for t in range(WARMUP):
        learner.update(active[t], active[t + 1], cumulants[t + 1])
    t0 = time.perf_counter()
    for t in range(WARMUP, WARMUP + n_steps):
        learner.update(active[t], active[t + 1], cumulants[t + 1])
    return n_steps / (time.perf_counter() - t0)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=3000, help="timed steps per run (default 3000, one real log)")
    p.add_argument("--repeats", type=int, default=5, help="interleaved repeats; the best is reported (default 5)")
    p.add_argument("--json", type=Path, help="write the results here")
    a = p.parse_args(argv)
    spec, active, gamma, cumulants = workload(a.steps + WARMUP + 1)
    kw = dict(lam=0.9, alpha=0.1, form="instantaneous")
    kinds = {"fixed": lambda: Horde(spec.n_features, gamma, trace="accumulating", **kw),
             "autostep": lambda: AutostepHorde(spec.n_features, gamma, **kw)}
    print(f"workload: {gamma.size} GVFs, {spec.n_features} features, {spec.n_active} active/step, "
          f"{a.steps} timed steps x {a.repeats} repeats, cores visible {os.cpu_count()}", flush=True)
    runs = {k: [] for k in kinds}
    for r in range(a.repeats):
        for k, make in kinds.items():
            runs[k].append(rate(make, active, cumulants, a.steps))
        print(f"  repeat {r}: " + "   ".join(f"{k} {runs[k][-1]:9.1f}/s" for k in kinds), flush=True)
    best = {k: max(v) for k, v in runs.items()}
    per_log = {k: 3000 / best[k] for k in kinds}
    print(f"best of {a.repeats}: fixed Horde {best['fixed']:.1f} updates/s, AutostepHorde {best['autostep']:.1f} "
          f"updates/s ({best['fixed'] / best['autostep']:.1f}x slower); one 3,000-step log: "
          f"{per_log['fixed']:.2f} s vs {per_log['autostep']:.2f} s")
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps({"workload": {"n_gvf": int(gamma.size), "n_features": spec.n_features,
                                                   "n_active": spec.n_active, "steps": a.steps,
                                                   "repeats": a.repeats, "dtype": "float64", "trace": "accumulating"},
                                      "updates_per_s": {k: round(v, 1) for k, v in best.items()},
                                      "all_runs": {k: [round(x, 1) for x in v] for k, v in runs.items()},
                                      "slowdown": round(best["fixed"] / best["autostep"], 2)}, indent=1))
        print(f"wrote {a.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
