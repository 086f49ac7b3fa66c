"""The ``statistics`` objective: time-shift-invariant statistics of the light-bump spin, real vs simulated.

:func:`discrepancy` compares a simulated session with each real log without knowing the real robot's start pose
or the phase of its spin, which no log records.  All terms are invariant to a time shift:

* *quantiles* -- the Wasserstein-1 distance between the empirical distributions of each light-bump signal
  (``W1 = int_0^1 |F_sim^-1(u) - F_real^-1(u)| du``, computed on ``objective.quantiles`` mid-point quantiles),
  divided by the real signal's standard deviation (at least ``objective.scale_floor`` counts), so a faint sensor
  (R6_wall_2 peaks at 421) counts as much as a bright one.  This is what a GVF's tile coder sees of a signal: its
  range and how much time it spends at each level.  It fixes gains, offsets, noise and the wall distance.
* *acf* -- the normalised autocorrelation of each signal (resampled on a ``objective.grid_dt`` grid) over
  ``objective.period_lags`` spin periods (the period from the real wheel encoders): the width of each wall pass
  (range curve, beam) and the spin period (where the correlation returns), i.e. the temporal structure the GVFs
  predict, without the phase.  RMS difference per sensor.
* *xcorr* -- the normalised cross-correlation of neighbouring sensors within a quarter period: when one sensor
  sees the wall relative to the next, which is what constrains the beam bearings.  RMS difference per pair.
* *wheels* -- the relative error of the left and right encoder count rates over the spin (least-squares slope):
  the real Roombas spun at +53..64 / -58..71 mm/s, not the commanded +-50; the encoders measure it directly.

``D = w_q Q + w_a A + w_x X + w_w W`` per log (weights ``objective.weights``), averaged over the logs, all on the
spinning part of the session (``t >= objective.start_s``), cut to a whole number of turns (each log's spin period
from its own encoders) so that the share of time a sensor faces the wall does not depend on the start phase.  One
simulation per candidate is compared with every log: the fitted simulator is one simulator for all the given
logs, as the adviser is trained in one simulator.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from transfer.sim2real.calibration.objectives import Target

__all__ = ["LIGHT_BUMP_SIGNALS", "Objective", "features", "discrepancy", "robot_geometry", "spin_period"]

LIGHT_BUMP_SIGNALS = [f"light_bump_{n}_signal" for n in
                      ("left", "front_left", "center_left", "center_right", "front_right", "right")]


@dataclass
class Objective:
    """Settings of :func:`discrepancy` (``calibrate.objective``), and the objective's ``prepare`` / ``score``
    (:class:`transfer.sim2real.calibration.objectives.CalibrationObjective`)."""

    name: ClassVar[str] = "statistics"  # its key in transfer.sim2real.calibration.objectives.OBJECTIVES (not a field: not hashed)
    signals: list[str] = field(default_factory=lambda: list(LIGHT_BUMP_SIGNALS))
    encoders: list[str] = field(default_factory=lambda: ["left_encoder_counts", "right_encoder_counts"])
    start_s: float = 1.5  # skip the still second and the spin-up
    quantiles: int = 100
    grid_dt: float = 0.03  # s, resampling grid of the correlations
    period_lags: float = 1.25  # autocorrelation over this many spin periods
    scale_floor: float = 20.0  # counts: a signal's normaliser is max(std, this)
    weights: dict = field(default_factory=lambda: {"quantile": 1.0, "acf": 1.0, "xcorr": 0.5, "wheels": 4.0})

    @classmethod
    def from_node(cls, node: dict | None) -> "Objective":
        node = dict(node or {})
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(node) - known)
        if unknown:
            raise ValueError(f"calibrate.objective (statistics): unknown key(s) {unknown} (known: {sorted(known)})")
        obj = cls(**{k: v for k, v in node.items() if k != "weights"})
        if "weights" in node:
            w = dict(obj.weights)
            unknown = sorted(set(node["weights"]) - set(w))
            if unknown:
                raise ValueError(f"calibrate.objective.weights: unknown term(s) {unknown} (known: {sorted(w)})")
            w.update({k: float(v) for k, v in node["weights"].items()})
            obj.weights = w
        obj.signals, obj.encoders = list(obj.signals), list(obj.encoders)
        return obj

    def prepare(self, logs: list[dict], node: dict, fixed: dict | None = None) -> Target:
        """The real logs' features (:func:`features`) for simulations of ``node``: the correlations over
        ``period_lags`` spin periods (the median of the logs' periods, from their encoders and the node's robot
        geometry; ``fixed["max_lag_steps"]`` grid steps if given), each log cut to a whole number of its turns; the
        session lasts the longest log's scored time plus one stream period."""
        pre = [features(r["table"], self) for r in logs]
        period = float(np.median([spin_period(f["rates"], node) for f in pre]))
        if fixed is not None and fixed.get("max_lag_steps") is not None:
            max_lag = fixed["max_lag_steps"]
        else:
            max_lag = max(2, int(round(self.period_lags * period / self.grid_dt)))
        geom = robot_geometry(node)
        real_feats = [features(r["table"], self, max_lag=max_lag, geom=geom) for r in logs]
        duration_s = float(max(f["t_end"] for f in real_feats)) + node["physics"]["stream_period_s"]
        return Target(duration_s=duration_s, settings={"max_lag_steps": max_lag, "spin_period_s": period},
                      per_log=real_feats, context={"geom": geom})

    def score(self, table, target: Target) -> list[dict]:
        """:func:`discrepancy` of the simulated ``table`` with each real log of ``target``, on that log's span."""
        max_lag, geom = target.settings["max_lag_steps"], target.context["geom"]
        return [discrepancy(features(table, self, t_end=rf["t_end"], max_lag=max_lag, geom=geom), rf, self)
                for rf in target.per_log]


