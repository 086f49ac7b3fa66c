"""Helpers of the control tests, written apart from the code under test."""
from __future__ import annotations

import math

from scipy import stats


def t_interval_by_hand(values) -> tuple[float, float, float]:
    """(mean, low, high): the mean of ``values`` and its 95 % Student-t interval, mean +- t_{0.975, n-1} sd / sqrt(n),
    written as a plain loop (the reference the control report's intervals are checked against)."""
    n = len(values)
    mean = sum(values) / n
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
    half = stats.t.ppf(0.975, n - 1) * sd / math.sqrt(n)
    return mean, mean - half, mean + half
