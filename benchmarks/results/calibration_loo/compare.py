"""Issue 25, Deliver 2: the bank trained in each fold's calibrated robot against the bank on the nominal robot, on
the held-out log: zero-shot NRMSE of the bank's advice (``adviser/zero_shot_nrmse``) and AUC ratio against learning
from scratch at the same step size (``auc_nrmse_mean`` / none's), per log; written as a markdown table.

    python benchmarks/results/calibration_loo/compare.py --store runs/c25/mlflow.db \
        --out benchmarks/results/calibration_loo/bank.md
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from mlflow.tracking import MlflowClient

from irobot.provenance import machine_kind


def _runs(client: MlflowClient, sweep: str) -> dict:
    out = {}
    for exp in client.search_experiments():
        for r in client.search_runs([exp.experiment_id], f"tags.sweep = '{sweep}' and tags.stage = 'real' "
                                    "and attributes.status = 'FINISHED'", max_results=1000):
            if r.data.tags.get("selection_for"):
                continue
            out[(r.data.tags["arm"], r.data.tags["real_log"])] = r
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--store", type=Path, required=True, help="the sweeps' MLflow sqlite store")
    ap.add_argument("--nominal", default="c25-nominal")
    ap.add_argument("--calibrated", default="c25-calibrated")
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args(argv)
    client = MlflowClient(f"sqlite:///{a.store}")
    nom, cal = _runs(client, a.nominal), _runs(client, a.calibrated)
    logs = sorted({lg for arm, lg in nom if arm == "bank"} | {lg for arm, lg in cal if arm == "bank"})
    rows, zs_n, zs_c, ar_n, ar_c, commits = [], [], [], [], [], set()
    for lg in logs:
        n, c, z = nom.get(("bank", lg)), cal.get(("bank", lg)), nom.get(("none", lg))
        if n is None or c is None or z is None:
            rows.append(f"| {lg} | (missing: {'nominal ' if n is None else ''}{'calibrated ' if c is None else ''}"
                        f"{'none' if z is None else ''}) | | | | |")
            continue
        commits |= {r.data.tags.get("git_commit", "?")[:7] for r in (n, c, z)}
        zn, zc = n.data.metrics["adviser/zero_shot_nrmse"], c.data.metrics["adviser/zero_shot_nrmse"]
        base = z.data.metrics["auc_nrmse_mean"]
        rn, rc = n.data.metrics["auc_nrmse_mean"] / base, c.data.metrics["auc_nrmse_mean"] / base
        zs_n.append(zn), zs_c.append(zc), ar_n.append(rn), ar_c.append(rc)
        rows.append(f"| {lg} | {zn:.3f} | {zc:.3f} | {'calibrated' if zc < zn else 'nominal'} | {rn:.3f} | {rc:.3f} |")
    wins = sum(c < n for n, c in zip(zs_n, zs_c))
    lines = [f"# The bank on the LOO-calibrated robot against the bank on the nominal robot",
             "",
             f"*Runs at commit(s) {', '.join(sorted(commits))}; {machine_kind()}. Sweeps `{a.nominal}` (none, bank on "
             f"the nominal robot) and `{a.calibrated}` (bank on each held-out log's calibrated robot), α = 0.3 "
             "fixed for both (the step size leave-one-log-out selected for `bank` and `none` in every fold of the "
             "grid-selected headline; the calibrated bank's α is not nested-selected).*",
             "",
             "| held-out log | zero-shot, nominal | zero-shot, calibrated | better | AUC ratio, nominal | AUC ratio, "
             "calibrated |",
             "|---|---|---|---|---|---|", *rows]
    if zs_n:
        lines += [f"| **mean** | **{np.mean(zs_n):.3f}** | **{np.mean(zs_c):.3f}** | calibrated better on {wins} of "
                  f"{len(zs_n)} | **{np.mean(ar_n):.3f}** | **{np.mean(ar_c):.3f}** |"]
    a.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
