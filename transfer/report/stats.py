r"""Statistics of the transfer comparison: the real log is the unit, hyperparameters are chosen without peeking, and
no failed or missing result is averaged away.

Input: one row per counted run (``transfer.report.runs_table`` + scores: the latest run of each config, whatever its
status), with ``run_id``, ``status`` (MLflow's), the cell columns ``setting``, ``arm``, ``sim_domain``, ``learner``
(the step-size rule: ``fixed`` or ``autostep``), the log columns ``log_role`` (``real``: a robot log that is scored;
``sim``: a simulated session used only to choose hyperparameters; ``validation``: a log, typically simulated, of a
scene the bank's hypotheses do not cover, used only to choose safety settings, point 3) and ``real_log``, ``seed``,
the swept
hyperparameters (:data:`HYPERPARAMETERS`: ``learner.alpha``, ``learner.lam`` and the bank's combination settings,
numbers or texts; detected: a column is swept when it takes more than one value),
the scores ``auc`` (mean over the run's GVFs of the area under the NRMSE curve), ``final`` (NRMSE over the second half
of the log) and ``jumpstart`` (NRMSE over the first ``transfer.jumpstart_s``), and the calibration tags
(optional, defaults in brackets): ``calibration_mode`` (``none``|``loo``|``all`` [none]), ``calibration_logs`` (the
comma-separated basenames of the real logs the run's simulator calibration read; absent: unknown) and
``selection_for`` (["" ]: an ordinary, scoring run; else the held-out log a nested selection run serves).

0. **Run states.** ``FINISHED`` runs are results; ``RUNNING`` / ``SCHEDULED`` runs are *running* (not a result yet,
   never counted as one); ``FAILED`` / ``KILLED`` runs are *failed*.
1. **Seeds nest within logs** (:func:`per_log`): each cell's runs are averaged over their finished seeds per
   (hyperparameters, log, selection set); a cell whose seeds give identical scores is flagged (``seeds_vary =
   False``: "seeds vary nothing here") and is never counted as replicates.  A configuration is **complete** on a log
   when every counted run of it there finished; one failed (or running) seed makes it incomplete: its mean over the
   other seeds is shown but never used.
2. **Selection** (:func:`select`), per cell and scored log A (every real log of the setting), of the hyperparameters
   it is scored at, among the configurations complete on every log the rule looks at:

   * ``loo`` (the headline): the values with the best mean AUC over the cell's *other* real logs (leave one log out);
   * ``sim``: the values with the best mean AUC over the cell's simulated logs (``log_role = sim``): what a user can
     do before any real data exists; the same values for every real log;
   * ``oracle``: the best on the scored log itself (optimistic: it has seen the log).

   Every arm, the baseline included, is selected by the same rule on its own runs.  The outcome of each (cell, log,
   rule) is one of :data:`OUTCOMES`: ``scored``; ``failed`` (the selected configuration is incomplete on A because a
   run failed, or no configuration completed on every log the rule needs, because runs failed); ``running``;
   ``missing`` (never run: the cell has no run on A, or the selected configuration was never run on A); ``not
   selectable without leakage`` (below); ``rule not applicable`` (``loo`` with one real log, ``sim`` without simulated
   logs).  Only ``scored`` gives a number.

   **Nested leave-one-out.**  A run's simulator calibration may have read real logs (``calibration_logs``).  With
   ``calibration_mode = loo`` the runs on log B were calibrated on the pool's other logs, A included, so choosing A's
   values on them lets A into its own score.  For such a cell (one of its runs is ``loo`` and not tagged as reading
   no log), ``loo`` on A uses on every other log B the nested runs with ``selection_for = A`` (calibrated without A
   and B), and ``sim`` uses nested simulated runs when the ordinary ones read A; where they are lacking there is no
   fall-back: the outcome is ``not selectable without leakage`` (fix: :data:`NESTED_FIX`).  With nothing swept there
   is nothing to choose and every rule scores the one configuration.  Guard: every run used for A (scored or
   selecting) whose calibration is not ``all`` (which reads A by design, and is labelled optimistic) must not name A
   in ``calibration_logs``; one that does raises :class:`LeakageError`.
3. **Safety settings** (:data:`SAFETY_SETTINGS`: the safe arm's prior weight on learning from scratch) are selected
   by their worst case over validation scenes that the bank does not cover (:func:`safety_choice`), not by a mean
   over the scored logs: on logs the bank covers its advice is good, so the less weight on scratch the better there,
   and choosing on them picks the least safety -- the opposite of what the setting is for.  Per value v of the
   setting: the cell's other swept values chosen at v by the best mean AUC over the validation logs (as the rules
   choose, among the configurations complete on every one of them); per validation log L the ratio AUC(cell at v, L)
   / AUC(baseline, L), the baseline at its own best mean over the validation logs; worst(v) = the largest of these
   ratios; the chosen v* = the smallest worst(v) (ties: the first in sorted order).  Every rule (``loo``, ``sim``,
   ``oracle``) then chooses only among the cell's configurations at v*.  Validation runs are never scored and never
   enter a rule's pool.  A cell without a choice (no validation runs, none of the baseline on them, nothing complete
   there) is selected as before, on the logs the bank covers, and the report warns.
4. **Ratios** (:func:`ratios`): per real log where *both* the arm and the baseline were scored, AUC(arm) /
   AUC(baseline) at each one's selected values, where the baseline is the from-scratch arm ``none`` with fixed step
   sizes; then the mean over those logs (their number is the ``n`` of the interval) with a 95 % Student-t interval and
   a 95 % bootstrap interval over logs (``scipy.stats.bootstrap``, percentile, 10,000 resamples).
5. **Transfer metrics** (Taylor & Stone 2009, JMLR 10, Sec. 2.1), per arm against the baseline, paired per log at the
   selected values: jumpstart (NRMSE over the first seconds), asymptotic performance (final NRMSE), total reward (the
   AUC), the transfer ratio (the AUC ratio) and the time to threshold (:func:`time_to_threshold`), from which the
   robot time saved, 1 - t_arm / t_baseline, with the direction of its bound under censoring
   (:func:`robot_time_saved`).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import pandas as pd

from gvf.evaluation import mean_ci

__all__ = ["CELL", "HYPERPARAMETERS", "RULES", "OUTCOMES", "NESTED_FIX", "LeakageError", "run_state", "swept",
           "per_log", "select", "ratios", "interval", "time_to_threshold", "robot_time_saved", "saving_bound",
           "smooth", "baseline_of", "hp_text", "hp_value", "has_value", "same_value", "hp_name", "hp_fmt",
           "LIST_SETTINGS", "SAFETY_SETTINGS", "VALIDATION", "CHOSEN", "NO_VALIDATION", "safety_settings",
           "safety_choice", "safety_choices", "safety_text"]

CELL = ["setting", "arm", "sim_domain", "learner"]
#: The settings the rule can select, each scored log's values chosen together: the real GVFs' step size and trace
#: decay, and the bank's and the safe arm's combination settings (their declared grids: conf/grid/).  One is *swept*
#: -- selected -- when it takes two or more values among the counted runs (:func:`swept`); else it is fixed.
HYPERPARAMETERS = ("learner.alpha", "learner.lam",
                   "adviser.bank.combine.eta", "adviser.bank.combine.pool", "adviser.bank.combine.horizon",
                   "adviser.bank.combine.half_life", "adviser.bank.combine.control_variate", "adviser.bank.safe.eta", "adviser.bank.safe.pool",
                   "adviser.bank.safe.horizon", "adviser.bank.safe.half_life", "adviser.bank.scratch_prior",
                   "adviser.bank.also")
#: A list-valued setting: MLflow holds it flattened (``adviser.bank.also.0.arena`` ...); the report keys it by text.
LIST_SETTINGS = ("adviser.bank.also",)
#: The settings that make an arm safe rather than fast (the prior weight on learning from scratch): selected by their
#: worst case over validation scenes the bank does not cover (:func:`safety_choice`).  Selected on logs the bank
#: covers, a safety setting picks the least safety: there the less weight on scratch, the better.
SAFETY_SETTINGS = ("adviser.bank.scratch_prior",)
#: The ``log_role`` of the runs the safety settings are chosen on: logs of scenes the bank does not cover.
VALIDATION = "validation"
CHOSEN = "chosen"  # the status of a safety choice that was made
NO_VALIDATION = "no validation runs: transfer.log_role=validation"
RULES = ("loo", "sim", "oracle")
BASELINE_ARM = "none"
SCORES = ("auc", "final", "jumpstart")
#: Seconds over which learning curves are smoothed for the time to threshold: about one turn of the spinning robots
#: of the shipped settings (the Roombas turn in ~12 s), so the once-a-turn ripple of the error does not decide it.
SMOOTH_S = 12.0

SCORED, FAILED, RUNNING, MISSING = "scored", "failed", "running", "missing"
LEAKY, NOT_APPLICABLE = "not selectable without leakage", "rule not applicable"
#: The outcome of a (cell, scored log, rule); only ``scored`` gives a number.
OUTCOMES = (SCORED, FAILED, RUNNING, MISSING, LEAKY, NOT_APPLICABLE)
NESTED_FIX = "run the sweep with transfer.calibration.nested=true"
_RUNNING_STATES = ("RUNNING", "SCHEDULED")
_SEL_COLS = ["n_seeds", "n_failed", "n_running", "seeds_vary", "run_ids", "scored_ids", "selection_ids"]


class LeakageError(ValueError):
    """A run used to score a log had its simulator calibrated on that log."""


def run_state(status) -> str:
    """MLflow run status -> ``finished`` | ``running`` (RUNNING, SCHEDULED: not a result yet) | ``failed`` (FAILED,
    KILLED, anything else)."""
    s = str(status)
    return "finished" if s == "FINISHED" else "running" if s in _RUNNING_STATES else "failed"


def _with_tags(runs: pd.DataFrame) -> pd.DataFrame:
    """The optional columns with their defaults: ``selection_for`` "", ``calibration_mode`` "none",
    ``calibration_logs`` None (unknown)."""
    out = runs.copy()
    for col, default in (("selection_for", ""), ("calibration_mode", "none")):
        s = (out[col] if col in out else pd.Series(default, index=out.index)).fillna(default).astype(str)
        out[col] = s.replace("", default) if default else s
    if "calibration_logs" not in out:
        out["calibration_logs"] = None
    return out


def _reads(mode: str, logs) -> frozenset | None:
    """The real logs a run's calibration read (None: unknown, the tag is absent)."""
    if logs is None or (isinstance(logs, float) and math.isnan(logs)):
        return None if mode != "none" else frozenset()
    return frozenset(x.strip() for x in str(logs).split(",") if x.strip())


