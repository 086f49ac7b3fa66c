"""The advisers' diagnostics in the transfer report (issue 16): what each cell's advice scored on the scored logs before
any learning -- the zero-shot NRMSE, the normalised TD error of the first seconds, the bank's settle time
(``transfer.sim2real.diagnostics`` logs them on every run with an adviser) -- read from the runs the report scores at
the LOO-selected values, per log and as a mean over logs that says how many logs it covers; never filled where a run
lacks one.  :mod:`transfer.report` builds the table, the files and the figure from these."""
from __future__ import annotations

import re

import numpy as np
import pandas as pd

from transfer.report import stats
from transfer.sim2real.arms import ARMS

__all__ = ["ZERO_SHOT", "SETTLE", "diagnostic_columns", "expected_diagnostics", "zero_shot_per_log", "zero_shot_cell",
           "diagnostic_text"]


#: The advisers' diagnostics before any learning (``transfer.sim2real.diagnostics``): the report's name of each, the
#: run metric it is read from (the TD error's window is in its name: ``adviser/td_error_<s>s``, default 5 s).
ZERO_SHOT = "zero_shot_nrmse"
SETTLE = "bank_settle_s"
_TD_ERROR = re.compile(r"^metrics\.adviser/td_error_(\d+(?:\.\d+)?)s$")


def diagnostic_columns(df: pd.DataFrame) -> dict:
    """{report name: runs-table column}: ``zero_shot_nrmse`` (``adviser/zero_shot_nrmse``, the mean over the GVFs of
    the advice's NRMSE on the scored log before any learning), ``td_error_<s>s`` (``adviser/td_error_<s>s``, one per
    window length the runs used; ``td_error_5s`` when no run has one) and ``bank_settle_s`` (``bank/settle_s``)."""
    td = sorted({m.group(1) for c in df.columns if (m := _TD_ERROR.match(c))}, key=float) or ["5"]
    return {ZERO_SHOT: "metrics.adviser/zero_shot_nrmse",
            **{f"td_error_{w}s": f"metrics.adviser/td_error_{w}s" for w in td},
            SETTLE: "metrics.bank/settle_s"}


def expected_diagnostics(arm: str, runs: pd.DataFrame, diag: dict) -> list:
    """The diagnostics a cell's runs should carry: the adviser's (zero-shot, TD error) for an arm with advisers, the
    bank's settle time for a bank arm; for an arm this code does not know, those its runs carry."""
    known = ARMS.get(arm)
    carried = [n for n, col in diag.items() if col in runs and runs[col].notna().any()]
    if known is None:
        return carried
    if not known.n_advisers:
        return []
    return [n for n in diag if n != SETTLE or known.bank or n in carried]


def zero_shot_per_log(s_loo: pd.DataFrame, r_loo: pd.DataFrame, by_id: pd.DataFrame, diag: dict, expected: list,
                       hps) -> list:
    """Per scored log of a cell (every one, whatever its LOO outcome): the diagnostics of the runs the report scores
    there at the LOO-selected values (their mean over those runs; missing -- NaN, with ``missing`` saying on how many
    runs -- unless every one of them has it: never filled), ``n_runs`` and the log's AUC ratio (NaN where unpaired).
    ``by_id``: the diagnostics' columns of the runs table, indexed by run id."""
    ratio = dict(zip(r_loo.real_log, r_loo.auc_ratio.astype(float)))
    out = []
    for _, s in s_loo.sort_values("real_log").iterrows():
        ids = list(s.run_ids) if s.status == stats.SCORED else []
        row = {"real_log": s.real_log, "status": s.status, **{h: stats.hp_value(s[h]) for h in hps}, "n_runs": len(ids)}
        missing = []
        for name in expected:
            col = diag[name]
            v = (by_id.loc[ids, col].to_numpy(dtype=float) if col in by_id else np.full(len(ids), np.nan))
            ok = np.isfinite(v)
            row[name] = float(v.mean()) if len(v) and ok.all() else np.nan
            if len(v) and not ok.all():
                missing.append(f"{name} on {int((~ok).sum())} of {len(v)} runs")
        row["missing"] = "; ".join(missing)
        row["auc_ratio_loo"] = ratio.get(s.real_log, np.nan)
        out.append(row)
    return out


def zero_shot_cell(per_log_zs: list, expected: list, diag: dict, n_logs: int) -> dict:
    """report.json's ``zero_shot`` of a cell: per diagnostic the plain mean over the logs that have it and their
    number (beside the cell's ``n_logs``), the metric each is read from, and the per-log rows."""
    mean, n = {}, {}
    for name in expected:
        vals = [r[name] for r in per_log_zs if np.isfinite(r[name])]
        mean[name] = float(np.mean(vals)) if vals else np.nan
        n[name] = len(vals)
    return {"mean": mean, "n_logs": n, "of_logs": n_logs, "metrics": {k: diag[k][len("metrics."):] for k in expected},
            "per_log": {r["real_log"]: {k: v for k, v in r.items() if k != "real_log"} for r in per_log_zs}}


def diagnostic_text(df: pd.DataFrame, doc: dict) -> tuple[pd.DataFrame, list]:
    """The headline table with the advisers' diagnostics as text columns (``zero-shot``, ``TD err <s> s``, ``settle
    s``): the mean over logs, ``(k of n logs)`` beside it where fewer than the cell's real logs have it, ``missing``
    where none has it, empty for a cell without advisers; and the names of the columns shown."""
    names = list(doc.get("diagnostics", {}))
    label = {n: "zero-shot" if n == ZERO_SHOT else "settle s" if n == SETTLE else f"TD err {n[9:-1]} s"
             for n in names}
    cells = doc.get("cells", {})
    shown = df.copy()
    used = []
    for n in names:
        text = []
        for _, r in df.iterrows():
            zs = cells.get(r.key, {}).get("zero_shot")
            if zs is None or n not in zs["mean"]:
                text.append("")
                continue
            k, of = zs["n_logs"][n], zs["of_logs"]
            m = zs["mean"][n]
            text.append("missing" if not k else f"{m:.3f}" + (f" ({k} of {of} logs)" if k < of else ""))
        if any(text):
            shown[label[n]] = text
            used.append(label[n])
    return shown, used
