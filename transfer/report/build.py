"""The comparison built from the runs table: the cells (arm, learner, setting, domain), each arm's hyperparameters
chosen by each rule, the ratios per log against from scratch, the transfer metrics, the status of every log
(:func:`build_report`)."""
from __future__ import annotations

import logging
import re

import numpy as np
import pandas as pd

from transfer.report import protocol, stats
from transfer.report.diagnostics import diagnostic_columns
from transfer.report.diagnostics import expected_diagnostics as _expected_diagnostics
from transfer.report.diagnostics import zero_shot_cell as _zero_shot_cell
from transfer.report.diagnostics import zero_shot_per_log as _zero_shot_per_log
from transfer.report.query import CELL_COLS, latest_per_point
from transfer.sim2real.arms import BASELINE

log = logging.getLogger(__name__)

__all__ = ["build_report", "with_scores", "cell_key", "Curves"]


def _mean_of(df: pd.DataFrame, prefix: str) -> pd.Series:
    cols = [c for c in df.columns if c.startswith(prefix)]
    return df[cols].mean(axis=1) if cols else pd.Series(np.nan, index=df.index)


def with_scores(df: pd.DataFrame) -> pd.DataFrame:
    """Add per run ``auc`` (mean of ``auc_nrmse/<gvf>``), ``final`` (of ``nrmse/<gvf>``), ``jumpstart`` (of
    ``jumpstart_nrmse/<gvf>``), ``dt`` (s per step), ``learner`` (step-size rule), ``log_role`` and the
    hyperparameters (``stats.HYPERPARAMETERS``: numbers, texts, None where a run did not record one; a list setting
    as its text, :func:`list_setting`)."""
    out = df.assign(auc=_mean_of(df, "metrics.auc_nrmse/"), final=_mean_of(df, "metrics.nrmse/"),
                    jumpstart=_mean_of(df, "metrics.jumpstart_nrmse/"),
                    dt=df["metrics.real/dt_s"] if "metrics.real/dt_s" in df else np.nan)
    out["learner"] = (df["params.learner.step_size"] if "params.learner.step_size" in df else pd.Series(
        "fixed", index=df.index)).fillna("fixed").astype(str)
    out["log_role"] = (df["log_role"] if "log_role" in df else pd.Series("real", index=df.index)).fillna(
        "real").replace("", "real").astype(str)
    for h in stats.HYPERPARAMETERS:
        col = f"params.{h}"
        if h in stats.LIST_SETTINGS:
            out[h] = list_setting(df, h)
        elif col in df:
            num = pd.to_numeric(df[col], errors="coerce")
            # a number column stays numeric (NaN: not recorded); one with texts (eta = adaptive) is kept as values
            out[h] = num if num.notna().sum() == df[col].notna().sum() else pd.Series(
                [stats.hp_value(x) for x in df[col]], index=df.index, dtype=object)
        else:
            out[h] = np.nan
    return out


def list_setting(df: pd.DataFrame, setting: str) -> pd.Series:
    """A list setting of each run as one text, from its flattened params (``params.adviser.bank.also.0.arena`` ...):
    its items in order, each its values in key order (``key=value`` for a dotted setting) joined by ``·``, items by
    ``; `` -- ``box_room·spin_constant; box_room·wander; wander``; ``none`` for an empty list (logged as ``[]``);
    None where a run recorded neither (the arm ``none`` logs no adviser settings)."""
    prefix, whole = f"params.{setting}.", f"params.{setting}"
    cols = [c for c in df.columns if c.startswith(prefix)]
    parsed = [(c, c[len(prefix):].split(".", 1)) for c in cols]
    items = sorted({int(i) for _, (i, *_) in parsed if i.isdigit()})

    def text(row):
        out = []
        for i in items:
            kv = sorted((rest[0] if rest else "", row[c]) for c, (j, *rest) in parsed
                        if j == str(i) and stats.has_value(row[c]))
            if kv:
                out.append("·".join(str(v) if k in ("arena", "behaviour", "") else f"{k}={v}" for k, v in kv))
        if out:
            return "; ".join(out)
        v = row.get(whole)
        return None if not stats.has_value(v) else "none" if str(v).strip() in ("[]", "") else str(v)
    cols += [whole] if whole in df else []
    return pd.Series([text(r) for _, r in df[cols].iterrows()] if cols else None, index=df.index, dtype=object)


