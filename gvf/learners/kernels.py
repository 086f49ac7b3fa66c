"""Fused row kernels for the Horde's step (numba): each reads or updates the rows of the active features in one pass
over memory, where numpy's fancy indexing would gather into a temporary, operate, and scatter back.

Rows of ``W`` are features, columns GVFs; ``idx`` holds distinct feature indices.
"""
from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["rows_sum", "rows_add", "rows_add_outer", "add_outer", "index_problem"]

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
