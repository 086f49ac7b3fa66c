"""Figures of prediction-driven control: one episode (collisions and firings over time, the watched prediction),
collisions per minute against time, one line per arm with its interval over seeds, the off-policy prediction's error
per minute, and the operating curve (collisions avoided against false alarms per minute, one point per threshold)."""
from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

from transfer.infra.plots import pyplot, save_figure

__all__ = ["plot_episode", "plot_collisions_per_minute", "plot_prediction_error", "plot_operating_curve"]


def plot_episode(path: Path, t: np.ndarray, onsets: np.ndarray, value: np.ndarray, threshold: float | None,
                 fired: np.ndarray, false_alarm: np.ndarray | None, title: str, window_s: float = 30.0) -> Path:
    """Top: cumulative collisions and firings over the episode.  Bottom: the watched prediction over the first
    ``window_s`` seconds with the threshold, bump onsets and firings."""
    plt = pyplot()
    fig, (a, b) = plt.subplots(2, 1, figsize=(10, 6.5))
    a.step(t[onsets], np.arange(1, len(onsets) + 1), where="post", label="collisions (bump onsets)")
    k = np.flatnonzero(fired)
    if len(k):
        a.step(t[k], np.arange(1, len(k) + 1), where="post", label="reflex firings")
        if false_alarm is not None and np.any(false_alarm):
            fa = k[np.asarray(false_alarm, dtype=bool)]
            a.step(t[fa], np.arange(1, len(fa) + 1), where="post", label="false alarms")
    a.set_xlabel("time (s)")
    a.set_ylabel("count")
    a.legend(loc="upper left")
    a.set_title(title)
    w = t <= t[0] + window_s
    if np.isfinite(value).any():
        b.plot(t[w], value[w], lw=0.8, label="watched prediction")
    if threshold is not None:
        b.axhline(threshold, color="k", ls="--", lw=0.8, label="threshold")
    for o in onsets[w[onsets]]:
        b.axvline(t[o], color="tab:red", lw=0.6, alpha=0.6)
    for f in k[w[k]]:
        b.axvline(t[f], color="tab:green", lw=0.6, alpha=0.6)
    b.set_xlabel(f"time (s): first {window_s:g} s (red: bump onsets, green: firings)")
    b.set_ylabel("prediction")
    if b.get_legend_handles_labels()[0]:
        b.legend(loc="upper right")
    return save_figure(fig, path)


def plot_collisions_per_minute(path: Path, curves: Mapping[str, dict], title: str) -> Path:
    """``curves[label] = {"minute": [...], "mean": [...], "low": [...], "high": [...], "n": int}``."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.5, 5))
    for label, c in curves.items():
        m = np.asarray(c["minute"], dtype=float)
        line, = ax.plot(m, c["mean"], marker="o", label=f"{label} (n={c['n']})")
        lo, hi = np.asarray(c["low"], dtype=float), np.asarray(c["high"], dtype=float)
        if np.isfinite(lo).any():
            ax.fill_between(m, lo, hi, color=line.get_color(), alpha=0.15)
    ax.set_xlabel("minute of the episode")
    ax.set_ylabel("collisions per minute (mean, 95% t-interval over seeds)")
    ax.set_ylim(bottom=0)
    ax.set_title(title)
    ax.legend()
    return save_figure(fig, path)


def plot_prediction_error(path: Path, curves: Mapping[str, dict], title: str, ylabel: str = "NRMSE") -> Path:
    """``curves[label] = {"minute": [...], "mean": [...], "low": [...], "high": [...], "n": int}``: the error of an
    off-policy prediction against its true return, per minute of the episode, one line per learner setting."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 5.5))
    for label, c in curves.items():
        m = np.asarray(c["minute"], dtype=float)
        line, = ax.plot(m, c["mean"], marker="o", ms=3, label=f"{label} (n={c['n']})")
        lo, hi = np.asarray(c["low"], dtype=float), np.asarray(c["high"], dtype=float)
        if np.isfinite(lo).any():
            ax.fill_between(m, lo, hi, color=line.get_color(), alpha=0.12)
    ax.axhline(1.0, color="0.4", ls=":", lw=1, label="1: no better than predicting the mean return")
    means = [v for c in curves.values() for v in np.asarray(c["mean"], dtype=float) if np.isfinite(v) and v > 0]
    if means and max(means) > 20 * min(means):  # a diverging setting would flatten every other line
        ax.set_yscale("log")
    else:
        ax.set_ylim(bottom=0)
    ax.set_xlabel("minute of the episode")
    ax.set_ylabel(f"{ylabel} (mean, 95% t-interval over seeds)" + (", log scale" if ax.get_yscale() == "log" else ""))
    ax.set_title(title)
    ax.legend(fontsize=7, ncol=2)
    return save_figure(fig, path)


def plot_operating_curve(path: Path, curve: "pd.DataFrame", chosen: dict, max_false_alarms_per_min: float,
                         title: str) -> Path:
    """Collisions avoided in the first minute against false alarms per minute, one line per arm through its τ
    (labelled), with the 95 % intervals of both as error bars; the chosen τ ringed; the false-alarm bound dashed."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.5, 5.5))
    for group, g in curve.groupby("group", sort=False):
        x, y = g["false_alarms_per_min"].to_numpy(float), g["avoided_first_min"].to_numpy(float)
        xerr = np.abs(np.vstack([x - np.maximum(g["false_alarms_per_min_ci_low"].to_numpy(float), 0.0),  # >= 0
                                 g["false_alarms_per_min_ci_high"].to_numpy(float) - x]))
        yerr = np.abs(np.vstack([y - g["avoided_first_min_ci_low"].to_numpy(float),
                                 g["avoided_first_min_ci_high"].to_numpy(float) - y]))
        bars = ax.errorbar(x, y, xerr=np.nan_to_num(xerr), yerr=np.nan_to_num(yerr), marker="o", capsize=2, lw=1.2,
                           elinewidth=0.6, label=f"{group} (n={int(g['n_seeds'].max())})")
        color = bars.lines[0].get_color()
        for xi, yi, tau in zip(x, y, g["threshold"].to_numpy(float)):
            ax.annotate(f"τ={tau:g}", (xi, yi), textcoords="offset points", xytext=(4, 4), fontsize=7, color=color)
        c = chosen.get(group)
        if c is not None:
            ax.plot([c["false_alarms_per_min"]], [c["avoided_first_min"]], "o", ms=13, mfc="none", mec=color, mew=1.5)
    ax.axvline(max_false_alarms_per_min, color="0.4", ls="--", lw=1,
               label=f"{max_false_alarms_per_min:g} false alarm per minute")
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xscale("symlog", linthresh=1.0)  # linear up to 1 a minute, where the bound is; logarithmic beyond
    ax.set_xlim(left=0.0)
    ax.set_xlabel("false alarms per minute (mean, 95% t-interval over seeds; linear to 1, log beyond)")
    ax.set_ylabel("collisions avoided in the first minute (paired, 95% t)")
    ax.set_title(title)
    ax.legend(fontsize=8)
    return save_figure(fig, path)
