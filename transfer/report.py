"""Comparison report of a transfer sweep: ``python -m transfer.report EXPERIMENT_OR_SWEEP``.

Reads the ``stage=real`` runs of an MLflow experiment (or of one sweep, by its ``sweep`` tag), pairs every arm's run
with the ``none`` (from-scratch) run on the same real log and seed, and reports per arm:

* the paired ratio of learning-curve areas, AUC(arm) / AUC(none), each AUC the mean over the run's GVFs of
  ``auc_nrmse/<gvf>``; then the mean ratio over pairs with a 95 % Student-t interval (< 1: the arm learns faster);
* the final NRMSE (``nrmse/<gvf>``, second half of the log) the same way;
* how many runs finished and how many failed (a failed cell is shown as failed, never silently averaged away).

Writes ``runs/reports/<name>/report.csv``, ``report.md``, ``learning_curves.png`` (mean NRMSE per arm over pairs, with
95 % bands) and ``auc_ratios.png``; logs them, with the metrics ``transfer/auc_ratio/<arm>``,
``transfer/auc_ratio_ci_low/<arm>`` and ``transfer/auc_ratio_ci_high/<arm>``, to a summary run tagged ``stage=report``.
"""
from __future__ import annotations

import argparse
import logging
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pandas as pd

from .evaluation import mean_ci, paired_ratios
from .tracking import Tracker, resolve_uri

log = logging.getLogger(__name__)

__all__ = ["collect_runs", "build_report", "write_report", "main"]

BASELINE = "none"


def collect_runs(client, target: str) -> tuple[str, list]:
    """The experiment id and its ``stage=real`` runs, for an experiment name or a sweep tag."""
    exp = client.get_experiment_by_name(target)
    if exp is not None:
        ids, filters = [exp.experiment_id], ["tags.stage = 'real'"]
    else:  # a sweep: its own runs, and the runs it reused when resuming (tag `sweeps`)
        ids = [e.experiment_id for e in client.search_experiments()]
        filters = [f"tags.stage = 'real' and tags.sweep = '{target}'",
                   f"tags.stage = 'real' and tags.sweeps LIKE '%,{target},%'"]
    found = {}
    for eid in ids:
        for flt in filters:
            page = None
            while True:
                res = client.search_runs([eid], flt, max_results=1000, page_token=page)
                found.update({r.info.run_id: r for r in res})
                page = res.token
                if not page:
                    break
    if not found:
        raise SystemExit(f"transfer.report: no runs with tag stage=real in experiment or sweep '{target}'")
    return (exp.experiment_id if exp else ids[0]), _once_per_config(found.values())


def _once_per_config(runs) -> list:
    """Count each config once: per ``config_hash`` the latest FINISHED run, else the latest run (a failed cell)."""
    best = {}
    for r in sorted(runs, key=lambda r: r.info.start_time or 0):
        h = r.data.tags.get("config_hash", r.info.run_id)
        if h not in best or r.info.status == "FINISHED" or best[h].info.status != "FINISHED":
            best[h] = r
    return list(best.values())


def _mean_metric(run, prefix: str) -> float:
    vals = [v for k, v in run.data.metrics.items() if k.startswith(prefix)]
    return float(np.mean(vals)) if vals else float("nan")


