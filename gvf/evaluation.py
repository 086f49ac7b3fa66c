r"""Evaluation against the ideal prediction, computed offline as the paper does in post-processing.

The ideal (return) for a cumulative GVF is G_t = sum_{k>=0} gamma^k c_{t+k+1}, by the backward recursion
G_t = c_{t+1} + gamma G_{t+1}; an instantaneous GVF predicts (1 - gamma) G_t.  A log of T steps ends the sum early: at
step t the terms after c_{T-1} are missing, whose share of the total weight is gamma^(T-1-t).  Steps where that
share exceeds ``EPS_TAIL`` (1 %) are masked out of every error metric; so is the last step (nothing to predict).

Learning curves are RMSE over consecutive windows of ``window`` steps, normalised by the standard deviation of the
ideal over the valid steps of the whole log (NRMSE).  Learning-speed summaries of a curve:

* ``auc``: area under the NRMSE curve with the time axis scaled to [0, 1] (the mean NRMSE over the log), so runs of
  different length compare;
* ``steps_to_10pct``: the first step after which the curve stays within 10 % of its final value (the mean of its
  last 10 % of windows, at least one);
* NRMSE at checkpoints: the window containing each checkpoint step.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["EPS_TAIL", "ideal_prediction", "valid_mask", "LearningCurve", "learning_curve", "nrmse", "td_error_ratio",
           "steps_to_within",
           "mean_ci", "paired_ratios",
           "summarize_curve"]

EPS_TAIL = 0.01


def ideal_prediction(c, gamma, form: str = "cumulative") -> np.ndarray:
    """Ideal predictions for cumulant stream(s) c: (T,) or (T, n) with gamma scalar or (n,).  Same shape as c.

    ``G[t] = sum_{k>=0} gamma^k c[t+k+1]`` truncated at the end of the log (G[T-1] = 0); times (1 - gamma) when
    ``form == "instantaneous"``.  O(T) backward recursion.
    """
    if form not in ("cumulative", "instantaneous"):
        raise ValueError(f"ideal_prediction: form must be 'cumulative' or 'instantaneous', got '{form}'")
    c = np.asarray(c, dtype=np.float64)
    gamma = np.asarray(gamma, dtype=np.float64)
    squeeze = c.ndim == 1
    C = c[:, None] if squeeze else c
    g = np.broadcast_to(gamma, (C.shape[1],)) if gamma.ndim else np.full(C.shape[1], float(gamma))
    if np.any((g < 0) | (g >= 1)):
        raise ValueError(f"ideal_prediction: gamma must lie in [0, 1), got {gamma}")
    G = np.zeros_like(C)
    acc = np.zeros(C.shape[1])
    for t in range(C.shape[0] - 2, -1, -1):
        acc = C[t + 1] + g * acc
        G[t] = acc
    if form == "instantaneous":
        G *= 1.0 - g
    return G[:, 0] if squeeze else G


def valid_mask(T: int, gamma: float, eps: float = EPS_TAIL) -> np.ndarray:
    """Steps whose truncated return misses at most ``eps`` of its weight: gamma^(T-1-t) <= eps, and t < T - 1."""
    t = np.arange(T)
    with np.errstate(divide="ignore"):
        missing = np.power(float(gamma), (T - 1 - t).astype(np.float64))
    return (missing <= eps) & (t < T - 1)


@dataclass
class LearningCurve:
    steps: np.ndarray  # (n_windows,) last step of each window
    rmse: np.ndarray
    nrmse: np.ndarray
    scale: float  # std of the ideal over the valid steps


def learning_curve(pred, ideal, mask, window: int) -> LearningCurve:
    """RMSE and NRMSE of ``pred`` against ``ideal`` over consecutive windows of ``window`` steps (masked steps left out;
    windows with no valid step are dropped)."""
    pred, ideal, mask = np.asarray(pred, float), np.asarray(ideal, float), np.asarray(mask, bool)
    if not (pred.shape == ideal.shape == mask.shape) or pred.ndim != 1:
        raise ValueError(f"learning_curve: pred, ideal, mask must be 1-D of one length, got {pred.shape}, {ideal.shape}, {mask.shape}")
    if window < 1:
        raise ValueError(f"learning_curve: window must be >= 1, got {window}")
    T = pred.size
    n = -(-T // window)
    pad = n * window - T
    err2 = np.where(mask, (pred - ideal) ** 2, 0.0)
    cnt = np.pad(mask.astype(float), (0, pad)).reshape(n, window).sum(1)
    sse = np.pad(err2, (0, pad)).reshape(n, window).sum(1)
    keep = cnt > 0
    rmse = np.sqrt(sse[keep] / cnt[keep])
    scale = float(np.std(ideal[mask])) if mask.any() else float("nan")
    steps = np.minimum(np.arange(1, n + 1) * window, T)[keep] - 1
    nr = rmse / scale if scale > 0 else np.full_like(rmse, np.nan)
    return LearningCurve(steps=steps, rmse=rmse, nrmse=nr, scale=scale)


def td_error_ratio(pred, cumulant, gamma: float, form: str = "cumulative", steps: int | None = None,
                   width: float | None = None) -> float:
    """How well a prediction stream fits the cumulant by its own TD errors, with no ideal (an online signal): the RMS
    of delta_t = b c_{t+1} + gamma y_{t+1} - y_t (Eqs. 1-2; b = 1 or 1 - gamma) over the first ``steps`` transitions,
    divided by b times ``width``, the width of the cumulant's range (default: its range over those steps).  A
    prediction consistent with the cumulant scores near 0; one that is off by the whole range scores about 1 (a
    constant prediction off by a share x of the range scores about x (1 - gamma) / b)."""
    y, c = np.asarray(pred, float), np.asarray(cumulant, float)
    if y.shape != c.shape or y.ndim != 1:
        raise ValueError(f"td_error_ratio: pred and cumulant must be 1-D of one length, got {y.shape}, {c.shape}")
    b = 1.0 if form == "cumulative" else 1.0 - gamma
    k = y.size - 1 if steps is None else min(int(steps), y.size - 1)
    if k < 1:
        return float("nan")
    delta = b * c[1:k + 1] + gamma * y[1:k + 1] - y[:k]
    w = float(np.ptp(c[: k + 1])) if width is None else float(width)
    return float(np.sqrt(np.mean(delta ** 2)) / (b * w)) if w > 0 else float("nan")


def nrmse(pred, ideal, mask, start: int = 0, scale: float | None = None) -> float:
    """NRMSE over the valid steps from ``start`` on; normalised by ``scale`` (default: std of the ideal over all
    valid steps)."""
    pred, ideal, mask = np.asarray(pred, float), np.asarray(ideal, float), np.asarray(mask, bool)
    if scale is None:
        scale = float(np.std(ideal[mask])) if mask.any() else float("nan")
    m = mask.copy()
    m[:start] = False
    if not m.any() or not scale > 0:
        return float("nan")
    return float(np.sqrt(np.mean((pred[m] - ideal[m]) ** 2)) / scale)


def steps_to_within(curve: LearningCurve, frac: float = 0.10) -> int:
    """First step after which the NRMSE curve stays within ``frac`` of its final value."""
    y = curve.nrmse
    if y.size == 0:
        return -1
    tail = max(1, int(round(0.1 * y.size)))
    final = float(np.mean(y[-tail:]))
    ok = np.abs(y - final) <= frac * final
    bad = np.flatnonzero(~ok)
    first = 0 if bad.size == 0 else bad[-1] + 1
    if first >= y.size:
        return int(curve.steps[-1])
    return int(curve.steps[first - 1] + 1) if first > 0 else 0


def summarize_curve(curve: LearningCurve, checkpoints=()) -> dict:
    """auc, steps_to_10pct, final NRMSE and NRMSE at each checkpoint step (those inside the log)."""
    y = curve.nrmse
    out = {"auc": float(np.mean(y)) if y.size else float("nan"), "steps_to_10pct": steps_to_within(curve, 0.10),
           "final": float(y[-1]) if y.size else float("nan")}
    for cp in checkpoints:
        i = np.searchsorted(curve.steps, cp)
        if y.size and cp <= curve.steps[-1]:
            out[f"at_{int(cp)}"] = float(y[min(i, y.size - 1)])
    return out


def mean_ci(values, level: float = 0.95) -> tuple[float, float, float]:
    """Mean and a two-sided Student-t confidence interval of the mean: (mean, low, high).  One value: (v, nan, nan)."""
    from scipy import stats  # heavy (~0.5 s to import): only the intervals of a report or a benchmark need it

    x = np.asarray(values, dtype=np.float64)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return float("nan"), float("nan"), float("nan")
    m = float(x.mean())
    if x.size < 2:
        return m, float("nan"), float("nan")
    half = float(stats.t.ppf(0.5 + level / 2, df=x.size - 1) * x.std(ddof=1) / np.sqrt(x.size))
    return m, m - half, m + half


def paired_ratios(arm: dict, base: dict) -> dict:
    """Per pair key (e.g. (real_log, seed)) the ratio arm / base of a learning-speed figure (e.g. AUC of NRMSE);
    pairs missing on either side are left out."""
    return {k: arm[k] / base[k] for k in sorted(set(arm) & set(base), key=str) if base[k] and np.isfinite(base[k])}