def swept(runs: pd.DataFrame, candidates: Sequence[str] = HYPERPARAMETERS) -> list:
    """The hyperparameters that take more than one value among the counted runs, whatever their status (a value whose
    every run failed is still a candidate, one that failed)."""
    return [h for h in candidates if h in runs and runs[h].nunique(dropna=True) > 1]


def per_log(runs: pd.DataFrame, hps: Sequence[str]) -> pd.DataFrame:
    """Runs grouped per (cell, hyperparameters, log, selection set ``selection_for``): the scores averaged over the
    finished seeds, ``n_seeds`` (finished), ``n_failed``, ``n_running``, ``complete`` (every run finished),
    ``status`` (``ok`` | ``failed`` | ``running``), ``seeds_vary``, ``run_ids`` (finished), ``all_run_ids``,
    ``reads`` ({run id: the logs its calibration read, None if unknown} for runs not calibrated on ``all``) and
    ``nested_needed`` (a ``loo``-calibrated run that may have read real logs)."""
    keys = CELL + list(hps) + ["log_role", "real_log", "selection_for"]
    used = keys + list(SCORES) + ["status", "seed", "run_id", "calibration_mode", "calibration_logs"]
    # only the columns it reads: a runs table carries every param and metric (hundreds of columns), which made each
    # group and each itertuples row hundreds of fields wide (35 s for 24 runs)
    runs = _with_tags(runs[[c for c in dict.fromkeys(used) if c in runs]])
    rows = []
    for key, g in runs.groupby(keys, dropna=False):
        row = dict(zip(keys, key))
        state = g.status.map(run_state)
        ok = g[state == "finished"]
        for s in SCORES:
            row[s] = float(ok[s].mean()) if s in ok and len(ok) else float("nan")
        a = ok["auc"].to_numpy(dtype=float) if "auc" in ok else np.array([])
        row["n_seeds"] = int(ok["seed"].nunique())
        row["n_failed"] = int((state == "failed").sum())
        row["n_running"] = int((state == "running").sum())
        row["complete"] = row["n_failed"] == 0 and row["n_running"] == 0 and len(ok) > 0
        row["status"] = "ok" if row["complete"] else "failed" if row["n_failed"] else "running"
        row["seeds_vary"] = bool(len(a) > 1 and np.isfinite(a).all()
                                 and np.ptp(a) > 1e-9 * max(1.0, abs(float(np.mean(a)))))
        row["run_ids"] = list(ok["run_id"])
        row["all_run_ids"] = list(g["run_id"])
        row["reads"] = {r.run_id: _reads(r.calibration_mode, r.calibration_logs) for r in g.itertuples()
                        if r.calibration_mode != "all"}
        row["nested_needed"] = any(r.calibration_mode == "loo" and _reads("loo", r.calibration_logs) != frozenset()
                                   for r in g.itertuples())
        rows.append(row)
    return pd.DataFrame(rows, columns=keys + list(SCORES) + ["n_seeds", "n_failed", "n_running", "complete", "status",
                                                             "seeds_vary", "run_ids", "all_run_ids", "reads",
                                                             "nested_needed"])


