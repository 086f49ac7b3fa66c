"""What ``python -m transfer.logs inspect`` prints: timing, per-signal statistics, problems."""

from __future__ import annotations

import numpy as np
import pandas as pd

from irobot.logs.schema import FIELDS
from irobot.logs.validate import ValidationReport

__all__ = ["timing", "signal_stats", "describe"]


def timing(t: np.ndarray) -> dict[str, float]:
    """Duration, median rate and the jitter of the time step (all in s or Hz)."""
    t = np.asarray(t, dtype=float)
    if len(t) < 2:
        return {"rows": len(t), "duration_s": 0.0}
    dt = np.diff(t)
    med = float(np.median(dt))
    return {"rows": len(t), "start_s": float(t[0]), "end_s": float(t[-1]), "duration_s": float(t[-1] - t[0]),
            "rate_hz": 1.0 / med if med > 0 else float("inf"), "median_step_s": med,
            "step_std_s": float(dt.std()), "step_p1_s": float(np.percentile(dt, 1)),
            "step_p99_s": float(np.percentile(dt, 99)), "step_min_s": float(dt.min()), "step_max_s": float(dt.max())}


def signal_stats(table: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(numeric columns: unit, min, mean, max, std, distinct values; boolean columns: fraction true, switches)."""
    num, flags = [], []
    for c in table.columns:
        if c == "t":
            continue
        v = table[c].to_numpy()
        unit = FIELDS[c].unit if c in FIELDS else ""
        if v.dtype == bool:
            flags.append({"column": c, "true_fraction": float(v.mean()) if len(v) else 0.0,
                          "switches": int((v[1:] != v[:-1]).sum())})
        elif np.issubdtype(v.dtype, np.number):
            f = v.astype(float)
            num.append({"column": c, "unit": unit, "min": f.min(), "mean": f.mean(), "max": f.max(),
                        "std": f.std(), "distinct": int(len(np.unique(f)))})
    return pd.DataFrame(num), pd.DataFrame(flags)


def describe(table: pd.DataFrame, report: ValidationReport, fmt: str) -> str:
    """The text of ``inspect``."""
    meta = report.metadata
    tm = timing(table["t"].to_numpy())
    out = [f"file:      {report.source}",
           f"format:    {fmt} (source_format {meta.get('source_format')}); robot {meta.get('robot')}"]
    if meta.get("recorded_at"):
        out.append(f"recorded:  {meta['recorded_at']}")
    out.append(f"rows:      {tm['rows']}" + (f" (imported {report.counts['rows_in']})"
                                             if report.counts.get("rows_in", tm["rows"]) != tm["rows"] else ""))
    if tm["rows"] >= 2:
        ms = 1000.0
        out += [f"duration:  {tm['duration_s']:.3f} s (t = {tm['start_s']:.6g} .. {tm['end_s']:.6g} s)",
                f"rate:      {tm['rate_hz']:.2f} Hz (median step {tm['median_step_s'] * ms:.3f} ms)",
                f"jitter:    step std {tm['step_std_s'] * ms:.3f} ms; p1..p99 {tm['step_p1_s'] * ms:.3f}.."
                f"{tm['step_p99_s'] * ms:.3f} ms; min {tm['step_min_s'] * ms:.3f} ms, max {tm['step_max_s'] * ms:.3f} ms"]
    num, flags = signal_stats(table)
    if len(num):
        out.append("signals:")
        out += ["  " + line for line in num.to_string(index=False, float_format=lambda x: f"{x:.6g}").splitlines()]
    if len(flags):
        out.append("booleans:")
        out += ["  " + line for line in flags.to_string(index=False, float_format=lambda x: f"{x:.4f}").splitlines()]
    out.append(f"extra columns: {', '.join(report.extra_columns) or 'none'}")
    if report.notes:
        out.append("importer notes:")
        out += [f"  - {n}" for n in report.notes]
    lines = report.lines()
    out.append(f"problems ({len(lines)}):" if lines else "problems: none found")
    out += [f"  - {line}" for line in lines]
    return "\n".join(out)