def cell_key(arm: str, learner: str, setting: str, domain: str, n_settings: int, split: bool) -> str:
    """The metric-key name of a cell: ``<arm>`` (``<arm>_<learner>`` for an adaptive step size), prefixed by the
    setting when the report has several, suffixed by the sim domain in a sim-real gap sweep."""
    key = arm if learner == "fixed" else f"{arm}_{learner}"
    key = key if n_settings == 1 else f"{setting}/{key}"
    key = f"{key}/{domain}" if split else key
    return re.sub(r"[^\w.\- /:]", "_", key)  # the characters MLflow allows in a metric name


def _hp_text(sel: pd.DataFrame, hps) -> str:
    """The selected values of a cell over its logs (``alpha=0.1..0.3``, ``eta=10|adaptive``); "–" where nothing was
    selected."""
    if hps and not any(stats.has_value(x) for h in hps for x in sel[h]):
        return "–"
    parts = []
    for h in hps:
        v = sorted({stats.hp_value(x) for x in sel[h]} - {None}, key=lambda x: stats._order((x,)))
        name = stats.hp_name(h)
        if len(v) > 1 and all(isinstance(x, float) for x in v):
            parts.append(f"{name}={v[0]:g}..{v[-1]:g}")
        else:
            fmt = _n_items if h in stats.LIST_SETTINGS else stats.hp_fmt
            parts.append(f"{name}={'|'.join(map(fmt, v))}" if v else f"{name}=?")
    return ", ".join(parts) or "(nothing swept)"


def _n_items(text: str) -> str:
    """A list setting's value (``list_setting``) by its number of items; its text is in report.json's "selected"."""
    return text if text == "none" else str(len(text.split("; ")))


class Curves:
    """``curve/nrmse_mean`` of runs (their learning curve averaged over GVFs), fetched once per run."""

    def __init__(self, client):
        self.client = client
        self._cache = {}

    def of_run(self, run_id: str):
        if run_id not in self._cache:
            h = sorted(self.client.get_metric_history(run_id, "curve/nrmse_mean"), key=lambda m: m.step)
            self._cache[run_id] = (np.array([m.step for m in h]), np.array([m.value for m in h]))
        return self._cache[run_id]

    def mean(self, run_ids):
        """The seed-mean curve of runs on one log, over the steps they all have: (steps, values) or None."""
        got = [self.of_run(r) for r in run_ids]
        got = [g for g in got if g[0].size]
        if not got:
            return None
        common = sorted(set.intersection(*(set(s.tolist()) for s, _ in got)))
        ys = [np.asarray([dict(zip(s.tolist(), y))[c] for c in common]) for s, y in got]
        return np.asarray(common), np.mean(ys, axis=0)


