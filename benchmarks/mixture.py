"""The online combination (gvf.mixture.Hedge) per step: a constant rate against AdaHedge's adaptive one, side
by side, at the shapes of the light-bump bank arms (12 GVFs, gamma 7/8 and 31/32, instantaneous form):
  safe  2 members (scratch, with-bank), a weight per GVF, complete returns (horizon "return": 35 and 146 steps);
  bank  21 members (the advisers), one weight for all GVFs, each GVF's timescale (8 and 32 steps).
Members' predictions and cumulants are random in [0, 1]; each repeat runs a fresh combination of each kind over the
same 3,000 steps (one real log), the kinds interleaved; the best repeat is reported (these machines drift 2-4x).

    python benchmarks/mixture.py [--steps N] [--repeats R] [--json PATH]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from gvf.mixture import Hedge  # noqa: E402

GAMMA = np.array([7 / 8, 31 / 32] * 6)
SHAPES = {"safe": dict(n_members=2, pools=np.arange(12), horizon="return", eta_fixed=30.0),
          "bank": dict(n_members=21, pools=np.zeros(12, int), horizon="timescale", eta_fixed=10.0)}


def run(shape: dict, eta, Y, C) -> float:
    """Steps per second of one fresh combination over the steps of Y (T, N, n), C (T, n)."""
    hd = Hedge(shape["n_members"], GAMMA, form="instantaneous", pools=shape["pools"], eta=eta,
               prior=None, horizon=shape["horizon"])
    t0 = time.perf_counter()
    hd.step(Y[0])
    for t in range(1, len(Y)):
        hd.step(Y[t], C[t])
    return (len(Y)) / (time.perf_counter() - t0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", type=Path, default=None, help="write the results here")
    a = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    out = {}
    for name, shape in SHAPES.items():
        Y = rng.uniform(0, 1, (a.steps, shape["n_members"], GAMMA.size))
        C = rng.uniform(0, 1, (a.steps, GAMMA.size))
        best = {"fixed": 0.0, "adaptive": 0.0}
        for _ in range(a.repeats):  # interleaved
            best["fixed"] = max(best["fixed"], run(shape, shape["eta_fixed"], Y, C))
            best["adaptive"] = max(best["adaptive"], run(shape, "adaptive", Y, C))
        out[name] = {"steps_per_s_fixed": best["fixed"], "steps_per_s_adaptive": best["adaptive"],
                     "us_per_step_fixed": 1e6 / best["fixed"], "us_per_step_adaptive": 1e6 / best["adaptive"]}
        print(f"{name:5s} ({shape['n_members']:2d} members): eta={shape['eta_fixed']:g} "
              f"{1e6 / best['fixed']:6.1f} us/step, adaptive {1e6 / best['adaptive']:6.1f} us/step "
              f"({best['fixed'] / best['adaptive']:.2f}x the constant rate's time), best of {a.repeats}")
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