def build_report(runs, client=None) -> tuple[pd.DataFrame, dict, dict]:
    """Rows per (setting, arm); metrics for MLflow; mean learning curves per arm (needs ``client``)."""
    cells = defaultdict(list)
    for r in runs:
        t = r.data.tags
        arm = t.get("arm", "?")
        # the baseline does not use the simulator: one cell per setting, whatever sim domain its job named
        dom = "" if arm == BASELINE else t.get("sim_domain", "")
        cells[(t.get("setting", "?"), arm, dom)].append(r)
    rows, metrics, curves, per_log = [], {}, {}, []
    # an arm run with several sim domains (a sim-real gap sweep) gets one cell, and one metric key, per domain
    domains_of = defaultdict(set)
    for s_, a, d in cells:
        domains_of[(s_, a)].add(d)
    for setting in sorted({s for s, _, _ in cells}):
        base = {(r.data.tags.get("real_log"), r.data.tags.get("seed")): r for r in cells.get((setting, BASELINE, ""), [])
                if r.info.status == "FINISHED"}
        keys = sorted({(a, d) for s, a, d in cells if s == setting}, key=lambda k: (k[0] != BASELINE, k))
        for arm, dom in keys:
            rs = cells[(setting, arm, dom)]
            ok = [r for r in rs if r.info.status == "FINISHED"]
            failed = [r for r in rs if r.info.status != "FINISHED"]
            mine = {(r.data.tags.get("real_log"), r.data.tags.get("seed")): r for r in ok}
            auc = paired_ratios({k: _mean_metric(r, "auc_nrmse/") for k, r in mine.items()},
                                {k: _mean_metric(r, "auc_nrmse/") for k, r in base.items()})
            fin = paired_ratios({k: _mean_metric(r, "nrmse/") for k, r in mine.items()},
                                {k: _mean_metric(r, "nrmse/") for k, r in base.items()})
            for real_log in sorted({k[0] for k in auc}, key=str):
                pl = [v for k, v in auc.items() if k[0] == real_log]
                pm, plo, phi = mean_ci(pl)
                per_log.append({"setting": setting, "arm": arm, "sim_domain": dom, "real_log": real_log,
                                "pairs": len(pl), "auc_ratio": pm, "auc_ratio_ci_low": plo, "auc_ratio_ci_high": phi})
            m, lo, hi = mean_ci(list(auc.values()))
            fm, flo, fhi = mean_ci(list(fin.values()))
            rows.append({"setting": setting, "arm": arm, "sim_domain": dom, "runs_finished": len(ok), "runs_failed": len(failed),
                         "pairs": len(auc), "auc_nrmse": np.mean([_mean_metric(r, "auc_nrmse/") for r in ok]) if ok else np.nan,
                         "nrmse_final": np.mean([_mean_metric(r, "nrmse/") for r in ok]) if ok else np.nan,
                         "auc_ratio": m, "auc_ratio_ci_low": lo, "auc_ratio_ci_high": hi,
                         "final_ratio": fm, "final_ratio_ci_low": flo, "final_ratio_ci_high": fhi,
                         "status": "ok" if not failed else f"{len(failed)} FAILED"})
            split = len(domains_of[(setting, arm)]) > 1
            key = arm if len({c[0] for c in cells}) == 1 else f"{setting}/{arm}"
            if split:
                key = f"{key}/{dom}"
            if arm != BASELINE and auc:
                metrics[f"transfer/auc_ratio/{key}"] = m
                if np.isfinite(lo):
                    metrics[f"transfer/auc_ratio_ci_low/{key}"] = lo
                    metrics[f"transfer/auc_ratio_ci_high/{key}"] = hi
            if client is not None and ok:
                curves[(setting, f"{arm} ({dom})" if split else arm)] = _mean_curves(client, ok)
    df = pd.DataFrame(rows)
    df.attrs["per_log"] = pd.DataFrame(per_log)  # the paired AUC ratios per real log: where the adviser helps
    return df, metrics, curves


def _mean_curves(client, runs):
    """Per run the learning curve averaged over its GVFs; returns (steps, per-run matrix)."""
    per_run = []
    for r in runs:
        keys = [k for k in r.data.metrics if k.startswith("nrmse/")]
        hs = [client.get_metric_history(r.info.run_id, "curve/" + k) for k in keys]
        hs = [sorted(h, key=lambda m: m.step) for h in hs if h]
        if not hs:
            continue
        n = min(len(h) for h in hs)
        steps = np.array([m.step for m in hs[0][:n]])
        per_run.append((steps, np.mean([[m.value for m in h[:n]] for h in hs], axis=0)))
    if not per_run:
        return None
    n = min(len(s) for s, _ in per_run)
    return per_run[0][0][:n], np.stack([y[:n] for _, y in per_run])


def _markdown(df: pd.DataFrame, cols=None) -> str:
    cols = cols or ["setting", "arm", "sim_domain", "runs_finished", "runs_failed", "pairs", "auc_nrmse", "nrmse_final",
                    "auc_ratio", "auc_ratio_ci_low", "auc_ratio_ci_high", "status"]
    head = "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n"

    def fmt(v):
        return f"{v:.3f}" if isinstance(v, float) and np.isfinite(v) else ("–" if isinstance(v, float) else str(v))

    return head + "".join("| " + " | ".join(fmt(r[c]) for c in cols) + " |\n" for _, r in df.iterrows())