def build_report(runs: pd.DataFrame, client=None, smooth_s: float = stats.SMOOTH_S) -> tuple[pd.DataFrame, dict, dict]:
    """The comparison under the fair protocol (``transfer.report.stats``): a row per cell (setting, arm, sim domain,
    learner), the MLflow metrics, and the report document (report.json; its curves and sensitivity data for the
    plots).  ``client`` (an MlflowClient) is needed for the learning curves and the time to threshold."""
    df = with_scores(runs)
    hps = stats.swept(df)
    df, superseded = latest_per_point(df, hps)
    pl = stats.per_log(df, hps)
    safety = stats.safety_choices(pl, hps)  # the safety settings' worst case on the validation scenes, per cell
    sel = {rule: stats.select(pl, hps, rule, safety) for rule in stats.RULES}
    rat = {rule: stats.ratios(sel[rule]) for rule in stats.RULES}
    unpaired_all = {rule: stats.ratios(sel[rule], keep_unpaired=True) for rule in stats.RULES}
    curves = Curves(client) if client is not None else None
    dt = df.groupby("real_log")["dt"].median().to_dict()
    state = df.status.map(stats.run_state)
    counts = df.assign(_fin=state == "finished", _fail=state == "failed", _run=state == "running",
                       _rerun=(state != "finished") & (df.get("older_finished", 0) > 0)).groupby(CELL_COLS).agg(
        runs_finished=("_fin", "sum"), runs_failed=("_fail", "sum"), runs_running=("_run", "sum"),
        reruns_not_finished=("_rerun", "sum"))
    versions = {str(k): int(v) for k, v in df.code_version.value_counts().items()} if "code_version" in df else {}
    warnings = []
    if superseded:
        warnings.append(superseded)
        log.warning("%s", warnings[-1])
    if len(versions) > 1:
        warnings.append(f"the counted runs come from {len(versions)} code versions: "
                        + ", ".join(f"{v} ({n} runs)" for v, n in versions.items()))
        log.warning("%s", warnings[-1])
    n_settings = df.setting.nunique()
    domains = df[df.arm != BASELINE].groupby(["setting", "arm"]).sim_domain.nunique().to_dict()
    # how each arm's settings were chosen (transfer.report.protocol): by the rule, or fixed; flag the unselected
    # settings a cell's runs differ in
    chosen = protocol.chosen_on(df, hps, CELL_COLS, safety=safety)
    for row in chosen:
        row["key"] = cell_key(row["arm"], row["learner"], row["setting"], row["sim_domain"], n_settings,
                              domains.get((row["setting"], row["arm"]), 1) > 1)
        w = _safety_warning(row["key"], safety.get(tuple(row[c] for c in CELL_COLS)))
        if w:
            warnings.append(w)
            log.warning("%s", w)
    selected_in = {r["key"]: [h for h in hps if h in r["selected"]] for r in chosen}  # what the rule chose per cell
    for w in protocol.differences(chosen, lambda r: r["key"]):
        warnings.append(w)
        log.warning("%s", w)
    diag = diagnostic_columns(df)
    run_diag = df.set_index("run_id")[[c for c in diag.values() if c in df]]  # narrow: the runs table is wide
    zero_shot_rows = []
    rows, metrics = [], {}
    doc = {"swept": hps, "rules": RULE_TEXT, "outcomes": OUTCOME_TEXT, "code_versions": versions,
           "warnings": warnings, "cells": {}, "curves": {}, "sensitivity": {},
           "chosen_on": {r["key"]: {k: r[k] for k in ("selected", "fixed", "unselected_varying")} for r in chosen}}
    for cell, c in counts.iterrows():
        setting, arm, dom, learner = cell
        key = cell_key(arm, learner, setting, dom, n_settings, domains.get((setting, arm), 1) > 1)
        hs = selected_in.get(key, hps)  # the settings the rule chose in this cell (not the bank's eta for none)
        s_loo = _of(sel["loo"], cell)
        s_loo_ok = s_loo[s_loo.status == stats.SCORED]
        cell_pl = _of(pl, cell)
        real_pl = cell_pl[(cell_pl.log_role == "real") & (cell_pl.selection_for == "")]
        is_base = arm == BASELINE and learner == "fixed"
        row = {"setting": setting, "arm": arm, "sim_domain": dom, "learner": learner, "key": key,
               "runs_finished": int(c.runs_finished), "runs_failed": int(c.runs_failed),
               "runs_running": int(c.runs_running),
               "n_logs": int(real_pl.real_log.nunique()), "n_seeds": int(real_pl.n_seeds.max()) if len(real_pl) else 0,
               "seeds_vary": bool(real_pl.seeds_vary.any()), "selected_loo": _hp_text(s_loo, hs),
               "auc_nrmse": float(s_loo_ok.auc.mean()) if len(s_loo_ok) else np.nan,
               "nrmse_final": float(s_loo_ok.final.mean()) if len(s_loo_ok) else np.nan}
        entry = {"key": key, **{k: row[k] for k in ("setting", "arm", "sim_domain", "learner", "n_logs", "n_seeds",
                                                     "seeds_vary", "runs_finished", "runs_failed", "runs_running")},
                 "calibration_mode": sorted(set(_of(df, cell).calibration_mode)) if "calibration_mode" in df else
                 ["none"], "nested_selection": bool(cell_pl.nested_needed.any()),
                 "per_log": _per_log_doc(real_pl, hps, pl, cell), "selected": {}, "log_status": {}, "runs_used": {},
                 "n_logs_scored": {}, "ratios": {}, "transfer_metrics": {}}
        if cell in safety:
            entry["safety"] = safety[cell]
        nested_pl = cell_pl[cell_pl.selection_for != ""]
        if len(nested_pl):
            entry["per_log_selection"] = {a: _per_log_doc(g, hps, None, cell)
                                          for a, g in nested_pl.groupby("selection_for")}
        for rule in stats.RULES:
            s = _of(sel[rule], cell)
            entry["selected"][rule] = {r.real_log: {h: stats.hp_value(r[h]) for h in hs} for _, r in s.iterrows()
                                       if all(stats.has_value(r[h]) for h in hs) and r.status != stats.NOT_APPLICABLE}
            entry["log_status"][rule] = {r.real_log: {"status": r.status, "detail": r.detail} for _, r in s.iterrows()}
            entry["runs_used"][rule] = {r.real_log: {"scored": list(r.scored_ids), "selection": list(r.selection_ids)}
                                        for _, r in s.iterrows()}
            entry["n_logs_scored"][rule] = int((s.status == stats.SCORED).sum())
            if is_base:
                row[f"n_logs_{rule}"] = entry["n_logs_scored"][rule]
                continue
            r = _of(rat[rule], cell)
            row[f"n_logs_{rule}"] = len(r)
            if not len(r):
                continue
            iv = stats.interval(r.auc_ratio)
            unpaired = _of(unpaired_all[rule], cell)
            unpaired = unpaired[unpaired.auc_ratio.isna()]
            entry["ratios"][rule] = {**iv, "per_log": dict(zip(r.real_log, r.auc_ratio.astype(float))),
                                     "not_paired": {u.real_log: {"status": u.status, "status_base": u.status_base}
                                                    for _, u in unpaired.iterrows()}}
            row.update({f"auc_ratio_{rule}": iv["mean"], f"auc_ratio_{rule}_ci_low": iv["ci_low"],
                        f"auc_ratio_{rule}_ci_high": iv["ci_high"]})
            if rule == "loo":
                row.update({"auc_ratio_boot_low": iv["boot_low"], "auc_ratio_boot_high": iv["boot_high"]})
            metrics[f"transfer/auc_ratio_{rule}/{key}"] = iv["mean"]
            for b in ("ci_low", "ci_high"):
                if np.isfinite(iv[b]):
                    metrics[f"transfer/auc_ratio_{rule}_{b}/{key}"] = iv[b]
        r = _of(rat["loo"], cell)
        if len(r):
            tm = _transfer_metrics(r, curves, dt, smooth_s)
            entry["transfer_metrics"] = tm
            for m in ("jumpstart", "asymptotic", "total", "transfer_ratio", "time_to_threshold_s", "robot_time_saved"):
                if m in tm and np.isfinite(tm[m]["mean"]):
                    metrics[f"transfer/{m}/{key}"] = tm[m]["mean"]
                    row[m] = tm[m]["mean"]
            if "robot_time_saved" in tm:
                row["time_base_s"] = tm["time_to_threshold_base_s"]["mean"]
                row["saving_bound"] = tm["robot_time_saved"]["bound"]
                entry["sentence"] = row["sentence"] = _sentence(row, tm, hs)
            metrics[f"transfer/auc_ratio/{key}"] = row["auc_ratio_loo"]  # the headline, as before: LOO
        row["status"] = entry["status"] = _status(c, {rule: _of(sel[rule], cell) for rule in stats.RULES})
        expected = [] if is_base else _expected_diagnostics(arm, _of(df, cell), diag)
        if expected:
            per_log_zs = _zero_shot_per_log(s_loo, _of(rat["loo"], cell), run_diag, diag, expected, hps)
            entry["zero_shot"] = _zero_shot_cell(per_log_zs, expected, diag, row["n_logs"])
            for name, z in entry["zero_shot"]["mean"].items():
                row[name] = z
                row[f"n_logs_{name}"] = entry["zero_shot"]["n_logs"][name]
                if np.isfinite(z):
                    metrics[f"transfer/{name}/{key}"] = z
            zero_shot_rows += [{"key": key, **dict(zip(CELL_COLS, cell)), **r} for r in per_log_zs]
        rows.append(row)
        doc["cells"][key] = entry
        if curves is not None and len(s_loo_ok):
            mc = [curves.mean(ids) for ids in s_loo_ok.run_ids]
            mc = [m for m in mc if m is not None]
            if mc:
                n = min(len(m[0]) for m in mc)
                doc["curves"][key] = (mc[0][0][:n], np.stack([m[1][:n] for m in mc]))
        if "learner.alpha" in hps:
            doc["sensitivity"][key] = _sensitivity(real_pl, hps)
    table = pd.DataFrame(rows)
    order = table.arm.ne(BASELINE).astype(int).astype(str) + table.arm + table.learner + table.sim_domain
    table = table.iloc[np.argsort(order.to_numpy(), kind="stable")].reset_index(drop=True)
    for col in TABLE_COLS + [c for name in diag for c in (name, f"n_logs_{name}")]:
        if col not in table:
            table[col] = np.nan
    table.attrs["doc"] = doc
    table.attrs["per_log"] = _per_log_table(unpaired_all["loo"])
    table.attrs["not_scored"] = _not_scored(sel, table)
    table.attrs["incomplete"] = _incomplete(pl, hps)
    table.attrs["zero_shot"] = _zero_shot_table(zero_shot_rows, diag, hps)
    doc["diagnostics"] = {name: col[len("metrics."):] for name, col in diag.items()}
    return table, metrics, doc