def hp_value(x):
    """A hyperparameter's value as the report keys it: None where a run did not record it, a float for a number
    (MLflow keeps params as text: ``"0.3"`` is 0.3), else the text (``adaptive``, ``gvf``; a null setting, logged as
    ``None``, is ``null``)."""
    if x is None or (isinstance(x, (float, np.floating)) and math.isnan(x)):
        return None
    if isinstance(x, (bool, np.bool_)):
        return str(bool(x)).lower()
    try:
        v = float(x)
    except (TypeError, ValueError):
        t = str(x)
        return "null" if t == "None" else t or None
    return v if math.isfinite(v) else str(x)


def has_value(x) -> bool:
    return hp_value(x) is not None


def same_value(a, b) -> bool:
    """Two hyperparameter values are one configuration's: equal numbers (to rounding) or equal texts."""
    a, b = hp_value(a), hp_value(b)
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
    return a == b


def hp_name(h: str) -> str:
    """The short name a table shows: ``alpha``, ``lam``, ``eta`` (the bank's combination), ``safe.eta``,
    ``scratch_prior``, ``also`` (the extra hypotheses)."""
    for prefix in ("learner.", "adviser.bank.combine.", "adviser.bank."):
        if h.startswith(prefix):
            return h[len(prefix):]
    return h.split(".")[-1]


