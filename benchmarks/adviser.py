"""How long one light-bump adviser takes to learn its simulated session (``experiment=lightbump_transfer``: the
questions over the real GVFs' own features, the advisers' learner, one 180 s session of the nominal Create 2, about
12,000 steps): ``Topology.run`` learning the layer a chunk at a time (``Horde.learn_stream``, one numba kernel per
trace group) against the same run stepped one by one through ``OnlineRun.step`` and ``Horde.update`` (forced by
passing a callback), interleaved, best of ``--repeats``; the two must give the same predictions.

    python benchmarks/adviser.py [--repeats N] [--json PATH]

The bank of ``make run`` trains 21 such advisers (and the prediction objective of the calibration one per
candidate), so this is the learning part of a cold ``make run``.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from irobot.provenance import git_commit, machine_kind  # noqa: E402
from sim.config import compose  # noqa: E402
from transfer.config import adviser_plan, transfer_inputs  # noqa: E402
from transfer.sim2real.questions import question_table  # noqa: E402
from transfer.sim2real.simcache import simulate_cached  # noqa: E402
from transfer.sim2real.training import adviser_topology  # noqa: E402


def workload(cache_dir: Path):
    cfg = compose(["experiment=lightbump_transfer", "adviser=frozen", f"paths.root={cache_dir}"], config_name="config")
    inputs, plan = transfer_inputs(cfg), adviser_plan(cfg)
    session = dict(plan.sim, seed=0, duration_s=float(plan.duration_s), gui=False)
    table, _, _ = simulate_cached(session, cache_dir)
    learn, ranges = question_table(table, inputs.questions, inputs.features, "simulated session 0")
    return inputs, plan, learn, ranges


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        inputs, plan, learn, ranges = workload(Path(d))
    T = len(next(iter(learn.values())))
    topo = adviser_topology(inputs, plan, [learn], ranges)
    times = {"chunked": [], "step_by_step": []}
    preds = {}
    topo.run(learn)  # numba compiles (cached on disk after the first run)
    for _ in range(args.repeats):
        for name, cb in (("chunked", None), ("step_by_step", lambda t: None)):
            t0 = time.perf_counter()
            res = topo.run(learn, callback=cb, every=10 ** 9)
            times[name].append(time.perf_counter() - t0)
            preds[name] = res.predictions
    err = float(np.max(np.abs(preds["chunked"] - preds["step_by_step"])))
    best = {k: min(v) for k, v in times.items()}
    out = {"steps": T, "gvfs": len(topo.gvfs), "features": topo.specs[0].n_features,
           "active": topo.specs[0].n_active, "best_s": best, "speedup": best["step_by_step"] / best["chunked"],
           "max_abs_difference": err, "repeats": args.repeats, "date": datetime.now(timezone.utc).isoformat(),
           "commit": git_commit(), "machine": machine_kind()}
    print(f"adviser learning, {T} steps x {out['gvfs']} GVFs ({out['features']} features, {out['active']} active), "
          f"best of {args.repeats}: chunked {best['chunked']:.2f} s, step by step {best['step_by_step']:.2f} s "
          f"({out['speedup']:.1f}x); largest difference {err:.1e}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=1))
    return 0 if err < 1e-8 else 1


if __name__ == "__main__":
    sys.exit(main())