def _safety_warning(key: str, choice: dict | None) -> str:
    """The warning for a cell whose safety settings were not chosen on validation scenes (``stats.safety_choice``):
    the rules then select them on the scored logs, which the bank covers ("" when chosen, or none varies)."""
    if not choice or not choice["settings"] or choice["status"] == stats.CHOSEN:
        return ""
    names = " and ".join(choice["settings"])
    what = "is a safety setting" if len(choice["settings"]) == 1 else "are safety settings"
    return f"{names} {what}, selected here on logs the bank covers ({choice['status']}) in {key}"


def _zero_shot_table(rows: list, diag: dict, hps) -> pd.DataFrame:
    cols = ["key"] + CELL_COLS + ["real_log", "status"] + list(hps) + ["n_runs"] + list(diag) + ["missing",
                                                                                                  "auc_ratio_loo"]
    return pd.DataFrame(rows, columns=cols)


TABLE_COLS = ["setting", "arm", "sim_domain", "learner", "runs_finished", "runs_failed", "runs_running", "n_logs",
              "n_seeds", "seeds_vary", "selected_loo", "auc_nrmse", "nrmse_final", "auc_ratio_loo",
              "auc_ratio_loo_ci_low", "auc_ratio_loo_ci_high", "auc_ratio_boot_low", "auc_ratio_boot_high",
              "n_logs_loo", "auc_ratio_sim", "n_logs_sim", "auc_ratio_oracle", "n_logs_oracle", "jumpstart",
              "asymptotic", "time_to_threshold_s", "time_base_s", "robot_time_saved", "saving_bound", "status"]
