"""GTDHorde (off-policy GTD(lambda)) throughput against the Horde (on-policy TD(lambda)), side by side.

Two workloads, both float64, lambda = 0.9, accumulating traces:
  lightbump  the shape of the ``lightbump_transfer`` topology (benchmarks/autostep.py's workload: 12 GVFs, 1,837
             features, 45 active per step), 3,000 timed steps (one real log);
  nexting    the nexting robot's scale (benchmarks/horde.py's workload: 6,000 GVFs, 6,065 features, 457 active).
The GVFs are split between two target policies (alternate signals): "p" takes the behaviour's first action always
(rho = 2 or 0 under a coin-flip behaviour, so half the steps reset p's traces) and "q" takes it with probability
3/4 (rho = 1.5 or 0.5, never 0).  The behaviour's action is drawn per step.  Kinds: the Horde (no rho), GTD with
these rho, and GTD on-policy (rho = None), beta = 0.05.  Each repeat runs a fresh learner of each kind over the same
steps, the kinds interleaved; the best repeat is reported.  The first 100 steps of every run are untimed (warm-up:
JIT, first touch of the weight pages).

    python benchmarks/gtd.py [--steps N] [--nexting-steps N] [--repeats R] [--json PATH]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))
import autostep as lightbump_bench  # noqa: E402  (benchmarks/autostep.py: the lightbump workload)
import horde as nexting_bench  # noqa: E402  (benchmarks/horde.py: the nexting workload)

from gvf.learners import GTDHorde, Horde  # noqa: E402

WARMUP = 100
LAM, ALPHA, BETA = 0.9, 0.1, 0.05


def behaviour_rho(n_steps: int, n_gvf: int, seed: int = 1):
    """(rho per step and GVF, policy name per GVF): GVFs of even signals (pairs 2k, 2k+1 of the lightbump workload,
    blocks of 6 in nexting) ask about p, the others about q."""
    rng = np.random.default_rng(seed)
    first = rng.random(n_steps) < 0.5  # the behaviour took action 0
    rho_p = np.where(first, 2.0, 0.0)  # pi_p(0) = 1, mu(0) = 1/2
    rho_q = np.where(first, 1.5, 0.5)  # pi_q(0) = 3/4
    return rho_p, rho_q


def run(make, active, cumulants, rho, n_steps: int) -> float:
    """Updates per second over ``n_steps`` timed steps after WARMUP untimed ones."""
    learner = make()
    if rho is None:
        step = lambda t: learner.update(active[t], active[t + 1], cumulants[t + 1])  # noqa: E731
    else:
        step = lambda t: learner.update(active[t], active[t + 1], cumulants[t + 1], rho[t])  # noqa: E731
    for t in range(WARMUP):
        step(t)
    t0 = time.perf_counter()
    for t in range(WARMUP, WARMUP + n_steps):
        step(t)
    rate = n_steps / (time.perf_counter() - t0)
    del learner
    return rate


def _relative(horde_over_gtd: float) -> str:
    r = horde_over_gtd
    return f"GTD {r:.2f}x slower than the Horde" if r >= 1 else f"GTD {1 / r:.2f}x faster than the Horde"


def bench(name: str, spec, active, gamma, cumulants, block: int, n_steps: int, repeats: int) -> dict:
    n_gvf = gamma.size
    is_p = (np.arange(n_gvf) // block) % 2 == 0
    policies = ["p" if x else "q" for x in is_p]
    rho_p, rho_q = behaviour_rho(WARMUP + n_steps + 1, n_gvf)
    rho = np.where(is_p[None, :], rho_p[:, None], rho_q[:, None])
    nf = spec.n_features
    kinds = {
        "horde": (lambda: Horde(nf, gamma, LAM, ALPHA, trace="accumulating"), None),
        "gtd": (lambda: GTDHorde(nf, gamma, LAM, ALPHA, BETA, policies=policies), rho),
        "gtd_on_policy": (lambda: GTDHorde(nf, gamma, LAM, ALPHA, BETA, policies=policies), None),
    }
    print(f"{name}: {n_gvf} GVFs, {nf} features, {spec.n_active} active/step, {n_steps} timed steps x {repeats} "
          f"repeats; rho = 0 on {np.mean(rho_p == 0):.0%} of the steps for policy p", flush=True)
    runs = {k: [] for k in kinds}
    for r in range(repeats):
        for k, (make, rr) in kinds.items():
            runs[k].append(run(make, active, cumulants, rr, n_steps))
        print(f"  repeat {r}: " + "   ".join(f"{k} {runs[k][-1]:9.1f}/s" for k in kinds), flush=True)
    best = {k: max(v) for k, v in runs.items()}
    ratio = best["horde"] / best["gtd"]
    print(f"  best of {repeats}: Horde {best['horde']:.1f} updates/s, GTD {best['gtd']:.1f} updates/s "
          f"({_relative(ratio)}); on-policy GTD {best['gtd_on_policy']:.1f} updates/s "
          f"({_relative(best['horde'] / best['gtd_on_policy'])})", flush=True)
    return {"workload": name, "n_gvf": int(n_gvf), "n_features": nf, "n_active": spec.n_active, "steps": n_steps,
            "repeats": repeats, "dtype": "float64", "lam": LAM, "beta": BETA,
            "updates_per_s": {k: round(v, 1) for k, v in best.items()},
            "all_runs": {k: [round(x, 1) for x in v] for k, v in runs.items()},
            "slowdown": round(ratio, 2), "slowdown_on_policy": round(best["horde"] / best["gtd_on_policy"], 2)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=3000, help="timed steps of the lightbump workload (default 3000)")
    p.add_argument("--nexting-steps", type=int, default=200, help="timed steps of the nexting workload (default 200)")
    p.add_argument("--repeats", type=int, default=3, help="interleaved repeats; the best is reported (default 3)")
    p.add_argument("--json", type=Path, help="write the results here")
    a = p.parse_args(argv)
    print(f"cores visible {os.cpu_count()}", flush=True)
    results = []
    spec, active, gamma, cumulants = lightbump_bench.workload(a.steps + WARMUP + 1)
    results.append(bench("lightbump", spec, active, gamma, cumulants, 2, a.steps, a.repeats))
    spec, active, gamma, cumulants = nexting_bench.workload(a.nexting_steps + WARMUP + 1)
    results.append(bench("nexting", spec, active, gamma, cumulants, nexting_bench.N_TIMESCALES, a.nexting_steps,
                         a.repeats))
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps({"results": results}, indent=1))
        print(f"wrote {a.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
