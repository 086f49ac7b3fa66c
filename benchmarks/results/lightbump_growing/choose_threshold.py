"""Issue 25, Deliver 3: the growing bank's trigger threshold per arm, selected on the validation scenes (set V): the
threshold whose mean AUC ratio (against `none` on the same log) over the sweep's logs is lowest, ties to the larger
threshold.  Writes {arm: {"explained": value, "mean_ratio": ..., "per_threshold": {...}}} to --out."""
from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np
from mlflow.tracking import MlflowClient


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--store", type=Path, required=True)
    ap.add_argument("--sweep", required=True)
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args(argv)
    client = MlflowClient(f"sqlite:///{a.store}")
    runs = [r for e in client.search_experiments() for r in client.search_runs(
        [e.experiment_id], f"tags.sweep = '{a.sweep}' and tags.stage = 'real' and attributes.status = 'FINISHED'",
        max_results=2000)]
    base = {r.data.tags["real_log"]: r.data.metrics["auc_nrmse_mean"] for r in runs if r.data.tags["arm"] == "none"}
    cells = defaultdict(dict)
    for r in runs:
        arm = r.data.tags["arm"]
        if arm == "none":
            continue
        thr = float(r.data.params["adviser.bank.grow.explained"])
        cells[(arm, thr)][r.data.tags["real_log"]] = r.data.metrics["auc_nrmse_mean"] / base[r.data.tags["real_log"]]
    out = {}
    for arm in sorted({k[0] for k in cells}):
        per = {thr: float(np.mean(list(v.values()))) for (a_, thr), v in sorted(cells.items()) if a_ == arm
               and set(v) == set(base)}
        best = min(per.values())
        chosen = max(t for t, m in per.items() if m == best)
        out[arm] = {"explained": chosen, "mean_ratio": best, "per_threshold": per, "logs": sorted(base)}
        print(f"{arm}: explained {chosen} (mean AUC ratio {best:.3f} on {len(base)} logs); "
              + ", ".join(f"{t}: {m:.3f}" for t, m in per.items()))
    a.out.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