RULE_TEXT = {"loo": "each arm's hyperparameters chosen on the other real logs (leave one log out): the headline",
             "sim": "chosen on simulated sessions (log_role=sim), before any real data",
             "oracle": "chosen on the scored log itself (optimistic)"}
OUTCOME_TEXT = {
    stats.SCORED: "scored at the selected values (every seed of that configuration FINISHED on the log)",
    stats.FAILED: "not scored: a run of the selected configuration FAILED (or was KILLED) on the log, or no "
                  "configuration completed on every log the rule chooses on because runs failed",
    stats.RUNNING: "not scored yet: a run it needs is still RUNNING (not counted as a result)",
    stats.MISSING: "not scored: never run (the cell has no run on the log, or the selected configuration was never "
                   "run there)",
    stats.LEAKY: "not scored: a leave-one-out calibrated cell without the nested selection runs for the log "
                 f"({stats.NESTED_FIX})",
    stats.NOT_APPLICABLE: "the rule cannot choose here (loo with a single real log; sim without simulated logs)"}


def _status(c, sel_of: dict) -> str:
    """The status column: failed / running runs, reruns that did not finish, then per rule the logs not scored."""
    parts = []
    if c.runs_failed:
        parts.append(f"{int(c.runs_failed)} FAILED")
    if c.runs_running:
        parts.append(f"{int(c.runs_running)} RUNNING")
    if c.reruns_not_finished:
        parts.append(f"{int(c.reruns_not_finished)} of them reruns of a config that had FINISHED before")
    leaky = False
    for rule, s in sel_of.items():
        bad = s[~s.status.isin([stats.SCORED, stats.NOT_APPLICABLE])]
        if len(bad):
            parts.append(f"{rule}: " + ", ".join(f"{st} on {', '.join(sorted(g.real_log))}"
                                                 for st, g in bad.groupby("status")))
            leaky |= bool((bad.status == stats.LEAKY).any())
    if leaky:
        parts.append(stats.NESTED_FIX)
    return "; ".join(parts) or "ok"


