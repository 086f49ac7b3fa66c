"""The argument checks every learner of :mod:`gvf.learners` makes, in one place: shapes and ranges of the
hyperparameters, active feature indices, cumulants, and divergence (a non-finite prediction or TD error)."""
from __future__ import annotations

import numpy as np

from gvf.learners.kernels import index_problem

__all__ = ["FORMS", "DivergenceError", "per_gvf", "check_hyperparameters", "check_active", "check_cumulant",
           "check_finite"]

FORMS = ("cumulative", "instantaneous")


class DivergenceError(FloatingPointError):
    """A GVF's prediction or TD error became non-finite."""


def per_gvf(x, n: int, name: str, who: str = "Horde") -> np.ndarray:
    """A per-GVF hyperparameter as a finite (n,) float array (a scalar is broadcast); the error names ``who`` and
    ``name``."""
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise ValueError(f"{who}: {name} must be a scalar or have shape ({n},), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{who}: {name} must be finite, got {a}")
    return a


def check_hyperparameters(who: str, n_features, gamma, lam, alpha, form: str):
    """The checks every learner of this package makes of its arguments; returns (gamma, lam, alpha) as (n_gvf,)
    float arrays.  Messages start with ``who``."""
    if form not in FORMS:
        raise ValueError(f"{who}: form must be one of {FORMS}, got '{form}'")
    if int(n_features) < 1:
        raise ValueError(f"{who}: n_features must be >= 1, got {n_features}")
    gamma = np.atleast_1d(np.asarray(gamma, dtype=np.float64))
    n = gamma.shape[0]
    if gamma.ndim != 1 or n < 1:
        raise ValueError(f"{who}: gamma must be a non-empty 1-D array, got shape {gamma.shape}")
    if np.any((gamma < 0) | (gamma >= 1)) or not np.all(np.isfinite(gamma)):
        raise ValueError(f"{who}: every gamma must lie in [0, 1), got {gamma}")
    lam = per_gvf(lam, n, "lam", who)
    alpha = per_gvf(alpha, n, "alpha", who)
    if np.any((lam < 0) | (lam > 1)):
        raise ValueError(f"{who}: lam must lie in [0, 1], got {lam}")
    if np.any(alpha < 0):
        raise ValueError(f"{who}: alpha must be >= 0, got {alpha}")
    return gamma, lam, alpha


def check_active(active, n_features: int, who: str, what: str) -> np.ndarray:
    """An array of active feature indices, checked: 1-D integers in [0, n_features), none repeated (a binary feature
    is active or not; the learners' kernels index their rows without bounds checks, and a repeated index would be
    counted twice in theta^T phi and in ||phi||_0)."""
    a = np.asarray(active)
    if a.ndim != 1 or not np.issubdtype(a.dtype, np.integer):
        raise ValueError(f"{who}: {what} must be a 1-D integer array of active feature indices, got {a.dtype} {a.shape}")
    problem = index_problem(a, n_features) if a.size else 0
    if problem == 1:
        raise IndexError(f"{who}: {what} has an index outside [0, {n_features})")
    if problem == 2:
        values, counts = np.unique(a, return_counts=True)
        raise ValueError(f"{who}: {what} repeats active feature index {int(values[counts > 1][0])} (each active "
                         f"feature must appear once; got {a.size} indices, {values.size} distinct)")
    return a


def check_cumulant(cumulant_tp1, n_gvf: int, who: str) -> np.ndarray:
    c = np.asarray(cumulant_tp1, dtype=np.float64).reshape(-1)
    if c.shape != (n_gvf,):
        raise ValueError(f"{who}: cumulant_tp1 must have shape ({n_gvf},), got {np.shape(cumulant_tp1)}")
    return c


def check_finite(values: np.ndarray, names, t: int, what: str, hint: str, cumulant=None) -> None:
    """Raise DivergenceError naming the first GVF whose ``what`` (prediction, TD error) is not finite."""
    if not np.all(np.isfinite(values)):
        i = int(np.flatnonzero(~np.isfinite(values))[0])
        c = f" (cumulant {cumulant[i]})" if cumulant is not None else ""
        raise DivergenceError(f"GVF '{names[i]}' diverged at step {t}: {what} {values[i]}{c}; {hint}")