def hp_fmt(v) -> str:
    v = hp_value(v)
    return "?" if v is None else f"{v:g}" if isinstance(v, float) else str(v)


def _key(row, hps) -> tuple:
    """A configuration's hyperparameter values as a hashable tuple (None for a value a run did not record)."""
    return tuple(hp_value(row[h]) for h in hps)


def _order(k: tuple):
    """Sorted configurations: numbers before texts before missing values (ties of the rule go to the first)."""
    return tuple((v is None, isinstance(v, str), v if isinstance(v, float) else 0.0, v if isinstance(v, str) else "")
                 for v in k)


def hp_text(choice: tuple, hps) -> str:
    """``alpha=0.3, lam=0.9`` (``(nothing swept)`` for none)."""
    return ", ".join(f"{hp_name(h)}={hp_fmt(v)}" for h, v in zip(hps, choice)) or "(nothing swept)"


def _pick(pool: pd.DataFrame, logs: Sequence[str], hps) -> tuple:
    """The best configuration of ``pool`` (rows of one cell and selection set) among those complete on every log of
    ``logs``: the smallest mean AUC over them (ties: the first in sorted order).  Returns (choice, None, left_out) or
    (None, (outcome, detail), left_out) when no configuration qualifies; ``left_out``: the configurations of ``pool``
    that are not candidates (incomplete or never run on one of ``logs``)."""
    logs = list(logs)
    means = {}
    for k in dict.fromkeys(pool._hp):
        g = pool[_is(pool._hp, k)]
        done = g[g.complete & np.isfinite(g.auc)]
        if set(done.real_log) >= set(logs):
            means[k] = float(done[done.real_log.isin(logs)].auc.mean())
    left_out = len(set(pool._hp)) - len(means)
    if means:
        return min(sorted(means, key=_order), key=lambda k: means[k]), None, left_out
    n_f, n_r = int((pool.status == "failed").sum()), int((pool.status == "running").sum())
    why = FAILED if n_f else RUNNING if n_r else MISSING
    return None, (why, f"no configuration completed on every one of {', '.join(logs)} ({n_f} failed, {n_r} "
                       f"running, the others never run on some of them)"), left_out


def _is(keys: pd.Series, k: tuple) -> np.ndarray:
    """Where a column of configuration tuples equals ``k`` (pandas would compare a tuple elementwise)."""
    return np.array([x == k for x in keys], dtype=bool)


def _guard(rows: pd.DataFrame, log: str, cell, rule: str) -> None:
    for _, r in rows.iterrows():
        for rid, read in r.reads.items():
            if read is not None and log in read:
                role = f"a selection run for {r.selection_for}" if r.selection_for else "an ordinary run"
                raise LeakageError(
                    f"transfer.report: run {rid} ({'/'.join(map(str, cell))}, {r.log_role} log {r.real_log}, {role}) "
                    f"would be used by rule '{rule}' to score {log}, but its simulator calibration read {log} "
                    f"(tag calibration_logs = '{','.join(sorted(read))}'): that is test leakage. Only "
                    "calibration_mode=all runs may read the scored log (they are labelled optimistic).")


def _outcome(cell, log, rule, hps, status, detail, choice=None, row=None, scored=(), selection=()) -> dict:
    out = {**dict(zip(CELL, cell)), "real_log": log, "rule": rule, "status": status, "detail": detail,
           **{h: (np.nan if choice is None or choice[i] is None else choice[i]) for i, h in enumerate(hps)},
           **{s: (row[s] if row is not None and status == SCORED else np.nan) for s in SCORES},
           "n_seeds": int(row.n_seeds) if row is not None else 0,
           "n_failed": int(row.n_failed) if row is not None else 0,
           "n_running": int(row.n_running) if row is not None else 0,
           "seeds_vary": bool(row.seeds_vary) if row is not None else False,
           "run_ids": list(row.run_ids) if row is not None and status == SCORED else [],
           "scored_ids": list(scored), "selection_ids": list(selection)}
    return out


def _ids(rows: pd.DataFrame) -> list:
    return [i for ids in rows.all_run_ids for i in ids]