def _of(df: pd.DataFrame, cell) -> pd.DataFrame:
    m = np.ones(len(df), dtype=bool)
    for c, v in zip(CELL_COLS, cell):
        m &= (df[c] == v).to_numpy()
    return df[m]


def _per_log_doc(real_pl, hps, pl, cell) -> dict:
    """Per log: the AUC at each hyperparameter value (its mean over the finished seeds), how many seeds finished,
    failed and are running, and (``pl`` given) the ratio to the baseline at the same values when both are complete."""
    base = None if pl is None else pl[(pl.arm == BASELINE) & (pl.learner == "fixed") & (pl.setting == cell[0])
                                      & (pl.log_role == "real") & (pl.selection_for == "")]
    out = {}
    for log, g in real_pl.groupby("real_log"):
        items = []
        for _, r in g.iterrows():
            ratio = None
            if base is not None:
                b = base[(base.real_log == log)]
                for h in hps:
                    b = b[np.array([stats.same_value(x, r[h]) for x in b[h]], dtype=bool)]
                ratio = float(r.auc / b.auc.iloc[0]) if (len(b) and b.complete.iloc[0] and r.complete
                                                         and b.auc.iloc[0] > 0) else None
            items.append({**{h: stats.hp_value(r[h]) for h in hps}, "auc": float(r.auc), "final": float(r.final),
                          "n_seeds": int(r.n_seeds), "n_failed": int(r.n_failed), "n_running": int(r.n_running),
                          "status": r.status, "seeds_vary": bool(r.seeds_vary), "ratio": ratio})
        out[log] = items
    return out


def _transfer_metrics(r: pd.DataFrame, curves, dt, smooth_s: float = stats.SMOOTH_S) -> dict:
    """Taylor & Stone's metrics per arm against the baseline, paired per log at the LOO-selected values; the time to
    threshold with its censoring on both sides (``stats.robot_time_saved``)."""
    tm = {"jumpstart": stats.interval(r.jumpstart_gain), "asymptotic": stats.interval(r.asymptotic_gain),
          "total": stats.interval(r.auc), "transfer_ratio": stats.interval(r.auc_ratio)}
    if curves is None:
        return tm
    t_arm, t_base, ok_arm, ok_base, logs = [], [], [], [], []
    for _, x in r.iterrows():
        a, b = curves.mean(x.run_ids), curves.mean(x.run_ids_base)
        step_s = dt.get(x.real_log, np.nan)
        if a is None or b is None or not np.isfinite(step_s):
            continue
        ta_s, tb_s = (a[0] + 1) * step_s, (b[0] + 1) * step_s
        threshold = stats.final_level(tb_s, b[1], smooth_s)
        ta, ok_a = stats.time_to_threshold(ta_s, a[1], threshold, smooth_s=smooth_s)
        tb, ok_b = stats.time_to_threshold(tb_s, b[1], threshold, smooth_s=smooth_s)
        t_arm.append(ta)
        t_base.append(tb)
        ok_arm.append(ok_a)
        ok_base.append(ok_b)
        logs.append(x.real_log)
    if t_arm:
        tm["time_to_threshold_s"] = stats.interval(t_arm)
        tm["time_to_threshold_base_s"] = stats.interval(t_base)
        saved = stats.robot_time_saved(t_arm, ok_arm, t_base, ok_base)
        saved["censored_logs"] = {lg: ("both" if not a and not b else "arm" if not a else "baseline")
                                  for lg, a, b in zip(logs, ok_arm, ok_base) if not (a and b)}
        tm["robot_time_saved"] = saved
    return tm


BOUND_TEXT = {"exact": "",
              "upper": "an upper bound: the arm's time is counted at the log's end where it never got there",
              "lower": "a lower bound: the baseline's time is counted at the log's end where it never got there",
              "undetermined": "the direction of the bound is undetermined: the arm never got there on some logs, the "
                              "baseline on others"}


