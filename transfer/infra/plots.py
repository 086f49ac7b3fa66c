"""Figures a person would rather look at than read: signals vs predictions vs ideal (like the paper's Figs. 4-5)
and NRMSE learning curves."""
from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

__all__ = ["pyplot", "plot_predictions", "plot_learning_curves", "plot_weights", "plot_zero_shot_vs_ratio",
           "plot_ratios_per_log", "save_figure"]


def pyplot():
    """matplotlib.pyplot on the file backend (Agg), imported with the first figure: it costs about a second, which a
    command that draws nothing (``--help``, a run with ``plot.enabled=false``, a test's subprocess) need not pay."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: Path, dpi: int = 110) -> Path:
    """Lay ``fig`` out, write it to ``path`` (its folder made if missing), release it from pyplot; returns the path."""
    plt = pyplot()
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def plot_predictions(path: Path, steps: np.ndarray, panels: Sequence[dict], title: str = "") -> Path:
    """One panel per GVF: its target signal (black), prediction (blue), ideal (dashed green).

    Each panel dict has keys name, signal, prediction, ideal, nrmse (all arrays over ``steps`` but nrmse)."""
    plt = pyplot()
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 2.2 * len(panels) + 0.6), sharex=True, squeeze=False)
    for ax, p in zip(axes[:, 0], panels):
        ax.step(steps, p["signal"], where="post", color="k", lw=1.0, label=f"signal {p.get('target', '')}")
        ax.plot(steps, p["prediction"], color="tab:blue", lw=1.4, label="prediction")
        ax.plot(steps, p["ideal"], color="tab:green", lw=1.4, ls="--", label="ideal")
        ax.set_ylabel(p["name"], fontsize=9)
        ax.set_title(f"{p['name']}   NRMSE (2nd half) = {p['nrmse']:.3f}", fontsize=9, loc="left")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper right", fontsize=8, ncol=3)
    axes[-1, 0].set_xlabel("step")
    if title:
        fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)


def plot_learning_curves(path: Path, curves: Mapping[str, tuple], title: str = "", highlight: Sequence[str] = ()) -> Path:
    """NRMSE against steps for every GVF; ``curves[name] = (steps, nrmse)``; highlighted names drawn thick."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for name, (x, y) in curves.items():
        hl = name in highlight
        ax.plot(x, y, lw=2.2 if hl else 0.9, alpha=1.0 if hl else 0.6, label=name)
    ax.set_yscale("log")
    ax.set_xlabel("step")
    ax.set_ylabel("NRMSE (window)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, ncol=2, loc="upper right")
    if title:
        ax.set_title(title, fontsize=10)
    return save_figure(fig, path)


def plot_weights(path: Path, t_s: np.ndarray, W: np.ndarray, labels: Sequence[str], title: str = "",
                 top: int = 6) -> Path:
    """An online combination's weights over time (pool 0): the ``top`` members with the largest final or peak weight
    drawn and named, the others in grey."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 3.6))
    w = W[:, :, 0]
    order = np.argsort(-np.maximum(w.max(axis=0), w[-1]))
    for i in order[::-1]:
        named = i in order[:top]
        ax.plot(t_s, w[:, i], lw=1.8 if named else 0.7, color=None if named else "0.75",
                label=labels[i] if named else None)
    ax.set_xlabel("s of the real log")
    ax.set_ylabel("weight")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="center right")
    ax.set_title(title, fontsize=10)
    return save_figure(fig, path, dpi=100)


def plot_zero_shot_vs_ratio(path: Path, points: Mapping[str, tuple], title: str = "") -> Path:
    """The advisers' zero-shot NRMSE (x) against the transfer ratio AUC(arm) / AUC(none) (y), one point per (cell,
    real log), one colour and marker per cell (``points[cell] = (zero_shot, ratio)``, arrays over its logs); lines at
    1 on both axes (an adviser no better than predicting nothing, a ratio of no gain).  A (cell, log) with either
    number missing is not drawn; the legend says how many of the cell's logs are."""
    plt = pyplot()
    markers = "osD^vP*Xh<>"
    fig, ax = plt.subplots(figsize=(7.5, 5))
    for i, (cell, (x, y)) in enumerate(sorted(points.items())):
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        ok = np.isfinite(x) & np.isfinite(y)
        label = f"{cell} ({int(ok.sum())} log{'s' if ok.sum() != 1 else ''}"
        label += f" of {len(x)})" if ok.sum() < len(x) else ")"
        ax.scatter(x[ok], y[ok], marker=markers[i % len(markers)], s=48, color=f"C{i % 10}", label=label)
    ax.axhline(1.0, color="k", ls="--", lw=1)
    ax.axvline(1.0, color="k", ls=":", lw=1)
    ax.set_xlabel("zero-shot NRMSE of the advice (before any learning, mean over GVFs)")
    ax.set_ylabel("AUC(arm) / AUC(none), LOO-selected")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    if title:
        ax.set_title(title, fontsize=9)
    return save_figure(fig, path)


def plot_ratios_per_log(path: Path, cells: Mapping[str, tuple], title: str = "", footer: str = "") -> Path:
    """Each cell's AUC ratio per log, one row per cell (``cells[cell] = (log names, ratios, mean, ci_low, ci_high)``,
    drawn top to bottom in the mapping's order): a marker per log (one marker and colour per log name, across rows),
    the mean over logs as a bar with its 95 % interval; a line at 1 (no gain over learning from scratch).
    ``footer``: a line of small print under the axes (where the figure comes from)."""
    plt = pyplot()
    markers = "osD^vP*Xh<>"
    logs = sorted({g for names, *_ in cells.values() for g in names})
    style = {g: (markers[i % len(markers)], f"C{i % 10}") for i, g in enumerate(logs)}
    fig, ax = plt.subplots(figsize=(8, 0.55 * len(cells) + 2.0))
    rows = list(cells.items())
    for y, (cell, (names, ratios, mean, lo, hi)) in enumerate(reversed(rows)):
        for g, r in zip(names, ratios):
            if np.isfinite(r):
                m, c = style[g]
                ax.scatter([r], [y], marker=m, color=c, s=44, zorder=3, label=g)
        if np.isfinite(lo) and np.isfinite(hi):
            ax.plot([lo, hi], [y, y], color="k", lw=1.4, zorder=2)
        if np.isfinite(mean):
            ax.plot([mean, mean], [y - 0.28, y + 0.28], color="k", lw=2.4, zorder=2)
    ax.axvline(1.0, color="k", ls="--", lw=1)
    ax.set_yticks(range(len(rows)), [c for c, _ in reversed(rows)])
    ax.set_ylim(-0.7, len(rows) - 0.3)
    ax.set_xlabel("AUC(arm) / AUC(from scratch) per log, at the settings selected leave-one-log-out (< 1: "
                  "learns faster)\nbar: the mean over logs; line: its 95 % t-interval", fontsize=8)
    ax.grid(alpha=0.3, axis="x")
    handles, labels = ax.get_legend_handles_labels()
    seen = {}
    for h, lab in zip(handles, labels):
        seen.setdefault(lab, h)
    if seen:
        ax.legend(list(seen.values()), list(seen), fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    if title:
        ax.set_title(title, fontsize=9)
    footer = "\n".join(textwrap.wrap(footer, 150)) if footer else ""
    if footer:
        fig.text(0.01, 0.005, footer, fontsize=6.5, color="0.35", ha="left", va="bottom")
    fig.tight_layout(rect=(0, 0.035 * (footer.count("\n") + 1) if footer else 0, 1, 1))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