def _select_one(cell, g: pd.DataFrame, log: str, hps, rule: str) -> dict:
    """The outcome of ``rule`` for one cell (its per-log rows ``g``) on scored log ``log``."""
    score = g[(g.log_role == "real") & (g.selection_for == "")]
    on_log = score[score.real_log == log]
    nested = bool(g.nested_needed.any())
    if on_log.empty:
        return _outcome(cell, log, rule, hps, MISSING, f"never run on {log}")
    pool, logs, left_out = on_log.iloc[:0], [], 0
    if not hps:  # nothing swept: nothing to choose, every rule scores the one configuration
        choice = ()
    elif rule == "oracle":
        pool, logs = on_log, [log]
    elif rule == "loo":
        logs = sorted(set(score.real_log) - {log})
        if not logs:
            return _outcome(cell, log, rule, hps, NOT_APPLICABLE, "leave-one-log-out needs a second real log")
        if nested:
            pool = g[(g.log_role == "real") & (g.selection_for == log) & g.real_log.isin(logs)]
            lacking = [b for b in logs if b not in set(pool.real_log)]
            if lacking:
                return _outcome(cell, log, rule, hps, LEAKY,
                                f"leave-one-out calibrated: its ordinary runs on the other logs were calibrated on "
                                f"pools that include {log}, and there are no nested selection runs for {log} on "
                                f"{', '.join(lacking)}: {NESTED_FIX}")
        else:
            pool = score[score.real_log.isin(logs)]
    else:  # sim
        plain = g[(g.log_role == "sim") & (g.selection_for == "")]
        sim_logs = sorted(set(g[g.log_role == "sim"].real_log))
        if not sim_logs:
            return _outcome(cell, log, rule, hps, NOT_APPLICABLE, "no runs on simulated tuning logs")
        reads_log = any(read is None or log in read for rd in plain.reads for read in rd.values())
        pool, logs = plain, sorted(set(plain.real_log))
        if nested and (reads_log or plain.empty):
            pool = g[(g.log_role == "sim") & (g.selection_for == log)]
            logs = sim_logs
            lacking = [b for b in logs if b not in set(pool.real_log)]
            if lacking:
                return _outcome(cell, log, rule, hps, LEAKY,
                                f"the simulator calibration of the simulated tuning runs read {log} and there are no "
                                f"nested selection runs for {log} on {', '.join(lacking)}: {NESTED_FIX}")
        elif not logs:
            return _outcome(cell, log, rule, hps, NOT_APPLICABLE, "no ordinary runs on simulated tuning logs")
    if hps:
        choice, why, left_out = _pick(pool, logs, hps)
        if choice is None:
            _guard(pool, log, cell, rule)
            return _outcome(cell, log, rule, hps, why[0], why[1], selection=_ids(pool))
    chosen = on_log[_is(on_log._hp, choice)]
    _guard(pd.concat([pool, chosen]), log, cell, rule)
    where = f" (chosen on {', '.join(logs)})" if logs and rule != "oracle" else ""
    if chosen.empty:
        return _outcome(cell, log, rule, hps, MISSING, f"{hp_text(choice, hps)}{where} was never run on {log}",
                        choice, selection=_ids(pool))
    row = chosen.iloc[0]
    n = len(row.all_run_ids)
    status = SCORED
    detail = (f"{left_out} configuration{'s' if left_out != 1 else ''} not considered (a run failed, is running or is "
              f"missing on {', '.join(logs)})") if left_out else ""
    if row.n_failed:
        status, detail = FAILED, f"{hp_text(choice, hps)}{where}: {row.n_failed} of {n} runs FAILED on {log}"
    elif row.n_running:
        status, detail = RUNNING, f"{hp_text(choice, hps)}{where}: {row.n_running} of {n} runs still RUNNING on {log}"
    elif not np.isfinite(row.auc):
        status, detail = FAILED, f"{hp_text(choice, hps)}{where}: FINISHED on {log} without an AUC (auc_nrmse/*)"
    return _outcome(cell, log, rule, hps, status, detail, choice, row, scored=row.all_run_ids, selection=_ids(pool))


def _keyed(rows: pd.DataFrame, hps) -> pd.DataFrame:
    """``rows`` with ``_hp``: each row's configuration (:func:`_key`) over ``hps``."""
    return rows.assign(_hp=[_key(r, hps) for _, r in rows.iterrows()] if len(rows) else [])


def safety_settings(rows: pd.DataFrame, hps: Sequence[str]) -> list:
    """The safety settings (:data:`SAFETY_SETTINGS`) among the swept ``hps`` that take two or more values in
    ``rows`` (one cell's): a safety setting with one value in a cell is fixed there, nothing to choose."""
    return [h for h in hps if h in SAFETY_SETTINGS and h in rows
            and len({hp_value(x) for x in rows[h]} - {None}) > 1]


def _validation(rows: pd.DataFrame, hps) -> pd.DataFrame:
    """The ordinary (not nested) rows of validation logs, keyed by configuration."""
    return _keyed(rows[(rows.log_role == VALIDATION) & (rows.selection_for == "")], hps)