def _sentence(row: dict, tm: dict, hps) -> str:
    t, tb, sv = tm["time_to_threshold_s"]["mean"], tm["time_to_threshold_base_s"]["mean"], tm["robot_time_saved"]
    sel = "LOO-selected " + "/".join(stats.hp_name(h) for h in hps) if hps else "fixed hyperparameters"
    name = row["arm"] if row["learner"] == "fixed" else f"{row['arm']} ({row['learner']})"
    n_all = tm["time_to_threshold_s"]["n"]
    logs = f"{n_all} log{'s' if n_all != 1 else ''}"
    if sv["n"]:
        how = "less" if sv["mean"] >= 0 else "more"
        saving = f"{abs(sv['mean']):.0%} {how} robot time"
        if sv["bound"] != "exact":
            saving += f", {BOUND_TEXT[sv['bound']]}"
    else:
        saving = "no saving measurable"
    cens = []
    if sv["censored_arm"]:
        cens.append(f"the arm never reached it on {sv['censored_arm']}")
    if sv["censored_base"]:
        cens.append(f"the baseline never reached it on {sv['censored_base']}")
    if sv["censored_both"]:
        cens.append(f"neither reached it on {sv['censored_both']} (left out of the saving, which is over "
                    f"{sv['n']} log{'s' if sv['n'] != 1 else ''})")
    cens = f"; censored: {', '.join(cens)}, counted at the log's end" if cens else ""
    return (f"{name} reaches the from-scratch final error after {t:.0f} s of robot data instead of {tb:.0f} s "
            f"({saving}), {sel}, {logs}{cens}")


def _sensitivity(real_pl: pd.DataFrame, hps) -> list:
    """Per value of alpha (and of the other swept values): the AUC per log where the configuration is complete, its
    mean and t-interval over those logs, ``n_logs``, ``n_incomplete`` (logs where a run of it failed or is running)
    and ``complete`` (complete on every real log of the cell)."""
    out = []
    others = [h for h in hps if h != "learner.alpha"]
    all_logs = set(real_pl.real_log)
    for key, g in real_pl.groupby(["learner.alpha"] + others, dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        done = g[g.complete]
        iv = stats.interval(done.auc)
        out.append({**dict(zip(["learner.alpha"] + others, map(stats.hp_value, key))), "auc": iv["mean"],
                    "ci_low": iv["ci_low"], "ci_high": iv["ci_high"], "n_logs": iv["n"],
                    "n_incomplete": int((~g.complete).sum()),
                    "complete": bool(set(done.real_log) >= all_logs and iv["n"] == len(all_logs))})
    return out


def _per_log_table(r: pd.DataFrame) -> pd.DataFrame:
    cols = CELL_COLS + ["real_log", "status", "status_base", "auc", "auc_base", "auc_ratio", "jumpstart_gain",
                        "asymptotic_gain"]
    return r[cols].reset_index(drop=True) if len(r) else pd.DataFrame(columns=cols)


def _not_scored(sel: dict, table: pd.DataFrame) -> pd.DataFrame:
    """Every (cell, rule, scored log) that is not scored (``rule not applicable`` left out), with why."""
    keys = {tuple(r[CELL_COLS]): r.key for _, r in table.iterrows()}
    rows = [{"cell": keys.get(tuple(r[CELL_COLS]), "/".join(map(str, r[CELL_COLS]))), "rule": rule,
             "real_log": r.real_log, "status": r.status, "detail": r.detail}
            for rule in stats.RULES for _, r in sel[rule].iterrows()
            if r.status not in (stats.SCORED, stats.NOT_APPLICABLE)]
    return pd.DataFrame(rows, columns=["cell", "rule", "real_log", "status", "detail"])


def _incomplete(pl: pd.DataFrame, hps) -> pd.DataFrame:
    """The (cell, hyperparameters, log) configurations with a failed or running run, and their counts."""
    bad = pl[~pl.complete]
    cols = CELL_COLS + list(hps) + ["log_role", "real_log", "selection_for", "n_seeds", "n_failed", "n_running"]
    return bad[cols].rename(columns={"n_seeds": "n_finished"}).reset_index(drop=True)
