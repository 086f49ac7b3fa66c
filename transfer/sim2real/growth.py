r"""A bank that grows (issue 25, Deliver 3): when the bank's combined prediction explains too little of the stream,
new hypotheses are made from the stream so far and join the bank while the log plays (the bank's combination takes
members that join late: ``gvf.mixture``, "Members that join late").

This module holds the trigger: how well the bank's online combination is doing, measured causally.  At step t the
targets of steps s <= t - h_j have completed (the combination's own targets, ``gvf.mixture``),

    G_{s,j} = sum_{k=0}^{h_j-1} gamma_j^k b_j c_{s+k+1,j} + gamma_j^{h_j} yhat_{s+h_j,j},

and over the last ``window`` completed targets of each GVF j, S_t = {t - h_j - window + 1, ..., t - h_j},

    E_{t,j} = 1 - sum_{s in S_t} (yhat_{s,j} - G_{s,j})^2 / sum_{s in S_t} (G_{s,j} - mean_{S_t} G_j)^2,

the fraction of the targets' variance the combination explains there (1: exact; 0: no better than the window's mean
target, a constant; < 0: worse).  :func:`explained_online` gives E_t, the mean over GVFs (those whose targets vary
in the window), for every step; nothing at t reads a value after t.  :func:`trigger_step` is the first step at
which it is below a threshold once a warm-up has passed.
"""
from __future__ import annotations

import numpy as np

__all__ = ["completed_targets", "explained_online", "trigger_step"]


def completed_targets(y: np.ndarray, c: np.ndarray, gamma, b, h) -> np.ndarray:
    """(T, n) G_{s,j}: the h_j-step target of step s bootstrapped on ``y`` (the combination's predictions, (T, n)),
    from the cumulants ``c`` (T, n; row t: the transition t-1 -> t); NaN where it has not completed within the
    stream (s + h_j >= T)."""
    y, c = np.asarray(y, dtype=np.float64), np.asarray(c, dtype=np.float64)
    if y.ndim != 2 or c.shape != y.shape:
        raise ValueError(f"completed_targets: y and c must be (T, n) alike, got {y.shape} and {c.shape}")
    T, n = y.shape
    gamma, b, h = (np.broadcast_to(np.asarray(v, dtype=np.float64), (n,)) for v in (gamma, b, h))
    h = h.astype(np.intp)
    if np.any(h < 1):
        raise ValueError(f"completed_targets: every horizon must be >= 1, got {h}")
    G = np.full((T, n), np.nan)
    for j in range(n):
        hj = int(h[j])
        if T <= hj:
            continue
        S = T - hj  # steps s = 0 .. S-1 complete
        acc = np.zeros(S)
        for k in range(hj):  # sum_k gamma^k b c_{s+k+1}
            acc += gamma[j] ** k * b[j] * c[k + 1:k + 1 + S, j]
        G[:S, j] = acc + gamma[j] ** hj * y[hj:hj + S, j]
    return G


def explained_online(y: np.ndarray, c: np.ndarray, gamma, b, h, window: int) -> np.ndarray:
    """(T,) E_t (module docstring): the mean over GVFs of the fraction of the variance of the last ``window``
    completed targets that the combination ``y`` explains; NaN until some GVF has ``window`` completed targets that
    vary.  Causal: E_t reads y and c up to step t only."""
    if int(window) < 2:
        raise ValueError(f"explained_online: window must be >= 2 targets, got {window}")
    w = int(window)
    y = np.asarray(y, dtype=np.float64)
    G = completed_targets(y, c, gamma, b, h)
    T, n = y.shape
    h = np.broadcast_to(np.asarray(h, dtype=np.intp), (n,))
    out = np.full((T, n), np.nan)
    for j in range(n):
        e = y[:, j] - G[:, j]
        ok = np.isfinite(G[:, j])
        if ok.sum() < w:
            continue
        # rolling sums over s = t-h-w+1 .. t-h, as prefix sums over the completed targets
        g, e = np.where(ok, G[:, j], 0.0), np.where(ok, e, 0.0)
        P1, P2, Pe = (np.concatenate([[0.0], np.cumsum(v)]) for v in (g, g * g, e * e))
        t = np.arange(T)
        end = t - h[j] + 1  # one past the last completed target at t
        start = end - w
        valid = (start >= 0) & (end <= ok.sum())
        s0, s1 = start[valid], end[valid]
        sg, sgg, see = P1[s1] - P1[s0], P2[s1] - P2[s0], Pe[s1] - Pe[s0]
        var = sgg - sg * sg / w
        with np.errstate(divide="ignore", invalid="ignore"):
            ej = np.where(var > 1e-12 * np.maximum(1.0, sgg), 1.0 - see / var, np.nan)
        out[valid, j] = ej
    with np.errstate(all="ignore"):
        vals = np.where(np.isfinite(out), out, 0.0).sum(axis=1)
        cnt = np.isfinite(out).sum(axis=1)
    return np.where(cnt > 0, vals / np.maximum(cnt, 1), np.nan)


def trigger_step(explained: np.ndarray, min_step: int, threshold: float) -> int | None:
    """The first step t >= ``min_step`` at which ``explained`` (:func:`explained_online`) is below ``threshold``;
    None if there is none."""
    e = np.asarray(explained, dtype=np.float64)
    idx = np.flatnonzero((np.arange(e.size) >= int(min_step)) & np.isfinite(e) & (e < float(threshold)))
    return int(idx[0]) if idx.size else None