def _corr_fft(a: np.ndarray, b: np.ndarray, max_lag: int) -> np.ndarray:
    """Biased normalised cross-correlation ``r(k) = sum_t a_t b_{t+k} / (n sd_a sd_b)`` for k = -max_lag..max_lag
    (zeros when either signal is constant)."""
    n = len(a)
    a = a - a.mean()
    b = b - b.mean()
    sa, sb = a.std(), b.std()
    if sa < 1e-9 or sb < 1e-9:
        return np.zeros(2 * max_lag + 1)
    m = 1 << int(math.ceil(math.log2(2 * n)))
    r = np.fft.irfft(np.conj(np.fft.rfft(a, m)) * np.fft.rfft(b, m), m)
    lags = np.arange(-max_lag, max_lag + 1)
    return r[lags % m] / (n * sa * sb)


def features(table, obj: Objective, t_end: float | None = None, max_lag: int | None = None,
             geom: tuple[float, float] | None = None) -> dict:
    """What the discrepancy compares, from one log (real or simulated): quantiles, std, correlations, encoder
    rates, on ``obj.start_s <= t <= t_end``.  ``max_lag`` (grid steps) is needed for the correlations.

    With ``geom`` (mm per encoder count, wheel separation in mm; :func:`robot_geometry`) the distribution and the
    correlations use a whole number of spin turns (the spin period from the log's own encoder rates): the share of
    time a sensor sees the wall then does not depend on where in its turn the robot started."""
    t = np.asarray(table["t"], dtype=np.float64)
    keep = t >= obj.start_s
    if t_end is not None:
        keep &= t <= t_end
    if keep.sum() < 10:
        raise ValueError(f"calibrate: fewer than 10 samples after objective.start_s={obj.start_s} s")
    missing = [c for c in obj.signals + obj.encoders if c not in table]
    if missing:
        raise ValueError(f"calibrate.objective: column(s) {missing} not in the log")
    tk = t[keep]
    rates = []
    for c in obj.encoders:
        counts = np.asarray(table[c], dtype=np.float64)[keep]
        rates.append(float(np.polyfit(tk - tk[0], counts, 1)[0]))
    rates = np.asarray(rates)
    turns = 0
    period = None
    if geom is not None and len(rates) == 2:
        period = _period(rates, geom)
        turns = int((tk[-1] - tk[0]) // period)
        if turns >= 1:
            keep &= t <= tk[0] + turns * period
            tk = t[keep]
    X = np.stack([np.asarray(table[c], dtype=np.float64)[keep] for c in obj.signals], axis=1)
    u = (np.arange(obj.quantiles) + 0.5) / obj.quantiles
    out = {"q": np.quantile(X, u, axis=0), "std": X.std(axis=0), "t_end": float(t_end if t_end is not None
                                                                                    else t[t >= obj.start_s][-1]),
           "rates": rates, "period": period, "turns": turns}
    if max_lag is not None:
        grid = np.arange(tk[0], tk[-1], obj.grid_dt)
        G = np.stack([np.interp(grid, tk, X[:, i]) for i in range(X.shape[1])], axis=1)
        out["acf"] = np.stack([_corr_fft(G[:, i], G[:, i], max_lag)[max_lag:] for i in range(G.shape[1])])
        q = max(1, max_lag // 5)
        out["xcorr"] = np.stack([_corr_fft(G[:, i], G[:, i + 1], max_lag)[max_lag - q:max_lag + q + 1]
                                 for i in range(G.shape[1] - 1)]) if G.shape[1] > 1 else np.zeros((0, 1))
    return out


def discrepancy(sim_f: dict, real_f: dict, obj: Objective) -> dict:
    """The terms and the weighted total of the sim-real discrepancy of one log (see the module docstring)."""
    scale = np.maximum(real_f["std"], obj.scale_floor)
    quant = float(np.mean(np.abs(sim_f["q"] - real_f["q"]).mean(axis=0) / scale))
    valid = real_f["std"] >= obj.scale_floor / 4  # a flat real signal has no correlation to match
    if valid.any():
        acf = float(np.mean(np.sqrt(((sim_f["acf"] - real_f["acf"]) ** 2).mean(axis=1))[valid]))
    else:
        acf = 0.0
    pv = valid[:-1] & valid[1:]
    if pv.any():
        xc = float(np.mean(np.sqrt(((sim_f["xcorr"] - real_f["xcorr"]) ** 2).mean(axis=1))[pv]))
    else:
        xc = 0.0
    wheels = float(np.mean(np.abs(sim_f["rates"] - real_f["rates"]) / np.maximum(np.abs(real_f["rates"]), 1e-6)))
    w = obj.weights
    total = w["quantile"] * quant + w["acf"] * acf + w["xcorr"] * xc + w["wheels"] * wheels
    return {"total": float(total), "quantile": quant, "acf": acf, "xcorr": xc, "wheels": wheels}


def robot_geometry(node: dict) -> tuple[float, float]:
    """(mm per encoder count, wheel separation in mm) of the ``sim`` node's robot."""
    robot = node["robot"]
    mm_per_count = 2 * math.pi * robot["wheels"]["radius"] * 1000.0 / robot["encoder"]["counts_per_rev"]
    return mm_per_count, robot["wheels"]["separation"] * 1000.0


def _period(rates: np.ndarray, geom: tuple[float, float]) -> float:
    """Seconds per turn of a robot spinning in place with encoder count rates (left, right) per second."""
    omega = (abs(rates[0]) + abs(rates[1])) * geom[0] / geom[1]
    return 2 * math.pi / max(omega, 1e-6)


def spin_period(rates: np.ndarray, node: dict) -> float:
    """Seconds per turn from encoder count rates, with the ``sim`` node's robot geometry."""
    return _period(rates, robot_geometry(node))