def safety_choice(cell_rows: pd.DataFrame, base_rows: pd.DataFrame, hps: Sequence[str]) -> dict:
    """The value of a cell's safety settings chosen by its worst case on the validation logs (module docstring, point
    3), from the per-log rows (:func:`per_log`) of the cell and of the baseline cell of its setting.

    Returns ``{"settings": [safety settings that vary in the cell], "chosen": {setting: value} (empty unless chosen),
    "worst": {value text: the largest ratio over the validation logs}, "per_log": {value text: {log: AUC(cell) /
    AUC(baseline)}}, "others": {value text: {hyperparameter: value}} (the other swept values chosen at it),
    "baseline": {hyperparameter: value} (the baseline's, on the validation logs), "validation_logs": [logs],
    "status": "chosen" or why not}``; a value text is :func:`hp_text` of the value (``scratch_prior=0.99``).  A value
    with no configuration complete on every validation log is no candidate (absent from ``worst``)."""
    hps = list(hps)
    settings = safety_settings(cell_rows, hps)
    cell, base = _validation(cell_rows, hps), _validation(base_rows, hps)
    logs = sorted(set(cell.real_log))
    out = {"settings": settings, "chosen": {}, "worst": {}, "per_log": {}, "others": {}, "baseline": {},
           "validation_logs": logs, "status": CHOSEN}

    def why_not(status: str) -> dict:
        return {**out, "status": status}

    if not settings:
        return why_not("no safety setting varies in this cell")
    if cell.empty:
        return why_not(NO_VALIDATION)
    lacking = [lg for lg in logs if lg not in set(base.real_log)]
    if lacking:
        return why_not(f"no baseline ({BASELINE_ARM}) runs on the validation logs {', '.join(lacking)}")
    b_choice, why, _ = _pick(base, logs, hps)
    if b_choice is None:
        return why_not(f"the baseline on the validation logs: {why[1]}")
    b_auc = base[_is(base._hp, b_choice)].set_index("real_log").auc
    bad = [lg for lg in logs if not b_auc[lg] > 0]
    if bad:
        return why_not(f"the baseline's AUC is not positive on the validation logs {', '.join(bad)}")
    out["baseline"] = {h: v for h, v in zip(hps, b_choice) if v is not None}
    at = [hps.index(h) for h in settings]
    of_value = [tuple(k[i] for i in at) for k in cell._hp]
    worst = {}
    for v in sorted({v for v in of_value if None not in v}, key=_order):
        choice, _, _ = _pick(cell[_is(of_value, v)], logs, hps)
        if choice is None:
            continue
        auc = cell[_is(cell._hp, choice)].set_index("real_log").auc
        text = hp_text(v, settings)
        out["per_log"][text] = {lg: float(auc[lg] / b_auc[lg]) for lg in logs}
        worst[v] = out["worst"][text] = max(out["per_log"][text].values())
        out["others"][text] = {h: x for h, x in zip(hps, choice) if h not in settings and x is not None}
    if not worst:
        return why_not(f"no configuration complete on every validation log ({', '.join(logs)}) at any value of "
                       f"{', '.join(settings)}")
    best = min(sorted(worst, key=_order), key=lambda v: worst[v])
    out["chosen"] = dict(zip(settings, best))
    return out


def safety_choices(pl: pd.DataFrame, hps: Sequence[str]) -> dict:
    """Per cell (a tuple of the :data:`CELL` columns; the baseline left out) in which a safety setting varies: its
    :func:`safety_choice` against the baseline cell (:func:`baseline_of`) of its setting."""
    hps = list(hps)
    out = {}
    if not any(h in SAFETY_SETTINGS for h in hps) or not len(pl):
        return out
    for setting, gs in pl.groupby("setting", dropna=False):
        base_key = baseline_of(gs).get(setting)
        cells = [tuple(r) for r in gs[CELL].itertuples(index=False)]
        base = gs[_is(cells, base_key)] if base_key is not None else gs.iloc[:0]
        for cell, g in gs.groupby(CELL, dropna=False):
            if tuple(cell) != base_key and safety_settings(g, hps):
                out[tuple(cell)] = safety_choice(g, base, hps)
    return out


def safety_text(choice: dict) -> str:
    """``scratch_prior=0.99 chosen by the worst case on the validation scenes A, B, C`` ("" unless chosen)."""
    if choice.get("status") != CHOSEN:
        return ""
    value = hp_text(tuple(choice["chosen"].values()), list(choice["chosen"]))
    return f"{value} chosen by the worst case on the validation scenes {', '.join(choice['validation_logs'])}"


def _at_safety(g: pd.DataFrame, chosen: dict) -> pd.DataFrame:
    """The rows of ``g`` (one cell's) whose safety settings have the chosen values."""
    keep = np.array([all(same_value(r[h], v) for h, v in chosen.items()) for _, r in g.iterrows()], dtype=bool)
    return g[keep] if len(g) else g


