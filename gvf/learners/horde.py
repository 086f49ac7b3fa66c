r"""A vectorized Horde: many TD(lambda) GVFs learning online on one shared binary feature vector.

Each GVF i has its own cumulant c^i, continuation gamma_i, trace decay lambda_i and step size alpha_i.  With
binary features phi_t given by the indices of its active features A_t, the step size is normalised by the number of
active features, alpha_t = alpha / max(1, ||phi_t||_0)  (Sherstan & Pilarski, Eq. 3).

TD error (Eqs. 1 and 2), with theta_t the weights *before* this update:

    delta_{t+1} = beta c_{t+1} + gamma theta_t^T phi_{t+1} - theta_t^T phi_t,
    beta = 1 (form="cumulative", Eq. 1)  or  beta = 1 - gamma (form="instantaneous", Eq. 2).

Traces (e_t already includes phi_t, and it is e_t that multiplies delta_{t+1}: the standard TD(lambda).  The paper's
Eq. 4 writes e_t next to an e_{t+1} defined by Eq. 3; this is what it means):

    accumulating (Eq. 3):  e_t = gamma lambda e_{t-1} + alpha_t phi_t
    replacing:             e_t = gamma lambda e_{t-1}, then e_t[j] = alpha_t for j in A_t
    weights (Eq. 4):       theta_{t+1} = theta_t + delta_{t+1} e_t

    true_online (van Seijen & Sutton 2014, the paper's ref. [18]; dutch traces):
        e_t = gamma lambda e_{t-1} + alpha_t phi_t - alpha_t gamma lambda (e_{t-1}^T phi_t) phi_t
        theta_{t+1} = theta_t + (delta_{t+1} + V_t - V_old) e_t - alpha_t (V_t - V_old) phi_t
        with V_t = theta_t^T phi_t and V_old = theta_{t-1}^T phi_t (the previous step's "next" value; 0 at start).

Implementation (exact, O(n_gvf x n_active) per step instead of O(n_gvf x n_features)).
GVFs whose traces evolve identically share one trace: same gamma*lambda (and, for dutch traces, the same alpha).  For
such a group with rho = gamma*lambda, write the shared trace as e_t[j] = rho^(t-E) a_j, so the trace of a feature
decays without being touched, and keep a per-GVF running sum P_t = sum_{E<=tau<t} rho^(tau-E) m k_{tau+1} of the
trace-weighted update coefficients (k = delta, or delta + V - V_old for dutch traces; m = alpha_i when the shared
trace leaves alpha out).  Then every weight is exactly

    theta_t[j] = W[j] + a_j P_t,

and a step only touches the active features: when a_j changes by da (a trace bump at an active feature),
W[j] -= da P_t keeps theta_t[j] unchanged.  To keep the scaled quantities well conditioned, when rho^-(t-E) exceeds
a limit R the epoch E is moved to t: W += a P_t (all features, once per epoch), a *= rho^(t-E), P = 0.
Nothing is truncated; this reorders floating-point operations only (round-off grows with R, which
is 1e4 for float64, 16 for float32).  Groups with rho = 0 (lambda = 0 or gamma = 0) update their active weights
directly.  The row operations on the active features are fused numba kernels (``kernels.py``): one pass over the
active rows of W each, with no temporaries.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence

import numpy as np

from gvf.learners.checks import (
    FORMS,
    DivergenceError,
    check_active,
    check_cumulant,
    check_finite,
    check_hyperparameters,
)
from gvf.learners.kernels import add_outer, group_predict, group_stream, rows_add, rows_add_outer, rows_sum

__all__ = ["Horde", "DivergenceError", "TRACES", "FORMS"]

TRACES = ("accumulating", "replacing", "true_online")


class _Group:
    """GVFs sharing one trace (same rho, and same alpha for dutch traces)."""

    def __init__(self, members, rho, gamma, beta, m, alpha, n_features, dtype, limit):
        self.members = members  # indices into the Horde's GVF order
        self.rho = float(rho)
        self.gamma = gamma
        self.beta = beta
        self.m = m  # per-GVF multiplier of the shared trace
        self.alpha = float(alpha)  # dutch traces: the group's alpha (inside the trace)
        self.direct = self.rho == 0.0
        n = len(members)
        self.W = np.zeros((n_features, n), dtype=dtype)
        self.a = np.zeros(n_features, dtype=np.float64)
        self.P = np.zeros(n, dtype=np.float64)
        self.scale = 1.0  # rho^(t-E)
        self.limit = limit
        self.v_old = np.zeros(n, dtype=np.float64)

    def values(self, active: np.ndarray) -> np.ndarray:
        v = rows_sum(self.W, active, np.empty(self.W.shape[1]))
        if not self.direct:
            v += self.a[active].sum() * self.P
        return v

    def theta(self) -> np.ndarray:
        """Dense (n_features, n) weights."""
        return self.W + np.outer(self.a, self.P).astype(self.W.dtype) if not self.direct else self.W.copy()

    def set_theta(self, theta: np.ndarray) -> None:
        self.W[...] = theta if self.direct else theta - np.outer(self.a, self.P)

    def rescale(self) -> None:
        """Move the epoch to now: fold a P into W, rescale a, zero P (exact re-parametrisation)."""
        add_outer(self.W, self.a, self.P)
        self.a *= self.scale
        self.P[:] = 0.0
        self.scale = 1.0


class Horde:
    """Many GVFs over one binary feature vector.  See the module docstring for the equations.

    Args:
      n_features: length of the (binary) feature vector.
      gamma: (n_gvf,) continuation probabilities in [0, 1).
      lam: trace decay, scalar or (n_gvf,), in [0, 1].
      alpha: step size before normalisation by ||phi||_0, scalar or (n_gvf,).
      trace: "accumulating" | "replacing" | "true_online".
      form: "cumulative" (Eq. 1) | "instantaneous" (Eq. 2, cumulant scaled by beta = 1 - gamma).
      dtype: dtype of the weights.
      names: optional GVF names used in error messages.

    ``update`` assumes consecutive calls form one stream (``active_tp1`` of a call is ``active_t`` of the next);
    call ``reset_traces()`` at the start of a new, unrelated stream.  Active index arrays must not repeat an index (refused).
    """

    def __init__(self, n_features: int, gamma, lam=0.9, alpha=0.1, trace: str = "accumulating",
                 form: str = "cumulative", dtype=np.float64, names: Sequence[str] | None = None):
        if trace not in TRACES:
            raise ValueError(f"Horde: trace must be one of {TRACES}, got '{trace}'")
        gamma, lam, alpha = check_hyperparameters("Horde", n_features, gamma, lam, alpha, form)
        n = gamma.shape[0]
        self.n_features = int(n_features)
        self.n_gvf = n
        self.gamma, self.lam, self.alpha = gamma, lam, alpha
        self.trace, self.form = trace, form
        self.dtype = np.dtype(dtype)
        if self.dtype not in (np.float32, np.float64):
            raise ValueError(f"Horde: dtype must be float32 or float64, got {self.dtype}")
        self.names = list(names) if names is not None else [f"gvf{i}" for i in range(n)]
        if len(self.names) != n:
            raise ValueError(f"Horde: {len(self.names)} names for {n} GVFs")
        self.beta = np.ones(n) if form == "cumulative" else 1.0 - gamma
        self.t = 0
        limit = 1e4 if self.dtype == np.float64 else 16.0
        rho = gamma * lam
        keys: dict[tuple, list[int]] = {}
        for i in range(n):
            key = (rho[i], alpha[i]) if trace == "true_online" else (rho[i],)
            keys.setdefault(key, []).append(i)
        self._groups = []
        for key, members in keys.items():
            idx = np.array(members)
            m = np.ones(len(idx)) if trace == "true_online" else alpha[idx]
            self._groups.append(_Group(idx, key[0], gamma[idx], self.beta[idx], m, alpha[idx[0]],
                                       self.n_features, self.dtype, limit))

    # ------------------------------------------------------------------------------------------------------------
    def _check_active(self, active, what: str) -> np.ndarray:
        return check_active(active, self.n_features, "Horde", what)

    def predict(self, active) -> np.ndarray:
        """Predictions theta^T phi for the feature vector with the given active indices: (n_gvf,)."""
        active = self._check_active(active, "active")
        out = np.empty(self.n_gvf)
        with np.errstate(over="ignore", invalid="ignore"):
            for g in self._groups:
                out[g.members] = g.values(active)
        check_finite(out, self.names, self.t, "prediction", "lower alpha or check the cumulant")
        return out

    def update(self, active_t, active_tp1, cumulant_tp1) -> np.ndarray:
        """One TD(lambda) step on the transition phi_t -> phi_{t+1} with cumulants c_{t+1}; returns delta_{t+1}."""
        A = self._check_active(active_t, "active_t")
        B = self._check_active(active_tp1, "active_tp1")
        c = check_cumulant(cumulant_tp1, self.n_gvf, "Horde")
        s = 1.0 / max(1, A.size)  # 1 / max(1, ||phi_t||_0)
        delta = np.empty(self.n_gvf)
        with np.errstate(over="ignore", invalid="ignore"):  # non-finite results are caught just below
            for g in self._groups:
                delta[g.members] = self._step_group(g, A, B, c[g.members], s)
        check_finite(delta, self.names, self.t, "TD error", "lower alpha or check the cumulant", c)
        self.t += 1
        return delta

    def _step_group(self, g: _Group, A, B, c, s) -> np.ndarray:
        dutch = self.trace == "true_online"
        W = g.W
        n = W.shape[1]
        v_t = rows_sum(W, A, np.empty(n))
        alpha_t = g.alpha * s
        if g.direct:  # rho = 0: e_t = alpha_t phi_t exactly; theta += delta e_t (+ the dutch correction)
            v_tp1 = rows_sum(W, B, np.empty(n))
            delta = g.beta * c + g.gamma * v_tp1 - v_t  # Eqs. 1-2
            # dutch: (delta + V - V_old) alpha_t - alpha_t (V - V_old) = alpha_t delta
            rows_add(W, A, (alpha_t if dutch else s * g.m) * delta)
            g.v_old = v_tp1
            return delta
        a, P = g.a, g.P
        aA = a[A]
        v_t += aA.sum() * P
        sc = g.scale  # rho^(t-E): e_t[j] = sc * a_j once the bump below is applied
        # The bump da of the scaled trace at the active features, and W[A] -= da P_t so theta_t is unchanged.
        if self.trace == "accumulating":  # e_t = rho e_{t-1} + alpha_t phi_t  (Eq. 3; alpha kept in m)
            da = s / sc
            rows_add(W, A, -da * P)
            a[A] = aA + da
        elif self.trace == "replacing":  # e_t[j] = alpha_t on A_t
            da = s / sc - aA
            rows_add_outer(W, A, -da, P)
            a[A] = s / sc
        else:  # dutch: e_t = rho e_{t-1} + alpha_t (1 - rho e_{t-1}^T phi_t) phi_t, with rho e_{t-1}[j] = sc a_j
            da = alpha_t * (1.0 - sc * aA.sum()) / sc
            # ... together with the direct term of theta_{t+1}: - alpha_t (V_t - V_old) phi_t
            rows_add(W, A, -(da * P + alpha_t * (v_t - g.v_old)))
            a[A] = aA + da
        # theta_t[B] = W[B] + a[B] P_t still: the bump left theta_t unchanged
        v_tp1 = rows_sum(W, B, np.empty(n)) + a[B].sum() * P
        if dutch:  # W[A] already holds theta_{t+1}'s direct term; theta_t^T phi_{t+1} is without it
            v_tp1 += alpha_t * (v_t - g.v_old) * np.count_nonzero(np.isin(B, A, assume_unique=True))
        delta = g.beta * c + g.gamma * v_tp1 - v_t  # Eqs. 1-2
        if dutch:
            k = delta + v_t - g.v_old
            g.v_old = v_tp1
        else:
            k = delta
        # theta_{t+1} = theta_t + m k e_t  <=>  P_{t+1} = P_t + rho^(t-E) m k   (Eq. 4)
        P += (sc * g.m) * k
        g.scale = sc * g.rho
        if g.scale * g.limit < 1.0:
            g.rescale()
        return delta

    # ------------------------------------------------------------------------------------------------------------
    def learn_stream(self, rows, cumulants, prev=None) -> np.ndarray:
        """Many steps at once: the same as, in a Python loop (``y_0 = predict(rows[0])`` when ``prev`` is None),

            for t in range(0 if prev is not None else 1, T):
                update(rows[t - 1] if t else prev, rows[t], cumulants[t]);  Y[t] = predict(rows[t])

        -- the same updates in the same order (one numba kernel per trace group, ``kernels.group_stream``), so up to
        the order of a few floating-point sums.  ``rows`` (T, k): active features per step (distinct indices per row);
        ``cumulants`` (T, n_gvf): c_t; ``prev``: the last row of the stream so far (the first transition is
        prev -> rows[0]).  Returns Y (T, n_gvf).  Dutch traces (``true_online``) take the Python loop.  A divergence
        raises the loop's :class:`DivergenceError` at the step it happens (the steps are then repeated one by one
        from the state before the call)."""
        R = np.ascontiguousarray(rows, dtype=np.int64)
        C = np.ascontiguousarray(cumulants, dtype=np.float64)
        T = R.shape[0] if R.ndim == 2 else 0
        if R.ndim != 2 or C.shape != (T, self.n_gvf):
            raise ValueError(f"Horde.learn_stream: rows must be (T, k) and cumulants (T, {self.n_gvf}), got "
                             f"{np.shape(rows)} and {np.shape(cumulants)}")
        P0 = None if prev is None else self._check_active(np.asarray(prev, dtype=np.int64), "prev")
        Y = np.empty((T, self.n_gvf))
        if T == 0:
            return Y
        self._check_rows(R)
        if self.trace == "true_online":
            return self._loop_stream(R, C, P0, Y)
        saved = [(g.W.copy(), g.a.copy(), g.P.copy(), g.scale) for g in self._groups]
        bad = -1
        for g in self._groups:
            Yg = np.empty((T, len(g.members)))
            g.scale, b = group_stream(g.W, g.a, g.P, g.scale, g.rho, g.limit, g.gamma, g.beta, g.m,
                                      self.trace == "replacing", R, np.ascontiguousarray(C[:, g.members]),
                                      P0 if P0 is not None else R[0], P0 is not None, Yg)
            Y[:, g.members] = Yg
            if b >= 0:
                bad = b
                break
        if bad >= 0:  # the loop raises the error at its step (or, if its sums stay finite, gives the result)
            for g, (W, a, P, sc) in zip(self._groups, saved):
                g.W[...], g.a[...], g.P[...], g.scale = W, a, P, sc
            return self._loop_stream(R, C, P0, Y)
        self.t += T if P0 is not None else T - 1
        return Y

    def _loop_stream(self, R, C, P0, Y) -> np.ndarray:
        if P0 is None:
            Y[0] = self.predict(R[0])
        for t in range(0 if P0 is not None else 1, R.shape[0]):
            self.update(R[t - 1] if t else P0, R[t], C[t])
            Y[t] = self.predict(R[t])
        return Y

    def predict_rows(self, rows) -> np.ndarray:
        """``predict`` of every row of ``rows`` (T, k), without learning: (T, n_gvf)."""
        R = np.ascontiguousarray(rows, dtype=np.int64)
        if R.ndim != 2:
            raise ValueError(f"Horde.predict_rows: rows must be (T, k), got {np.shape(rows)}")
        self._check_rows(R)
        Y = np.empty((R.shape[0], self.n_gvf))
        for g in self._groups:
            Yg = np.empty((R.shape[0], len(g.members)))
            group_predict(g.W, g.a, g.P, g.direct, R, Yg)
            Y[:, g.members] = Yg
        for t in np.flatnonzero(~np.isfinite(Y).all(axis=1))[:1]:
            check_finite(Y[t], self.names, self.t, "prediction", "lower alpha or check the cumulant")
        return Y

    def _check_rows(self, R: np.ndarray) -> None:
        """Every row: indices in [0, n_features), none repeated (what ``check_active`` asks of one row)."""
        if R.size and (R.min() < 0 or R.max() >= self.n_features):
            raise IndexError(f"Horde: rows hold an index outside [0, {self.n_features})")
        if R.shape[1] > 1:
            srt = np.sort(R, axis=1)
            rep = np.flatnonzero((np.diff(srt, axis=1) == 0).any(axis=1))
            if rep.size:
                self._check_active(R[rep[0]], f"rows[{int(rep[0])}]")  # raises, naming the index

    def reset_traces(self) -> None:
        """Start a new stream: zero every trace (and the dutch V_old); weights are kept."""
        for g in self._groups:
            if not g.direct:
                g.rescale()
                g.a[:] = 0.0
            g.v_old[:] = 0.0

    @property
    def weights(self) -> np.ndarray:
        """(n_gvf, n_features) weights theta (a fresh array)."""
        out = np.empty((self.n_gvf, self.n_features), dtype=self.dtype)
        for g in self._groups:
            out[g.members] = g.theta().T
        return out

    @weights.setter
    def weights(self, theta) -> None:
        theta = np.asarray(theta, dtype=np.float64)
        if theta.shape != (self.n_gvf, self.n_features):
            raise ValueError(f"Horde: weights must have shape ({self.n_gvf}, {self.n_features}), got {theta.shape}")
        if not np.all(np.isfinite(theta)):
            raise ValueError("Horde: weights must be finite")
        for g in self._groups:
            g.set_theta(theta[g.members].T)

    # ------------------------------------------------------------------------------------------------------------
    def hyperparameters(self) -> dict:
        return {"n_features": self.n_features, "gamma": self.gamma.tolist(), "lam": self.lam.tolist(),
                "alpha": self.alpha.tolist(), "trace": self.trace, "form": self.form, "dtype": self.dtype.name,
                "names": self.names, "t": self.t}

    def save(self, path) -> tuple[Path, Path]:
        """Write ``<path>.npz`` (weights) and ``<path>.json`` (hyperparameters).  No pickle.  Traces are not saved:
        a loaded Horde starts a new stream."""
        base = Path(path)
        base = base.with_suffix("") if base.suffix in (".npz", ".json") else base
        base.parent.mkdir(parents=True, exist_ok=True)
        npz, js = base.with_name(base.name + ".npz"), base.with_name(base.name + ".json")
        np.savez(npz, weights=self.weights)
        js.write_text(json.dumps(self.hyperparameters(), indent=1))
        return npz, js

    @classmethod
    def load(cls, path) -> "Horde":
        base = Path(path)
        base = base.with_suffix("") if base.suffix in (".npz", ".json") else base
        npz, js = base.with_name(base.name + ".npz"), base.with_name(base.name + ".json")
        try:
            hp = json.loads(js.read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise ValueError(f"Horde.load: cannot read hyperparameters from {js}: {e}") from e
        required = ("n_features", "gamma", "lam", "alpha", "trace", "form", "dtype", "names")
        missing = [k for k in required if k not in hp]
        if missing:
            raise ValueError(f"Horde.load: {js} lacks key(s) {missing}")
        h = cls(hp["n_features"], np.array(hp["gamma"]), np.array(hp["lam"]), np.array(hp["alpha"]),
                trace=hp["trace"], form=hp["form"], dtype=np.dtype(hp["dtype"]), names=hp["names"])
        try:
            with np.load(npz, allow_pickle=False) as f:
                w = f["weights"]
        except (OSError, ValueError, KeyError) as e:
            raise ValueError(f"Horde.load: cannot read weights from {npz}: {e}") from e
        if w.shape != (h.n_gvf, h.n_features):
            raise ValueError(f"Horde.load: {npz} holds weights of shape {w.shape}, expected "
                             f"({h.n_gvf}, {h.n_features}) from {js}")
        h.weights = w
        h.t = int(hp.get("t", 0))
        return h
