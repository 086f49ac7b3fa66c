"""The runs a report reads: one pandas table of a sweep's or an experiment's ``stage=real`` runs from MLflow
(:func:`runs_table`), each configuration counted once (:func:`once_per_config`, :func:`latest_per_point`)."""
from __future__ import annotations

import logging
from contextlib import contextmanager
from typing import Optional

import numpy as np
import pandas as pd

from transfer.infra import dashboard
from transfer.infra.tracking import sweep_filter
from transfer.sim2real.arms import BASELINE

log = logging.getLogger(__name__)

__all__ = ["runs_table", "once_per_config", "latest_per_point"]

#: the columns that name a cell of the comparison (one arm, learner, setting and simulator domain)
CELL_COLS = ["setting", "arm", "sim_domain", "learner"]


@contextmanager
def _store(uri: str):
    """``mlflow.search_runs`` reads the process-wide tracking URI: point it at ``uri`` for the call, then restore."""
    try:
        from mlflow.tracking._tracking_service.utils import _use_tracking_uri
    except ImportError:  # a private helper of MLflow: set and restore by hand where it is gone
        import mlflow  # heavy (seconds to import): only where MLflow is used

        before = mlflow.get_tracking_uri()
        mlflow.set_tracking_uri(uri)
        try:
            yield
        finally:
            mlflow.set_tracking_uri(before)
        return
    with _use_tracking_uri(uri):
        yield


def runs_table(tracking_uri: str, target: str) -> pd.DataFrame:
    """The ``stage=real`` runs of experiment ``target``, or of sweep ``target``, one row per run: ``run_id``,
    ``status``, ``start_time``, the tags (``setting``, ``arm``, ``seed``, ``real_log``, ``sim_domain``,
    ``config_hash`` ...) as columns of their own name, and ``metrics.*`` / ``params.*`` columns."""
    import mlflow  # heavy (seconds to import): only where MLflow is used

    with _store(tracking_uri):
        exp = mlflow.get_experiment_by_name(target)
        if exp is not None:  # with its stages experiment, which holds the nested selection runs
            stages = mlflow.get_experiment_by_name(f"{target}/{dashboard.STAGES}")
            ids = [exp.experiment_id] + ([stages.experiment_id] if stages is not None else [])
            df = mlflow.search_runs(ids, "tags.stage = 'real'", output_format="pandas")
        else:
            flt = [f"tags.stage = 'real' and {sweep_filter(target)}",
                   f"tags.stage = 'real' and tags.sweep = '{target}'"]  # runs made before the membership tags
            df = pd.concat([mlflow.search_runs(search_all_experiments=True, filter_string=f, output_format="pandas")
                            for f in flt], ignore_index=True)
    if df.empty:
        raise SystemExit(f"transfer.report: no runs with tag stage=real in experiment or sweep '{target}'")
    df = df.drop_duplicates("run_id").rename(columns=lambda c: c[5:] if c.startswith("tags.") else c)
    for c in ("setting", "arm", "seed", "real_log", "sim_domain", "config_hash", "selection_for"):
        if c not in df:
            df[c] = ""
    df[["setting", "arm", "seed", "real_log", "sim_domain", "selection_for"]] = df[
        ["setting", "arm", "seed", "real_log", "sim_domain", "selection_for"]].fillna("").astype(str)
    df["config_hash"] = df["config_hash"].replace("", np.nan).fillna(df["run_id"])
    df["code_version"] = (df["code_version"] if "code_version" in df else pd.Series(np.nan, index=df.index)).replace(
        "", np.nan).fillna("unknown").astype(str)
    # calibration_mode: the tag; on runs made before it, what the sim domain's name says (transfer._tags appends
    # "-calibrated-<mode>"), else none.  calibration_logs stays None where the tag is absent (unknown).
    mode = df["calibration_mode"] if "calibration_mode" in df else pd.Series(np.nan, index=df.index)
    named = df.sim_domain.str.extract(r"-calibrated-(loo|all)$", expand=False)
    df["calibration_mode"] = mode.replace("", np.nan).fillna(named).fillna("none").astype(str)
    if "calibration_logs" not in df:
        df["calibration_logs"] = None
    df["calibration_logs"] = df["calibration_logs"].astype(object).where(df["calibration_logs"].notna(), None)
    # the baseline does not use the simulator: one cell per setting, whatever sim domain its job named
    df.loc[df.arm == BASELINE, "sim_domain"] = ""
    return once_per_config(df)


def once_per_config(df: pd.DataFrame) -> pd.DataFrame:
    """Count each config once: per ``config_hash`` its latest run by start time, whatever its status or code version
    (a rerun that FAILED is a failure, whatever older runs say; one still RUNNING is running, not a result), with
    ``older_runs`` and ``older_finished``: how many earlier runs of the config it supersedes, how many of them had
    FINISHED."""
    df = df.sort_values("start_time", kind="stable").reset_index(drop=True)
    by = df.groupby("config_hash", sort=False)
    fin = (df.status == "FINISHED").astype(int)
    df = df.assign(older_runs=by.cumcount(), older_finished=fin.groupby(df.config_hash).cumsum() - fin)
    return df.groupby("config_hash", sort=False).tail(1).reset_index(drop=True)


def latest_per_point(df: pd.DataFrame, hps) -> tuple[pd.DataFrame, Optional[str]]:
    """Count one run per point of the protocol -- cell, real log, seed, swept values, the log's role and what it
    selects for -- its latest by start time, whatever its config: two configs at one point (a default changed between
    two sweeps into one sweep name) are one result superseding another, not two seeds.  Returns the runs kept and a
    warning naming how many were superseded and the params in which they differ (None when there are none)."""
    keys = CELL_COLS + ["real_log", "seed", "log_role", "selection_for"] + list(hps)
    df = df.sort_values("start_time", kind="stable")
    dup = df.duplicated(keys, keep="last")
    if not dup.any():
        return df.reset_index(drop=True), None
    kept = df[~dup]
    gone = df[dup]
    params = [c for c in df.columns if c.startswith("params.")]
    key_of = lambda frame: frame[keys].astype(str).agg("|".join, axis=1)  # noqa: E731
    latest = kept.assign(_k=key_of(kept)).set_index("_k")
    differ = set()
    for k, row in gone.assign(_k=key_of(gone)).set_index("_k")[params].iterrows():
        new = latest.loc[k, params]
        differ |= {c[len("params."):] for c in params if str(row[c]) != str(new[c])}
    what = ", ".join(sorted(differ)[:6]) + (", ..." if len(differ) > 6 else "") if differ else "no logged param"
    text = (f"{int(dup.sum())} runs were superseded by a later run of another config at the same cell, real log, seed "
            f"and swept values (only the latest counts; they differ in {what})")
    return kept.reset_index(drop=True), text