def select(pl: pd.DataFrame, hps: Sequence[str], rule: str, safety: dict | None = None) -> pd.DataFrame:
    """Per cell and scored log (every real log of the cell's setting): the outcome of ``rule`` (see the module
    docstring, point 2): ``status`` (one of :data:`OUTCOMES`) and ``detail``, the chosen values, the scores there (NaN
    unless scored), ``n_seeds`` / ``n_failed`` / ``n_running`` of the chosen configuration on the log, ``run_ids``
    (the finished runs whose mean is the score), ``scored_ids`` (every counted run of the chosen configuration on the
    log) and ``selection_ids`` (every run the rule looked at to choose).  In a cell whose safety settings were chosen
    on the validation logs (:func:`safety_choices`, point 3) the rule chooses only among the configurations at the
    chosen values, and ``detail`` says so (``safety``: those choices when the caller has them already, else they are
    computed here).  Raises :class:`LeakageError` (the guard)."""
    if rule not in RULES:
        raise ValueError(f"select: rule must be one of {RULES}, got '{rule}'")
    hps = list(hps)
    pl = _keyed(pl, hps)
    safety = safety_choices(pl, hps) if safety is None else safety
    out = []
    for setting, gs in pl.groupby("setting", dropna=False):
        scored_logs = sorted(set(gs[(gs.log_role == "real") & (gs.selection_for == "")].real_log))
        for cell, g in gs.groupby(CELL, dropna=False):
            choice = safety.get(tuple(cell), {})
            said = safety_text(choice)
            if said:
                g = _at_safety(g, choice["chosen"])
            for log in scored_logs:
                o = _select_one(cell, g, log, hps, rule)
                if said and o["status"] != NOT_APPLICABLE:
                    o["detail"] = "; ".join(x for x in (o["detail"], said) if x)
                out.append(o)
    return pd.DataFrame(out, columns=CELL + ["real_log", "rule", "status", "detail"] + hps + list(SCORES) + _SEL_COLS)


def baseline_of(cells: pd.DataFrame) -> dict:
    """setting -> the baseline cell key: arm ``none`` with fixed step sizes (else ``none`` with any learner)."""
    out = {}
    for setting, g in cells.groupby("setting"):
        b = g[(g.arm == BASELINE_ARM) & (g.learner == "fixed")]
        b = b if len(b) else g[g.arm == BASELINE_ARM]
        if len(b):
            out[setting] = tuple(b.iloc[0][CELL])
    return out


RATIO_COLS = CELL + ["real_log", "status", "status_base", "auc", "auc_base", "auc_ratio", "final", "final_base",
                     "jumpstart", "jumpstart_base", "jumpstart_gain", "asymptotic_gain", "run_ids", "run_ids_base"]


def ratios(sel: pd.DataFrame, keep_unpaired: bool = False) -> pd.DataFrame:
    """Per cell (but the baseline) and real log where both the arm and the baseline were scored (``status`` =
    ``scored`` for both, the baseline's AUC > 0): the arm's scores and the baseline's at each one's selected values,
    ``auc_ratio`` = AUC(arm) / AUC(baseline), and the differences baseline - arm of jumpstart and final NRMSE (> 0:
    the arm is better).  ``keep_unpaired``: also the other (cell, log) pairs, with NaN numbers and both statuses."""
    base_key = baseline_of(sel)
    rows = []
    for setting, key in base_key.items():
        b = sel[(sel[CELL].apply(tuple, axis=1) == key)].set_index("real_log")
        for cell, g in sel[sel.setting == setting].groupby(CELL, dropna=False):
            if tuple(cell) == key:
                continue
            for _, r in g.iterrows():
                bb = b.loc[r.real_log] if r.real_log in b.index else None
                sb = bb.status if bb is not None else MISSING
                paired = r.status == SCORED and sb == SCORED and bb.auc > 0
                if not paired and not keep_unpaired:
                    continue
                nan = float("nan")
                g_ = (lambda x, col: x[col] if x is not None and paired else nan)
                rows.append({**dict(zip(CELL, cell)), "real_log": r.real_log, "status": r.status,
                             "status_base": sb if sb != SCORED or bb.auc > 0 else "baseline AUC not positive",
                             "auc": g_(r, "auc"), "auc_base": g_(bb, "auc"),
                             "auc_ratio": r.auc / bb.auc if paired else nan, "final": g_(r, "final"),
                             "final_base": g_(bb, "final"), "jumpstart": g_(r, "jumpstart"),
                             "jumpstart_base": g_(bb, "jumpstart"),
                             "jumpstart_gain": bb.jumpstart - r.jumpstart if paired else nan,
                             "asymptotic_gain": bb.final - r.final if paired else nan,
                             "run_ids": r.run_ids if paired else [],
                             "run_ids_base": bb.run_ids if paired else []})
    return pd.DataFrame(rows, columns=RATIO_COLS)


def interval(values, level: float = 0.95, seed: int = 0) -> dict:
    """Mean over the units (logs) with a Student-t interval and a bootstrap percentile interval; ``n``.  With one
    unit the intervals are NaN; with identical values the bootstrap interval is the value itself."""
    from scipy import stats  # heavy: only where the statistic is computed

    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    m, lo, hi = mean_ci(x, level)
    b_lo = b_hi = float("nan")
    if x.size >= 2:
        if np.ptp(x) == 0:
            b_lo = b_hi = float(x[0])
        else:
            res = stats.bootstrap((x,), np.mean, confidence_level=level, n_resamples=10_000, method="percentile",
                                  random_state=np.random.default_rng(seed))
            b_lo, b_hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
    return {"mean": m, "ci_low": lo, "ci_high": hi, "boot_low": b_lo, "boot_high": b_hi, "n": int(x.size)}


