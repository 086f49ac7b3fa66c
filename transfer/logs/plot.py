"""The figure of ``inspect --plot``: time steps, analog signals, velocities and binary sensors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from irobot.logs.schema import FIELDS
from transfer.infra.plots import pyplot, save_figure

__all__ = ["plot_log"]


def _columns(table: pd.DataFrame, test) -> list[str]:
    return [c for c in table.columns if c in FIELDS and test(FIELDS[c])]


_ENVELOPE_BINS = 1500     # a long log's signals are drawn as a per-bin min..max band around the mean
_ZOOM_S = 20.0            # ... and again in full detail over the first seconds


def _envelope(ax, t: np.ndarray, v: np.ndarray, label: str, color: str) -> None:
    if len(t) <= 2 * _ENVELOPE_BINS:
        ax.plot(t, v, lw=0.7, label=label, color=color)
        return
    edges = np.linspace(t[0], t[-1], _ENVELOPE_BINS + 1)
    k = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, _ENVELOPE_BINS - 1)
    count = np.bincount(k, minlength=_ENVELOPE_BINS)
    ok = count > 0
    mean = np.bincount(k, weights=v, minlength=_ENVELOPE_BINS)[ok] / count[ok]
    lo = np.full(_ENVELOPE_BINS, np.inf)
    hi = np.full(_ENVELOPE_BINS, -np.inf)
    np.minimum.at(lo, k, v)
    np.maximum.at(hi, k, v)
    centre = 0.5 * (edges[:-1] + edges[1:])[ok]
    ax.fill_between(centre, lo[ok], hi[ok], color=color, alpha=0.15, lw=0)
    ax.plot(centre, mean, lw=0.7, label=f"{label} (mean, min..max per {edges[1] - edges[0]:.2g} s)", color=color)


def plot_log(table: pd.DataFrame, path: str | Path, title: str = "") -> Path:
    """Save a figure of the log over time; one panel per kind of signal present.

    Panels: time step (jitter, gaps flagged by validation in red), analog signals (0-4095), velocities
    (requested dashed, actual solid), cumulative odometry, binary sensors; a log longer than a
    minute gets its signals as a band per time bin plus a full-detail zoom on the first 20 s.
    """
    plt = pyplot()

    t = table["t"].to_numpy(float)
    signals = _columns(table, lambda f: f.dtype == "uint16")
    velocities = _columns(table, lambda f: f.unit == "mm/s")
    odometry = _columns(table, lambda f: f.name in ("distance", "angle"))
    binaries = _columns(table, lambda f: f.is_bool)
    long_log = len(t) > 1 and t[-1] - t[0] > 3 * _ZOOM_S
    panels = ["steps"] + [name for name, cols in (("signals", signals), ("zoom", signals if long_log else []),
                                                  ("velocities", velocities), ("odometry", odometry),
                                                  ("binary", binaries)) if cols]
    heights = [1.0 if p != "binary" else max(1.0, 0.18 * len(binaries)) for p in panels]
    fig, axes = plt.subplots(len(panels), 1, figsize=(11, 2.2 * sum(heights) + 0.8),
                             gridspec_kw={"height_ratios": heights}, squeeze=False)
    axes = axes[:, 0]
    full = [ax for ax, p in zip(axes, panels) if p != "zoom"]
    for ax in full[1:]:
        ax.sharex(full[0])
    for ax, panel in zip(axes, panels):
        if panel == "steps":
            if len(t) > 1:
                ax.plot(t[1:], np.diff(t) * 1000.0, ".", ms=2, color="k")
            if "flag_gap" in table:
                for x in t[table["flag_gap"].to_numpy(bool)]:
                    ax.axvline(x, color="r", lw=0.8, alpha=0.6)
            ax.set_ylabel("time step\n(ms)")
        elif panel == "signals":
            for k, c in enumerate(signals):
                _envelope(ax, t, table[c].to_numpy(float), c.replace("_signal", ""), f"C{k % 10}")
            ax.set_ylabel("signal\n(0-4095)")
        elif panel == "zoom":
            near = t <= t[0] + _ZOOM_S
            for k, c in enumerate(signals):
                ax.plot(t[near], table[c].to_numpy(float)[near], lw=0.7, color=f"C{k % 10}")
            ax.set_ylabel(f"signal, first\n{_ZOOM_S:g} s")
            ax.set_xlabel("t (s)", fontsize=8)
        elif panel == "velocities":
            for c in velocities:
                ax.plot(t, table[c].to_numpy(float), lw=0.8, label=c,
                        ls="--" if c.startswith("requested") else "-")
            ax.set_ylabel("velocity\n(mm/s)")
        elif panel == "odometry":
            for c in odometry:
                ax.plot(t, np.cumsum(table[c].to_numpy(float)), lw=0.8, label=f"cumulative {c} ({FIELDS[c].unit})")
            ax.set_ylabel("odometry")
        elif panel == "binary":
            for k, c in enumerate(binaries):
                on = table[c].to_numpy(bool)
                ax.fill_between(t, k + 0.1, k + 0.9, where=on, step="post", color=f"C{k % 10}", lw=0)
            ax.set_yticks(np.arange(len(binaries)) + 0.5, binaries, fontsize=7)
            ax.set_ylim(0, len(binaries))
        if panel in ("signals", "velocities", "odometry") and ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, ncol=3, loc="upper right")
        ax.grid(alpha=0.3)
    full[-1].set_xlabel("t (s)")
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)
