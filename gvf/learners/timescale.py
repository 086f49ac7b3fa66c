"""Timescales: n = 1 / (1 - gamma) steps of lookahead (Sherstan & Pilarski, Sec. III), so 4 steps -> gamma = 0.75."""
from __future__ import annotations

import numpy as np

__all__ = ["gamma_from_steps", "steps_from_gamma"]


def gamma_from_steps(steps) -> np.ndarray:
    """gamma = 1 - 1/n for a timescale of n >= 1 steps."""
    n = np.asarray(steps, dtype=np.float64)
    if np.any(~np.isfinite(n)) or np.any(n < 1):
        raise ValueError(f"timescale must be >= 1 step, got {steps}")
    return 1.0 - 1.0 / n


def steps_from_gamma(gamma) -> np.ndarray:
    g = np.asarray(gamma, dtype=np.float64)
    if np.any((g < 0) | (g >= 1)):
        raise ValueError(f"gamma must lie in [0, 1), got {gamma}")
    return 1.0 / (1.0 - g)