def write_report(df, curves, out_dir: Path, title: str) -> list:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy import stats

    out_dir.mkdir(parents=True, exist_ok=True)
    files = [out_dir / "report.csv", out_dir / "report.md"]
    df.to_csv(files[0], index=False)
    files[1].write_text(f"# {title}\n\nAUC ratio = AUC(arm) / AUC(none) of the NRMSE learning curve, paired by real log "
                        f"and seed; mean and 95 % t-interval over pairs (< 1: faster than learning from scratch).\n\n"
                        + _markdown(df))
    per_log = df.attrs.get("per_log")
    if per_log is not None and len(per_log):
        files.append(out_dir / "per_log.csv")
        per_log.to_csv(files[-1], index=False)
        with open(files[1], "a") as fh:
            fh.write("\nPer real log (paired over seeds):\n\n" + _markdown(per_log[per_log.arm != BASELINE], list(per_log.columns)))
    curves = {k: c for k, c in (curves or {}).items() if c is not None}
    if curves:
        fig, ax = plt.subplots(figsize=(9, 4.5))
        for (setting, arm), c in sorted(curves.items()):
            steps, Y = c
            m = Y.mean(0)
            ax.plot(steps, m, lw=2, label=f"{setting}: {arm} (n={len(Y)})")
            if len(Y) > 1:
                half = stats.t.ppf(0.975, len(Y) - 1) * Y.std(0, ddof=1) / np.sqrt(len(Y))
                ax.fill_between(steps, m - half, m + half, alpha=0.2)
        ax.set_yscale("log")
        ax.set_xscale("log")  # learning speed lives in the first minutes
        ax.set_xlabel("step of the real log")
        ax.set_ylabel("NRMSE (mean over GVFs)")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
        ax.set_title(f"{title}: learning curves, mean and 95 % band over runs", fontsize=10)
        fig.tight_layout()
        files.append(out_dir / "learning_curves.png")
        fig.savefig(files[-1], dpi=110)
        plt.close(fig)
    sub = df[(df.arm != BASELINE) & df.auc_ratio.notna()]
    if len(sub):
        fig, ax = plt.subplots(figsize=(7, 0.6 * len(sub) + 1.5))
        y = np.arange(len(sub))
        lo = (sub.auc_ratio - sub.auc_ratio_ci_low).fillna(0).to_numpy()
        hi = (sub.auc_ratio_ci_high - sub.auc_ratio).fillna(0).to_numpy()
        ax.errorbar(sub.auc_ratio, y, xerr=[lo, hi], fmt="o", capsize=4)
        ax.axvline(1.0, color="k", ls="--", lw=1)
        ax.set_yticks(y, [f"{s}: {a}" + (f" @{d}" if d else "") for s, a, d in zip(sub.setting, sub.arm, sub.sim_domain)])
        ax.set_xlabel("AUC(arm) / AUC(none), paired; 95 % CI")
        ax.set_title(title, fontsize=10)
        fig.tight_layout()
        files.append(out_dir / "auc_ratios.png")
        fig.savefig(files[-1], dpi=110)
        plt.close(fig)
    return files


def report(target: str, tracking_uri: str = "sqlite:///runs/mlflow.db", out_root: Path = Path("runs/reports"),
           log_to_mlflow: bool = True) -> tuple[pd.DataFrame, dict, Path]:
    from mlflow.tracking import MlflowClient

    uri = resolve_uri(tracking_uri)
    client = MlflowClient(tracking_uri=uri)
    exp_id, runs = collect_runs(client, target)
    df, metrics, curves = build_report(runs, client)
    out_dir = Path(out_root) / target
    files = write_report(df, curves, out_dir, target)
    if log_to_mlflow:
        exp_name = client.get_experiment(exp_id).name
        tr = Tracker(uri, exp_name)
        with tr.run(f"report-{target}", tags={"stage": "report", "sweep": target}):
            tr.log_metrics(metrics)
            for f in files:
                tr.log_artifact(f, "report")
    return df, metrics, out_dir


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m transfer.report", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("target", help="an MLflow experiment name (e.g. create_transfer) or a sweep id (tag 'sweep')")
    p.add_argument("--tracking-uri", default="sqlite:///runs/mlflow.db")
    p.add_argument("--out", type=Path, default=Path("runs/reports"), help="reports go to OUT/TARGET/")
    p.add_argument("--no-log", action="store_true", help="do not log a summary run to MLflow")
    a = p.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    df, metrics, out_dir = report(a.target, a.tracking_uri, a.out, not a.no_log)
    pd.set_option("display.width", 160)
    print(df[["setting", "arm", "sim_domain", "runs_finished", "runs_failed", "pairs", "auc_nrmse", "nrmse_final", "auc_ratio",
              "auc_ratio_ci_low", "auc_ratio_ci_high", "status"]].to_string(index=False, float_format="%.3f"))
    print(f"\nreport: {out_dir}/report.md  (csv, plots beside it)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
