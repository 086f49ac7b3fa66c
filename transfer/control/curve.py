r"""The operating curve of a threshold reflex, and the threshold a stated rule chooses on it.

A threshold reflex fires when its prediction exceeds τ.  Lower τ fires earlier and more often: more collisions
avoided, more false alarms.  For each arm (a cell of the control report without its τ: ``frozen (on the adviser)``,
``prior``, ...), run at several τ on the same seeds, the curve is one point per τ:

    x(τ) = false alarms per minute,   y(τ) = collisions avoided in the first minute,

each the mean over seeds (collisions avoided per seed s: d_s = (collisions with no reflex)_s - (collisions with the
arm at τ)_s, paired by seed, as in :mod:`transfer.control.report`), with 95 % Student-t intervals over the seeds.

**The rule** (:func:`choose_threshold`), fixed before any seed is run: on the *tuning* seeds, the τ with the most
first-minute collisions avoided (mean over seeds) among those with at most ``max_false_alarms_per_min`` false alarms
per minute (mean; default 1, the goal's bound); ties go to the larger τ (fewer firings).  When no τ meets the bound,
the one with the fewest false alarms, flagged ``meets_bound = False``.  The chosen τ is then measured on seeds held
apart from the tuning seeds (a sweep of its own).
"""
from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["curve_table", "choose_threshold", "curve_markdown", "CURVE_COLUMNS"]

CURVE_COLUMNS = ["group", "threshold", "cell", "n_seeds", "n_paired", "avoided_first_min", "avoided_first_min_ci_low",
                 "avoided_first_min_ci_high", "reduction_first_min", "false_alarms_per_min",
                 "false_alarms_per_min_ci_low", "false_alarms_per_min_ci_high", "firings_per_min", "avoided_per_min",
                 "avoided_per_min_ci_low", "avoided_per_min_ci_high"]


def curve_table(table: pd.DataFrame) -> pd.DataFrame:
    """The report's rows of the arms run at two or more thresholds (``group``: the cell without τ), one row per
    (arm, τ), sorted by arm and τ.  Empty when no arm has two thresholds."""
    if "group" not in table or "threshold" not in table:
        return pd.DataFrame(columns=CURVE_COLUMNS)
    t = table[np.isfinite(table["threshold"].to_numpy(float))]
    many = t.groupby("group")["threshold"].nunique()
    t = t[t["group"].isin(many[many > 1].index)]
    cols = [c for c in CURVE_COLUMNS if c in t]
    return t[cols].sort_values(["group", "threshold"]).reset_index(drop=True)


def choose_threshold(curve: pd.DataFrame, max_false_alarms_per_min: float = 1.0) -> dict:
    """Per arm, the τ the rule of the module docstring chooses: ``{group: {"threshold", "avoided_first_min",
    "false_alarms_per_min", "meets_bound", "n_seeds", "rule"}}``."""
    out = {}
    for group, g in curve.groupby("group"):
        fa = g["false_alarms_per_min"].to_numpy(float)
        av = g["avoided_first_min"].to_numpy(float)
        tau = g["threshold"].to_numpy(float)
        ok = np.isfinite(fa) & (fa <= max_false_alarms_per_min) & np.isfinite(av)
        if ok.any():
            best = max(np.flatnonzero(ok), key=lambda i: (av[i], tau[i]))
        else:
            best = min(range(len(g)), key=lambda i: (fa[i] if np.isfinite(fa[i]) else np.inf, -tau[i]))
        out[group] = {"threshold": float(tau[best]), "avoided_first_min": float(av[best]),
                      "false_alarms_per_min": float(fa[best]), "meets_bound": bool(ok.any()),
                      "n_seeds": int(g["n_seeds"].iloc[best]),
                      "rule": f"most first-minute collisions avoided with <= {max_false_alarms_per_min:g} false "
                              f"alarms per minute (means over seeds); ties: the larger threshold"}
    return out


def _ci(r, k: str) -> str:
    v, lo, hi = (r.get(k, np.nan), r.get(k + "_ci_low", np.nan), r.get(k + "_ci_high", np.nan))
    if not np.isfinite(v):
        return "–"
    return f"{v:.2f} [{lo:.2f}, {hi:.2f}]" if np.isfinite(lo) else f"{v:.2f}"


def curve_markdown(curve: pd.DataFrame, chosen: dict, max_false_alarms_per_min: float) -> list[str]:
    """The report's section: the table of the curve and the chosen threshold per arm."""
    if curve.empty:
        return []
    lines = ["", "## Operating curve", "",
             f"Each arm at several thresholds τ on the same seeds; collisions avoided paired by seed with no reflex. "
             f"Chosen per arm: the most first-minute collisions avoided with at most {max_false_alarms_per_min:g} "
             f"false alarms per minute (means over these seeds; ties: the larger τ).", "",
             "| arm | τ | seeds | avoided, 1st min | reduction, 1st min | false alarms / min | firings / min "
             "| avoided / min |", "|---|---|---|---|---|---|---|---|"]
    for _, r in curve.iterrows():
        mark = " **(chosen)**" if chosen.get(r["group"], {}).get("threshold") == r["threshold"] else ""
        red = r.get("reduction_first_min", np.nan)
        lines.append(f"| {r['group']} | {r['threshold']:g}{mark} | {int(r['n_seeds'])} | {_ci(r, 'avoided_first_min')} "
                     f"| {'–' if not np.isfinite(red) else f'{100 * red:.0f} %'} | {_ci(r, 'false_alarms_per_min')} "
                     f"| {r.get('firings_per_min', np.nan):.2f} | {_ci(r, 'avoided_per_min')} |")
    lines.append("")
    for group, c in chosen.items():
        lines.append(f"- {group}: τ = {c['threshold']:g} ({c['avoided_first_min']:.2f} avoided in the first minute, "
                     f"{c['false_alarms_per_min']:.2f} false alarms per minute"
                     + ("" if c["meets_bound"] else f"; no τ meets the bound of {max_false_alarms_per_min:g}: the one "
                                                   f"with the fewest false alarms") + ")")
    return lines
