"""The before/after overlay figure of a calibration: the traces and quantile functions of the signals of a
``statistics`` objective (display only: nothing here enters the objective)."""
from __future__ import annotations

import copy
from pathlib import Path

import numpy as np

from .objectives.statistics import Objective
from .search import CalibrationResult, simulate

__all__ = ["overlay_plot"]


def _aligned(real: np.ndarray, sim: np.ndarray, max_shift: int) -> np.ndarray:
    """The window of ``sim`` (longer than ``real``) starting at the shift in [0, max_shift] that best matches
    ``real`` (correlation summed over sensors): for display only, since the real start phase is unknown."""
    n = len(real)
    r = real - real.mean(axis=0)
    best, best_k = -np.inf, 0
    for k in range(0, max(1, min(max_shift, len(sim) - n)) + 1):
        w = sim[k:k + n]
        if len(w) < n:
            break
        score = float(np.sum(r * (w - w.mean(axis=0))))
        if score > best:
            best, best_k = score, k
    return sim[best_k:best_k + n]


def overlay_plot(result: CalibrationResult, logs: list[dict], sim_node: dict, objective: Objective,
                 path: Path, window_s: float = 25.0) -> Path:
    """Before/after overlay, one row per sensor: left, the first log's trace with the nominal and the calibrated
    simulation (each shifted to its best phase match); right, the quantile functions of every log, nominal and
    calibrated."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    period = float(result.settings["spin_period_s"])
    extra = 1.5 * period  # the simulations run longer, so that any phase shift has data
    base = copy.deepcopy(sim_node)
    base["gui"], base["seed"] = False, int(result.settings["sim_seed"])
    base["duration_s"] = result.settings["duration_s"] + extra
    cal = copy.deepcopy(result.node)
    cal["gui"], cal["seed"], cal["duration_s"] = False, base["seed"], base["duration_s"]
    sims = {"nominal sim": simulate(base), "calibrated sim": simulate(cal)}
    dt = objective.grid_dt
    real = logs[0]["table"]

    def grid(table, t_end):
        t = np.asarray(table["t"], dtype=float)
        g = np.arange(objective.start_s, min(t_end, t[-1]), dt)
        return g, np.stack([np.interp(g, t, np.asarray(table[c], dtype=float)) for c in objective.signals], axis=1)

    t_end = min(float(real["t"].iloc[-1]), objective.start_s + window_s)
    g, R = grid(real, t_end)
    S = {k: _aligned(R, grid(v, t_end + extra)[1], int(period / dt) + 1) for k, v in sims.items()}
    n_sig = len(objective.signals)
    fig, axes = plt.subplots(n_sig, 2, figsize=(13, 1.9 * n_sig + 0.8), squeeze=False,
                             gridspec_kw={"width_ratios": [2.2, 1]})
    show = g - g[0] <= window_s
    colors = {"nominal sim": "tab:orange", "calibrated sim": "tab:blue"}
    u = (np.arange(objective.quantiles) + 0.5) / objective.quantiles
    for i, c in enumerate(objective.signals):
        ax = axes[i, 0]
        ax.plot(g[show], R[show, i], color="k", lw=1.2, label=f"real {logs[0]['name']}")
        for k, v in S.items():
            m = min(len(v), show.sum())
            ax.plot(g[:m], v[:m, i], color=colors[k], lw=1.0, alpha=0.85, label=k)
        ax.set_ylabel(c.replace("light_bump_", "").replace("_signal", ""), fontsize=9)
        ax.grid(alpha=0.3)
        ax = axes[i, 1]
        for j, r in enumerate(logs):
            t = np.asarray(r["table"]["t"], dtype=float)
            x = np.asarray(r["table"][c], dtype=float)[t >= objective.start_s]
            ax.plot(u, np.quantile(x, u), color="k", lw=0.9, alpha=0.35 + 0.65 * (j == 0),
                    label="real logs" if j == 0 else None)
        for k, v in sims.items():
            t = np.asarray(v["t"], dtype=float)
            x = np.asarray(v[c], dtype=float)[(t >= objective.start_s) & (t <= result.settings["duration_s"])]
            ax.plot(u, np.quantile(x, u), color=colors[k], lw=1.0, label=k)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, loc="upper right", ncol=3)
    axes[0, 1].legend(fontsize=8, loc="upper left")
    axes[0, 0].set_title("trace (each simulation shifted to its best phase match, display only)", fontsize=10)
    axes[0, 1].set_title("quantile function (sorted signal)", fontsize=10)
    axes[-1, 0].set_xlabel("t (s)")
    axes[-1, 1].set_xlabel("quantile level")
    fig.suptitle(f"sim.calibrate: discrepancy {result.initial:.3f} (nominal) -> {result.final:.3f} (calibrated) on "
                 f"{', '.join(n for n, _ in result.logs)}", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