def smooth(y: np.ndarray, k: int) -> np.ndarray:
    """Centred running mean over ``k`` windows (fewer at the ends)."""
    y = np.asarray(y, dtype=float)
    if k <= 1 or y.size == 0:
        return y
    c = np.concatenate([[0.0], np.cumsum(y)])
    i = np.arange(y.size)
    lo, hi = np.maximum(0, i - k // 2), np.minimum(y.size, i + k // 2 + 1)
    return (c[hi] - c[lo]) / (hi - lo)


def windows_for(t_s: np.ndarray, seconds: float) -> int:
    """How many learning-curve windows span ``seconds`` (at least 1)."""
    t_s = np.asarray(t_s, dtype=float)
    step = float(np.median(np.diff(t_s))) if t_s.size > 1 else 1.0
    return max(1, int(round(seconds / step))) if step > 0 else 1


def time_to_threshold(t_s: np.ndarray, curve: np.ndarray, threshold: float, tolerance: float = 0.10,
                      smooth_s: float = SMOOTH_S) -> tuple[float, bool]:
    """Seconds of data until the NRMSE curve, smoothed over ``smooth_s`` seconds of windows (the ripple of a periodic
    behaviour -- a spinning robot faces the wall once a turn -- would otherwise decide), falls to ``threshold``
    (within ``tolerance``) and stays there: the end time of the first window from which every later smoothed value
    is <= threshold * (1 + tolerance).  A curve that never gets there is censored: ``(t_s[-1], False)``, the log's
    length, which is a lower bound on its true time (it would have got there later, if ever).  What that does to a
    saving 1 - t_arm / t_baseline depends on which side is censored: :func:`saving_bound`."""
    t_s = np.asarray(t_s, dtype=float)
    y = smooth(curve, windows_for(t_s, smooth_s))
    if y.size == 0:
        return float("nan"), False
    above = np.flatnonzero(y > threshold * (1.0 + tolerance))
    if above.size == 0:
        return float(t_s[0]), True
    i = above[-1] + 1
    return (float(t_s[i]), True) if i < y.size else (float(t_s[-1]), False)


def saving_bound(arm_reached, base_reached) -> str:
    """What the mean of the savings s = 1 - t_arm / t_base over logs is, given per log whether each curve reached the
    threshold (a censored time is the log's length, a lower bound on the true time T >= t):

    * nothing censored: ``exact``;
    * only arms censored (on some logs): T_arm >= t_arm, so s shown >= true s: an ``upper`` bound;
    * only baselines censored: T_base >= t_base, so s shown <= true s: a ``lower`` bound;
    * both kinds (on one log or on different logs): ``undetermined``.

    Logs where neither reached it carry no saving at all; :func:`robot_time_saved` leaves them out."""
    a = np.asarray(arm_reached, dtype=bool)
    b = np.asarray(base_reached, dtype=bool)
    arm_c, base_c = bool((~a).any()), bool((~b).any())
    return "undetermined" if arm_c and base_c else "upper" if arm_c else "lower" if base_c else "exact"


def robot_time_saved(t_arm, arm_reached, t_base, base_reached) -> dict:
    """The robot time saved per log, s = 1 - t_arm / t_base, over the logs where at least one curve reached the
    threshold and t_base > 0 (a log where neither did says nothing about a saving: it is counted in
    ``censored_both`` and left out): :func:`interval` of s, the censoring counts ``censored_arm`` (only the arm never
    reached it), ``censored_base`` (only the baseline), ``censored_both``, ``censored`` (their sum) and ``bound``
    (:func:`saving_bound` of the logs used)."""
    ta, tb = np.asarray(t_arm, dtype=float), np.asarray(t_base, dtype=float)
    a, b = np.asarray(arm_reached, dtype=bool), np.asarray(base_reached, dtype=bool)
    both = ~a & ~b
    use = ~both & (tb > 0)
    s = 1.0 - ta[use] / tb[use]
    counts = {"censored_arm": int((~a & b).sum()), "censored_base": int((a & ~b).sum()),
              "censored_both": int(both.sum())}
    return {**interval(s), **counts, "censored": sum(counts.values()), "bound": saving_bound(a[use], b[use])}


def final_level(t_s: np.ndarray, curve: np.ndarray, smooth_s: float = SMOOTH_S, share: float = 0.10) -> float:
    """The final NRMSE of a curve: the mean over its last ``smooth_s`` seconds or last ``share`` of windows, whichever
    is more (at least one window)."""
    y = np.asarray(curve, dtype=float)
    n = max(1, windows_for(t_s, smooth_s), int(round(share * y.size)))
    return float(np.mean(y[-n:])) if y.size else float("nan")
