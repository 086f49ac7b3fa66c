"""How each arm's settings were chosen: by the protocol's rule, or fixed in the config -- and a flag for a sweep whose
runs differ in a setting the protocol does not select.

A reported ratio is held out only as far as every setting behind it was: selected by the rule without the scored log
(leave-one-log-out over the swept grid, ``transfer.report.stats``), or fixed before any scored log was read.  The
runs say what each setting was (their MLflow params); this module sorts them, per cell (setting, arm, sim domain,
learner), into

* **selected**: the swept hyperparameters (``stats.swept``) that vary among the cell's runs, chosen per scored log by
  the rule (a swept one that does not vary in the cell is fixed there) -- a safety setting (``stats.SAFETY_SETTINGS``)
  chosen by its worst case on the validation scenes (``stats.safety_choice``) is listed with those scenes instead;
* **fixed**: an arm setting (``learner.*``, ``adviser.*``, ``reflex.*``; for the arm ``none`` only ``learner.*``, the
  adviser settings of the other arms only where they apply: ``adviser.bank.*`` for ``bank`` / ``safe``) with one value
  in all of the cell's counted runs: set by the config, not by the protocol (when it was set, and on what, the config
  has to say);
* **unselected, varying**: an arm setting with two or more values among the cell's counted runs that the rule does not
  select (not swept as a hyperparameter): the sweep compares settings some other way -- by hand, after looking --
  and the report flags it (``differences``).

The protocol's own per-fold settings (``adviser.logs``, ``adviser.logs_loo``: the logs a leave-one-out fold's advisers
are trained on) and bookkeeping (``adviser.register``, ``adviser.uri``) are neither.
"""
from __future__ import annotations

from typing import Sequence

import pandas as pd

from transfer.report import stats

__all__ = ["arm_settings", "chosen_on", "differences", "PER_FOLD", "LOO", "WORST_CASE"]

LOO = "leave one log out (chosen on the other real logs)"  # what the headline rule chose a swept setting on
WORST_CASE = "worst case on the validation scenes ({logs})"  # what a safety setting was chosen on (stats, point 3)

PREFIXES = ("learner.", "adviser.", "reflex.")
PER_FOLD = ("adviser.logs", "adviser.logs_loo")  # the protocol varies them per leave-one-out fold
BOOKKEEPING = ("adviser.register", "adviser.uri", "adviser.arm", "adviser.source")
BANK_ARMS = ("bank", "safe")


def _applies(setting: str, arm: str) -> bool:
    if setting.startswith("learner."):
        return True
    if arm == "none":
        return False
    if setting.startswith("adviser.bank."):
        return arm in BANK_ARMS
    return True


def arm_settings(runs: pd.DataFrame, arm: str) -> list[str]:
    """The arm's settings among the runs' params (``params.<setting>`` columns), sorted."""
    out = []
    for c in runs.columns:
        if not c.startswith("params."):
            continue
        s = c[len("params."):]
        if s.startswith(PREFIXES) and s not in PER_FOLD + BOOKKEEPING and _applies(s, arm):
            out.append(s)
    return sorted(out)


def _values(g: pd.DataFrame, setting: str) -> list[str]:
    col = g[f"params.{setting}"]
    return sorted({str(v) for v in col if not (isinstance(v, float) and pd.isna(v)) and v is not None})


def chosen_on(runs: pd.DataFrame, hps: Sequence[str], cell_cols: Sequence[str], rule_text: str = LOO,
              safety: dict | None = None) -> list[dict]:
    """Per cell: ``{cell columns..., "selected": {hp: rule_text}, "fixed": {setting: value},
    "unselected_varying": {setting: [values]}}`` over ``runs`` (the counted runs, one per point).  ``safety``: {cell
    (a tuple of ``cell_cols`` values): ``stats.safety_choice``}; a safety setting it chose is "selected" on
    :data:`WORST_CASE`."""
    hps = list(hps)
    safety = safety or {}
    out = []
    for key, g in runs.groupby(list(cell_cols), dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        row = dict(zip(cell_cols, key))
        arm = str(row.get("arm", ""))
        fixed, varying = {}, {}
        # a swept setting is selected in the cells where it varies; in the others it is fixed (the bank's eta in the
        # runs of arm none); a list setting's flattened items (adviser.bank.also.0.arena) go with it
        selected = [h for h in hps if h in g and g[h].map(stats.hp_value).nunique(dropna=True) > 1]
        lists = [h for h in hps if h in stats.LIST_SETTINGS]
        for h in lists:
            if h not in selected and h in g and _applies(h, arm):
                vals = sorted({str(v) for v in g[h] if stats.has_value(v)})
                if len(vals) == 1:
                    fixed[h] = vals[0]
        for s in arm_settings(g, arm):
            if s in selected or any(s.startswith(h + ".") for h in lists):
                continue
            vals = _values(g, s)
            if len(vals) == 1:
                fixed[s] = vals[0]
            elif len(vals) > 1:
                varying[s] = vals
        row.update({"selected": {h: _chosen_by(h, safety.get(key), rule_text) for h in selected}, "fixed": fixed,
                    "unselected_varying": varying})
        out.append(row)
    return out


def _chosen_by(h: str, safety: dict | None, rule_text: str) -> str:
    """What a selected setting was chosen on: the validation scenes for a safety setting chosen there, else the
    rule's text."""
    if safety and safety.get("status") == stats.CHOSEN and h in safety.get("chosen", {}):
        return WORST_CASE.format(logs=", ".join(safety["validation_logs"]))
    return rule_text


def differences(chosen: list[dict], label) -> list[str]:
    """One warning per cell whose runs differ in settings the protocol does not select; ``label(row)``: the cell's
    name in the report."""
    out = []
    for row in chosen:
        v = row["unselected_varying"]
        if v:
            what = "; ".join(f"{s} in {{{', '.join(vals[:4])}{', ...' if len(vals) > 4 else ''}}}"
                             for s, vals in sorted(v.items()))
            out.append(f"the runs of {label(row)} differ in {len(v)} setting(s) that the protocol does not select "
                       f"({what}): its figure compares them by some other rule than leave-one-log-out")
    return out
