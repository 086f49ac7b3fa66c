"""The before/after overlay figure of a calibration: the traces and quantile functions of the light-bump signals,
each simulation at the scene the calibration fitted to the log it is drawn with (display only: nothing here enters
the objective, whichever it was)."""
from __future__ import annotations

import copy
from pathlib import Path

import numpy as np

from transfer.infra.plots import pyplot, save_figure
from transfer.sim2real.calibration.objectives.statistics import Objective, features, spin_period
from transfer.sim2real.calibration.params import apply_params
from transfer.sim2real.calibration.search import CalibrationResult, simulate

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


def overlay_plot(result: CalibrationResult, logs: list[dict], sim_node: dict, objective,
                 path: Path, window_s: float = 25.0) -> Path:
    """Before/after overlay, one row per sensor: left, the first log's trace with the nominal and the calibrated
    simulation, each at its scene fitted to that log (shifted to its best phase match); right, the quantile functions
    of every log, and of the calibrated simulation at each log's fitted scene (one more simulation per log).  The
    signals and display settings are the ``statistics`` objective's (``objective`` itself when it is one)."""
    plt = pyplot()

    objective = objective if isinstance(objective, Objective) else Objective()
    real = logs[0]["table"]
    period = spin_period(features(real, objective)["rates"], sim_node)
    extra = 1.5 * period  # the simulations run longer, so that any phase shift has data
    duration = float(max(float(r["table"]["t"].iloc[-1]) for r in logs))
    scene = result.scene_params

    def session(node, log_name, which):
        n = copy.deepcopy(node)
        if scene:
            fitted = (result.scene_initial if which == "nominal" else result.scene_final)[log_name]
            n = apply_params(n, scene, [fitted[p.path] for p in scene])
        n["gui"], n["seed"], n["duration_s"] = False, int(result.settings["sim_seed"]), float(duration + extra)
        return simulate(n)

    first = logs[0]["name"]
    sims = {"nominal sim": session(sim_node, first, "nominal"), "calibrated sim": session(result.node, first, "cal")}
    per_log = {r["name"]: (sims["calibrated sim"] if r["name"] == first else session(result.node, r["name"], "cal"))
               for r in logs}
    dt = objective.grid_dt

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
            v = per_log[r["name"]]
            ts = np.asarray(v["t"], dtype=float)
            xs = np.asarray(v[c], dtype=float)[(ts >= objective.start_s) & (ts <= float(t[-1]))]
            ax.plot(u, np.quantile(xs, u), color=colors["calibrated sim"], lw=0.9, alpha=0.35 + 0.65 * (j == 0),
                    label="calibrated sim, each log's scene" if j == 0 else None)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, loc="upper right", ncol=3)
    axes[0, 1].legend(fontsize=8, loc="upper left")
    axes[0, 0].set_title("trace (each simulation shifted to its best phase match, display only)", fontsize=10)
    axes[0, 1].set_title("quantile function (sorted signal)", fontsize=10)
    axes[-1, 0].set_xlabel("t (s)")
    axes[-1, 1].set_xlabel("quantile level")
    fig.suptitle(f"transfer.sim2real.calibration ({result.settings['objective']['name']}): {result.initial:.3f} (nominal) -> "
                 f"{result.final:.3f} (calibrated) on {', '.join(n for n, _ in result.logs)}", fontsize=10)
    return save_figure(fig, path)
