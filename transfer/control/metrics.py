r"""What an episode of prediction-driven control achieved, from its per-packet arrays.

* a **collision** is a bump onset: a packet with a bumper closed after one with none (packet 0 counts if closed);
* minute m (m = 1, 2, ...) holds the packets k with (m - 1) 60 s <= k dt < m 60 s; a rate is per minute of the time
  the bin covers (the last bin may be shorter);
* a **firing** is logged with its packet, time, the watched prediction and the threshold, whether a bumper was closed
  at that packet (``in_contact``: the reflex fired on a bump, not before it), what followed in the episode
  (``bump_within_horizon``: a bumper closed in the next H packets, H = the reflex's horizon) and, with the
  counterfactual, what driving forward would have given (``cf_bump``, ``cf_first_s``);
* a **false alarm** is a firing after which driving forward would not have bumped within the horizon;
* a firing **prevented** a bump when driving forward would have bumped within the horizon, the episode did not, and
  no bumper was closed when it fired; ``first_prevented_s`` is the time of the first such firing (the time until the
  reflex first prevents a bump).  Counted per firing this overcounts (the response outlasts the horizon, so "the
  episode did not bump" is nearly automatic, and repeated firings at one wall each count): it is a diagnostic;
  collisions avoided are the paired difference from no reflex (``transfer.control.report``);
* an **approach** is the stretch of packets from the end of one contact episode (a bumper opens) to the end of the
  next one (or the end of the episode): firing ``i``'s approach is the number of contact episodes that ended at or
  before its packet.  ``cf_bump_approaches`` counts the approaches with at least one firing out of contact whose
  counterfactual bumped -- "the counterfactual would have bumped", once per approach (a lower bound: two walls
  avoided with no contact between them count once); ``cf_bump_firings`` counts such firings; the firings made while
  a bumper is closed (``firings_in_contact``, never a false alarm: forward keeps the bumper closed) are counted apart;
* where a collision **began** (:func:`collision_causes`, a threshold reflex only), from the H packets before its onset
  k: ``in_response`` when the reflex decided any of them (its back-off or turn ran into something, or the collision
  came as it ended), else ``missed`` when the robot drove forward into it (the behaviour's forward command at k-1)
  and the watched prediction stayed below the threshold over all of them (the prediction did not see it coming),
  else ``other`` (the behaviour turning or backing into something; or forward with the prediction at or above the
  threshold without a firing).  The three partition the collisions.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

__all__ = ["onsets", "contact_ends", "firing_table", "episode_metrics", "minute_bins", "prediction_error", "FIRING_COLUMNS",
           "collision_causes", "CAUSES"]

CAUSES = ("in_response", "missed", "other")

FIRING_COLUMNS = ["k", "t_s", "minute", "value", "threshold", "in_contact", "approach", "bump_within_horizon",
                  "cf_bump", "cf_first_s", "false_alarm", "prevented"]


def onsets(bump: np.ndarray) -> np.ndarray:
    """Packets where a bumper closes (rising edges of ``bump``; packet 0 if closed)."""
    b = np.asarray(bump, dtype=bool)
    return np.flatnonzero(b & ~np.concatenate([[False], b[:-1]]))


def contact_ends(bump: np.ndarray) -> np.ndarray:
    """Packets where a contact episode has ended: a bumper open after one closed (falling edges of ``bump``)."""
    b = np.asarray(bump, dtype=bool)
    return np.flatnonzero(~b & np.concatenate([[False], b[:-1]]))


def minute_bins(n: int, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(minute of each packet, 1-based; the length in minutes of each bin)."""
    minute = (np.arange(n) * period_s // 60.0).astype(np.int64) + 1
    m = int(minute[-1]) if n else 0
    length = np.array([min(60.0, n * period_s - 60.0 * (i - 1)) / 60.0 for i in range(1, m + 1)])
    return minute, length


def firing_table(firings: list, bump: np.ndarray, value: np.ndarray, threshold: float, horizon: int,
                 period_s: float) -> pd.DataFrame:
    """One row per firing (:data:`FIRING_COLUMNS`); ``firings``: ``[{"k", "cf_first"}]`` (cf_first: packets to
    the first bump of the counterfactual, -1 for none, None when it was not run)."""
    b = np.asarray(bump, dtype=bool)
    ends = contact_ends(b)
    rows = []
    for f in firings:
        k, cf = int(f["k"]), f.get("cf_first")
        known = cf is not None
        cf_bump = bool(known and cf > 0)
        factual = bool(b[k + 1:k + 1 + horizon].any())
        rows.append({"k": k, "t_s": k * period_s, "minute": int(k * period_s // 60.0) + 1,
                     "value": float(value[k]), "threshold": float(threshold), "in_contact": bool(b[k]),
                     "approach": int(np.searchsorted(ends, k, side="right")),
                     "bump_within_horizon": factual, "cf_bump": cf_bump if known else None,
                     "cf_first_s": (cf * period_s if cf_bump else None) if known else None,
                     "false_alarm": (not cf_bump) if known else None,
                     "prevented": (cf_bump and not factual and not b[k]) if known else None})
    return pd.DataFrame(rows, columns=FIRING_COLUMNS)


def collision_causes(bump: np.ndarray, by: np.ndarray, action: np.ndarray, value: np.ndarray, threshold: float,
                     horizon: int, period_s: float, reflex: int = 1, forward: int = 0) -> pd.DataFrame:
    """One row per collision (onset k): ``k``, ``t_s``, ``minute``, ``cause`` (one of :data:`CAUSES`, module
    docstring), ``max_value`` (the watched prediction's largest value over the ``horizon`` packets before k).
    ``by``, ``action``, ``value``: the decision made on each packet (who decided: ``reflex`` for the reflex; the action
    code, ``forward`` for driving forward) and the watched prediction there."""
    b = np.asarray(bump, dtype=bool)
    by, action, value = np.asarray(by), np.asarray(action), np.asarray(value, dtype=float)
    rows = []
    for k in onsets(b):
        lo = max(0, k - int(horizon))
        w = slice(lo, k)
        top = float(np.max(value[w])) if k > lo else float("nan")
        if k > lo and np.any(by[w] == reflex):
            cause = "in_response"
        elif k > 0 and action[k - 1] == forward and top < threshold:  # (the reflex decided none of [lo, k))
            cause = "missed"
        else:
            cause = "other"
        rows.append({"k": int(k), "t_s": k * period_s, "minute": int(k * period_s // 60.0) + 1, "cause": cause,
                     "max_value": top})
    return pd.DataFrame(rows, columns=["k", "t_s", "minute", "cause", "max_value"])


def episode_metrics(bump: np.ndarray, period_s: float, fired: pd.DataFrame, causes: pd.DataFrame | None = None) -> dict:
    """The ``control/*`` metrics of an episode (the summary's and the MLflow run's); with ``causes``
    (:func:`collision_causes`), also ``control/collisions_<cause>`` and ``control/collisions_<cause>_first_min``."""
    n = len(bump)
    minute, length = minute_bins(n, period_s)
    on = onsets(bump)
    out = {"control/duration_s": n * period_s, "control/collisions": float(len(on)),
           "control/collisions_first_min": float(np.sum(minute[on] == 1)) if n else 0.0,
           "control/collisions_per_min": len(on) / (n * period_s / 60.0) if n else float("nan"),
           "control/firings": float(len(fired))}
    for m in range(1, len(length) + 1):
        out[f"control/collisions_per_min/{m}"] = float(np.sum(minute[on] == m)) / length[m - 1]
        out[f"control/firings_per_min/{m}"] = float(np.sum(fired["minute"] == m)) / length[m - 1] if len(fired) \
            else 0.0
    known = fired.dropna(subset=["false_alarm"]) if len(fired) else fired
    minutes = n * period_s / 60.0
    if len(fired) and len(known) < len(fired):  # the counterfactual was not run: false alarms are unknown
        out.update({"control/false_alarms": float("nan"), "control/false_alarms_per_min": float("nan"),
                    "control/prevented": float("nan"), "control/first_prevented_s": float("nan")})
    else:
        fa = int(known["false_alarm"].astype(bool).sum()) if len(known) else 0
        prevented = known[known["prevented"].astype(bool)] if len(known) else known
        out.update({"control/false_alarms": float(fa), "control/false_alarms_per_min": fa / minutes if n else math.nan,
                    "control/prevented": float(len(prevented)),
                    "control/first_prevented_s": float(prevented["t_s"].iloc[0]) if len(prevented) else math.nan})
        for m in range(1, len(length) + 1):
            out[f"control/false_alarms_per_min/{m}"] = float(
                known["false_alarm"].astype(bool)[known["minute"] == m].sum()) / length[m - 1] if len(known) else 0.0
    out["control/firings_per_min"] = len(fired) / minutes if n else math.nan
    out["control/firings_in_contact"] = float(fired["in_contact"].astype(bool).sum()) if len(fired) else 0.0
    out["control/firings_followed_by_bump"] = float(fired["bump_within_horizon"].astype(bool).sum()) if len(fired) \
        else 0.0
    if len(fired) and len(known) < len(fired):
        out["control/cf_bump_firings"] = out["control/cf_bump_approaches"] = float("nan")
    else:  # would have bumped under forward, out of contact: per firing, and once per approach
        hit = known[known["cf_bump"].astype(bool) & ~known["in_contact"].astype(bool)] if len(known) else known
        out["control/cf_bump_firings"] = float(len(hit))
        out["control/cf_bump_approaches"] = float(hit["approach"].nunique()) if len(hit) else 0.0
    if causes is not None:
        for c in CAUSES:
            mine = causes[causes["cause"] == c]
            out[f"control/collisions_{c}"] = float(len(mine))
            out[f"control/collisions_{c}_first_min"] = float(np.sum(mine["minute"] == 1))
    return out


def prediction_error(k: np.ndarray, pred: np.ndarray, truth: np.ndarray, period_s: float,
                     scale: float | None = None) -> dict:
    r"""The error of a prediction against its true return at sampled packets ``k`` (``truth``: the returns of
    :func:`transfer.control.episode.forward_return`), over the episode and per minute m:

        NRMSE_m = sqrt( mean_{k in minute m} (y_k - G_k)^2 ) / scale,   bias_m = mean_{k in minute m} (y_k - G_k),

    ``scale``: the standard deviation of the true returns over all sampled packets (default; one per episode, so that
    every prediction of the episode is scaled alike).  Returns ``{"nrmse", "bias", "scale", "n", "minutes": {m:
    {"nrmse", "bias", "n"}}}`` (also ``nrmse_from_minute_2``: the error once the first minute has been learned)."""
    k, pred, truth = np.asarray(k, dtype=np.int64), np.asarray(pred, float), np.asarray(truth, float)
    if scale is None:
        scale = float(np.std(truth)) if truth.size else float("nan")
    err = pred - truth
    minute = (k * period_s // 60.0).astype(np.int64) + 1

    def block(sel) -> dict:
        e = err[sel]
        if not e.size or not scale > 0:
            return {"nrmse": float("nan"), "bias": float("nan"), "n": int(e.size)}
        return {"nrmse": float(np.sqrt(np.mean(e ** 2)) / scale), "bias": float(np.mean(e)), "n": int(e.size)}

    out = {**block(np.ones(err.size, dtype=bool)), "scale": scale,
           "nrmse_from_minute_2": block(minute >= 2)["nrmse"]}
    out["minutes"] = {int(m): block(minute == m) for m in np.unique(minute)}
    return out
