"""Derived quantities shared by the importers: counter unwrapping and wheel speeds from encoders.

Create 2 encoder counts (OI packets 43/44) are 16-bit and wrap around; the table stores them
unwrapped.  One count is ``pi * 72 mm / 508.8`` ~= 0.4446 mm of wheel travel (72 mm wheel
diameter, 508.8 counts per wheel revolution, Create 2 OI manual).
"""

from __future__ import annotations

import numpy as np

__all__ = ["MM_PER_COUNT", "unwrap_counter", "wrap_counter", "wheel_speed_from_counts"]

#: Create 2 wheel travel per encoder count: pi * 72 mm / 508.8 counts.
MM_PER_COUNT = float(np.pi * 72.0 / 508.8)


def unwrap_counter(raw: np.ndarray, bits: int = 16) -> np.ndarray:
    """Unwrap a wrapping ``bits``-bit counter into int64.

    Each step is taken as the shortest signed difference modulo ``2**bits``, so the counter may
    move by less than half its range between samples.  The first value is kept as it is (a
    signed or unsigned reading alike), which makes wrapping followed by unwrapping exact for any
    sequence that starts inside the counter's range.
    """
    raw = np.asarray(raw, dtype=np.int64)
    if raw.size == 0:
        return raw.copy()
    modulus = np.int64(1) << bits
    half = modulus >> 1
    step = (np.diff(raw) + half) % modulus - half
    out = np.empty_like(raw)
    out[0] = raw[0]
    np.cumsum(step, out=out[1:])
    out[1:] += raw[0]
    return out


def wrap_counter(values: np.ndarray, bits: int = 16, signed: bool = True) -> np.ndarray:
    """Wrap unwrapped counts back into a ``bits``-bit counter (signed two's complement or unsigned)."""
    values = np.asarray(values, dtype=np.int64)
    modulus = np.int64(1) << bits
    wrapped = values % modulus
    if signed:
        wrapped = np.where(wrapped >= modulus >> 1, wrapped - modulus, wrapped)
    return wrapped


def wheel_speed_from_counts(t: np.ndarray, counts: np.ndarray, mm_per_count: float = MM_PER_COUNT,
                            half_window: int = 1) -> np.ndarray:
    """Wheel speed in mm/s from unwrapped encoder counts sampled at times ``t`` (seconds).

    A centred difference over ``2 * half_window`` samples, ``(c[k+w] - c[k-w]) / (t[k+w] - t[k-w])``,
    one-sided (shrunk window) at the ends.  A count is ~0.4446 mm, so at 64 Hz a single-sample
    difference is quantised to ~28 mm/s; a wider window trades time resolution for less noise.
    """
    t = np.asarray(t, dtype=float)
    counts = np.asarray(counts, dtype=float)
    n = len(t)
    if n < 2:
        return np.zeros(n)
    if half_window < 1:
        raise ValueError(f"half_window must be >= 1, got {half_window}")
    k = np.arange(n)
    hi = np.minimum(k + half_window, n - 1)
    lo = np.maximum(k - half_window, 0)
    return (counts[hi] - counts[lo]) * mm_per_count / (t[hi] - t[lo])
