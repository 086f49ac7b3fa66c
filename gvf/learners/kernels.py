"""Fused row kernels for the Horde's step (numba): each reads or updates the rows of the active features in one pass
over memory, where numpy's fancy indexing would gather into a temporary, operate, and scatter back.

Rows of ``W`` are features, columns GVFs; ``idx`` holds distinct feature indices.
"""
from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["rows_sum", "rows_add", "rows_add_outer", "add_outer", "index_problem", "group_stream", "group_predict"]

_opts = dict(cache=True, nogil=True, fastmath=False, boundscheck=False)


@nb.njit(**_opts)
def rows_sum(W, idx, out):
    """out[:] = sum_j W[idx[j], :]  (accumulated in float64)."""
    n = W.shape[1]
    for i in range(n):
        out[i] = 0.0
    for j in idx:
        for i in range(n):
            out[i] += W[j, i]
    return out


@nb.njit(**_opts)
def rows_add(W, idx, v):
    """W[idx[j], :] += v  for every j."""
    n = W.shape[1]
    for j in idx:
        for i in range(n):
            W[j, i] += v[i]


@nb.njit(**_opts)
def rows_add_outer(W, idx, u, v):
    """W[idx[j], :] += u[j] * v  for every j."""
    n = W.shape[1]
    for k in range(idx.shape[0]):
        j = idx[k]
        uj = u[k]
        for i in range(n):
            W[j, i] += uj * v[i]


@nb.njit(**_opts)
def add_outer(W, u, v):
    """W += outer(u, v), in place, skipping rows with u == 0."""
    n = W.shape[1]
    for j in range(W.shape[0]):
        uj = u[j]
        if uj != 0.0:
            for i in range(n):
                W[j, i] += uj * v[i]


@nb.njit(cache=True, nogil=True)
def index_problem(idx, n):
    """Why ``idx`` is not a valid set of active feature indices in [0, n): 0 valid, 1 an index outside [0, n), 2 an
    index repeated.  One pass when ``idx`` is strictly increasing (as the feature specs produce it), else a sorted
    copy; ~0.5 us for 45 indices, where the numpy checks took ~5 us."""
    prev = -1
    increasing = True
    for k in range(idx.shape[0]):
        j = idx[k]
        if j < 0 or j >= n:
            return 1
        if j <= prev:
            increasing = False
        prev = j
    if increasing:
        return 0
    s = np.sort(idx)
    for k in range(1, s.shape[0]):
        if s[k] == s[k - 1]:
            return 2
    return 0


@nb.njit(**_opts)
def _value(W, a, P, direct, idx, out):
    """theta^T phi of a trace group for the active ``idx``: sum_j W[j, :] (+ (sum_j a_j) P unless direct)."""
    rows_sum(W, idx, out)
    if not direct:
        s = 0.0
        for j in idx:
            s += a[j]
        for i in range(out.shape[0]):
            out[i] += s * P[i]
    return out


@nb.njit(**_opts)
def group_stream(W, a, P, scale, rho, limit, gamma, beta, m, replacing, rows, C, prev, has_prev, Y):
    """A stream of TD(lambda) steps of one trace group of :class:`gvf.learners.horde.Horde` (accumulating or
    replacing traces; ``Horde._step_group`` step for step, the same updates in the same order), then the group's
    prediction after each step.

    ``rows`` (T, k): the active features phi_t; ``C`` (T, n): c_t; ``has_prev``: the stream continues from ``prev``
    (phi of the step before rows[0]), so the first transition is prev -> rows[0] with C[0]; else Y[0] is the
    prediction on rows[0] before any update and the transitions start at t = 1.  ``W``, ``a``, ``P`` are updated in
    place; returns ``(scale, bad)``: the new rho^(t-E) and the first row whose TD error or prediction is not finite
    (-1 if none; the caller restores the state and repeats the steps one by one to raise the error).

    Per transition t-1 -> t (A = phi_{t-1}, B = phi_t, s = 1 / max(1, |A|), sc = rho^(t-E)), the module docstring of
    ``horde.py``: the trace bump (accumulating e_t = rho e_{t-1} + alpha_t phi_t, Eq. 3, or replacing) at A with
    W[A] -= da P; delta_t = beta c_t + gamma theta^T phi_t - theta^T phi_{t-1} (Eqs. 1-2); P += sc m delta (Eq. 4);
    sc *= rho, and the epoch moves (W += a P, a *= sc, P = 0) once sc limit < 1.  ``rho = 0``: theta[A] += s m delta.
    """
    T = rows.shape[0]
    n = W.shape[1]
    direct = rho == 0.0
    v_t = np.empty(n)
    v_tp1 = np.empty(n)
    bump = np.empty(n)
    bad = -1
    start = 0
    if not has_prev:
        _value(W, a, P, direct, rows[0], v_tp1)
        for i in range(n):
            Y[0, i] = v_tp1[i]
            if not np.isfinite(v_tp1[i]):
                bad = 0
        start = 1
        if bad >= 0:
            return scale, bad
    for t in range(start, T):
        A = prev if t == 0 else rows[t - 1]
        B = rows[t]
        s = 1.0 / max(1, A.shape[0])
        if direct:
            rows_sum(W, A, v_t)
            rows_sum(W, B, v_tp1)
            for i in range(n):
                bump[i] = (s * m[i]) * (beta[i] * C[t, i] + gamma[i] * v_tp1[i] - v_t[i])
                if not np.isfinite(bump[i]):
                    bad = t
            rows_add(W, A, bump)
        else:
            _value(W, a, P, False, A, v_t)
            sc = scale
            for k in range(A.shape[0]):  # the trace bump da at A, and W[A] -= da P so theta_t is unchanged
                j = A[k]
                da = s / sc - a[j] if replacing else s / sc
                for i in range(n):
                    W[j, i] += -da * P[i]
                a[j] = s / sc if replacing else a[j] + da
            _value(W, a, P, False, B, v_tp1)
            for i in range(n):
                delta = beta[i] * C[t, i] + gamma[i] * v_tp1[i] - v_t[i]
                if not np.isfinite(delta):
                    bad = t
                P[i] += (sc * m[i]) * delta
            scale = sc * rho
            if scale * limit < 1.0:
                add_outer(W, a, P)
                for j in range(a.shape[0]):
                    a[j] *= scale
                for i in range(n):
                    P[i] = 0.0
                scale = 1.0
        _value(W, a, P, direct, B, v_tp1)
        for i in range(n):
            Y[t, i] = v_tp1[i]
            if not np.isfinite(v_tp1[i]):
                bad = t
        if bad >= 0:
            return scale, bad
    return scale, bad


@nb.njit(**_opts)
def group_predict(W, a, P, direct, rows, Y):
    """Y[t, :] = theta^T phi_t of a trace group for every row of ``rows`` (no learning)."""
    out = np.empty(W.shape[1])
    for t in range(rows.shape[0]):
        _value(W, a, P, direct, rows[t], out)
        for i in range(out.shape[0]):
            Y[t, i] = out[i]
