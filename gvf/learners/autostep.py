r"""TD(lambda) with per-weight adaptive step sizes: Autostep extended to TD(lambda), for many GVFs on one feature vector.

Sources.
  [A]  A. R. Mahmood, R. S. Sutton, T. Degris, P. M. Pilarski, "Tuning-free step-size adaptation", ICASSP 2012,
       Table 1 (Autostep; lines A3-A9 below).  Recommended mu = 0.01, tau = 1e4.
  [K]  A. Kearney, V. Veeriah, J. Travnik, R. S. Sutton, P. M. Pilarski, "TIDBD: Adapting Temporal-difference
       Step-sizes Through Stochastic Meta-descent", arXiv:1804.03334 (2018), and its extended version "Learning Feature
       Relevance Through Step Size Adaptation in Temporal-Difference Learning", arXiv:1903.03252 (2019), Algorithm 6
       "AutoStep style normalized TIDBD(lambda)" (ordinary-gradient TIDBD with Autostep's normaliser and its
       effective-step-size bound).
  [S]  Sherstan & Pilarski, Eqs. 1-4: the TD error, the cumulative/instantaneous forms and the step size normalised by
       ||phi||_0 inside the accumulating trace, exactly as ``Horde`` (horde.py) implements them.

Notation, per GVF (every GVF k has its own copy of every quantity below; the index k is dropped) and per weight i.
phi_t is binary, given by its active indices A_t; n_t = max(1, ||phi_t||_0).  abar_{t,i} > 0 is weight i's step size
in the units of Horde's ``alpha`` (abar_{0,i} = alpha); the step size it applies at step t is abar_{t,i} / n_t, so the
learner starts exactly like the fixed-step Horde.  In [A]/[K] the trace z carries no step size and the update is
alpha_i delta z_i; here, as in Horde, the step size lives inside the trace, e_{t,i} = sum_k (gamma lambda)^{t-k}
(abar_{k,i} / n_k) phi_{k,i}, which equals alpha_i z_{t,i} of [K] whenever alpha_i is constant, so every "alpha_i z_i"
of [K] is "e_i" here.  This keeps meta_rate = 0 identical to Horde (test_autostep.py checks it) even when n_t varies.

One step on the transition phi_t -> phi_{t+1} with cumulant c_{t+1}, theta_t the weights before the update:

  (1) delta_{t+1} = b c_{t+1} + gamma theta_t^T phi_{t+1} - theta_t^T phi_t,  b = 1 (cumulative) or 1 - gamma
                                                                               (instantaneous)            [S, Eqs. 1-2]
  (2) g_{t,i} = phi_{t,i} - gamma phi_{t+1,i}      (= -d delta_{t+1} / d theta_i: Autostep's x_i for TD,
                                                     the "-(gamma phi' - phi)" of [K])
  (3) ebar_{t,i} = gamma lambda e_{t-1,i} + (abar_{t,i} / n_t) phi_{t,i}      (trace with the step sizes before (5))
  (4) eta_{t+1,i} = max( |delta g_i h_{t,i}|,
                         eta_{t,i} + (1/tau) [g_i ebar_{t,i}]^+ (|delta g_i h_{t,i}| - eta_{t,i}) )            [A4, K]
  (5) abar'_{i} = abar_{t,i} exp( mu delta g_i h_{t,i} / eta_{t+1,i} )   if eta_{t+1,i} > 0, else abar_{t,i}   [A5, K]
  (6) M_t = max( 1, sum_i g_i etilde_{t,i} ),  etilde_{t,i} = gamma lambda e_{t-1,i} + (abar'_i / n_t) phi_{t,i}  [A6, K]
  (7) abar_{t+1,i} = abar'_i / M_t,   e_{t,i} = etilde_{t,i} / M_t                                          [A7, K]
  (8) theta_{t+1} = theta_t + delta_{t+1} e_t                                                         [S, Eq. 4; A8]
  (9) h_{t+1,i} = h_{t,i} [1 - g_i e_{t,i}]^+ + delta_{t+1} e_{t,i}                                       [A9, K]

What the lines mean.  h_i estimates d theta_i / d log abar_i (the IDBD/Autostep sensitivity), so
-delta g_i h_i = d(delta^2/2)/d log abar_i and (5) is a normalised meta-gradient step on delta^2/2, of size at most
mu in log abar per step because eta_{t+1,i} >= |delta g_i h_{t,i}| by (4).  Since delta becomes
delta (1 - sum_i g_i e_{t,i}) when the update (8) is applied to this same transition, (6)-(7) keep the effective
step sum_i g_i e_{t,i} <= 1: no update overshoots the TD target on its own transition, whatever alpha (a too-large
alpha is cut back instead of diverging: test_autostep.py runs alpha = 50, which makes Horde diverge).  The bound acts
even with mu = 0; with mu = 0 and M_t = 1 throughout, (1)-(9) are Horde's accumulating TD(lambda).  (5) is invariant
to a scaling of h (eta scales with it).

Behaviour (measured, see README): the meta rate mu bounds how fast step sizes move (a factor e^mu per step at
most, and |delta g h| / eta is usually well below 1).  At [A]'s mu = 0.01 they move the right way but a 3,000-step
log is short for them; on a 10^4-step task mu = 0.1 reaches the best fixed alpha from 30x below it.

Choices where the sources leave room (each is a deliberate, documented deviation from a literal reading of [K]):
  * (3), (6) use the trace that *this* step's update applies (it includes phi_t), as Autostep [A] uses the current
    x_t; Alg. 6 of [K] lists the trace update after the normaliser and M, which would bound the previous update
    (with lambda = 0 it would use phi_{t-1}).  (4) uses the step sizes before (5), as [A4] does.
  * (4) tracks the same quantity |delta g_i h_i| in both places (Autostep's form); Alg. 6 of [K] prints
    |delta phi_i h_i| inside the decay term.  The decay rate [g_i ebar_i]^+ is clipped at 0: Autostep's rate
    alpha_i x_i^2 is never negative, whereas g_i ebar_i is negative for a feature that is about to become active.
  * The step sizes are not clipped (some implementations clip log alpha to [-10, 2]); (5) and (7) already bound them.

Implementation.  Traces, h, eta and the step sizes are dense (n_features, n_gvf) float64 arrays; a step costs
O(n_gvf x n_features): two dense passes (the trace decay gamma lambda e_{t-1}, then (8) and (9) fused), a third when
M_t > 1; (2)-(7) touch only the rows of A_t u A_{t+1}, where g != 0.  The step is one numba kernel
(``_autostep_step``): on the lightbump_transfer shape (12 GVFs x 1,837 features) the same equations in numpy ran
7.8x slower than the fixed-step Horde (3,200 against 24,700 updates/s), the kernel 1.4-1.5x slower (14,600 against
20,900; benchmarks/autostep.py), so numba pays.
``reset_traces`` zeroes e only: h, eta and the step sizes are learned quantities, not episode state.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence

import numba as nb
import numpy as np

from gvf.learners.checks import check_active, check_cumulant, check_finite, check_hyperparameters, per_gvf
from gvf.learners.kernels import rows_sum

__all__ = ["AutostepHorde", "DEFAULT_META_RATE", "DEFAULT_TAU"]

DEFAULT_META_RATE = 0.01  # mu of [A] (its recommended value)
DEFAULT_TAU = 1e4  # tau of [A] (its recommended value)


class AutostepHorde:
    """Many GVFs over one binary feature vector, each weight with its own Autostep-adapted step size.

    Same interface as ``Horde``; see the module docstring for the equations.

    Args:
      n_features: length of the (binary) feature vector.
      gamma: (n_gvf,) continuation probabilities in [0, 1).
      lam: trace decay, scalar or (n_gvf,), in [0, 1].
      alpha: initial step size before normalisation by ||phi||_0 (abar_0), scalar or (n_gvf,); 0 freezes a GVF.
      trace: only "accumulating".
      form: "cumulative" | "instantaneous".
      dtype: dtype of the weights (the step-size state is float64).
      names: optional GVF names used in error messages.
      meta_rate: mu, the meta step size, scalar or (n_gvf,), >= 0 (0: fixed steps, bounded by (6)-(7)).
      tau: Autostep's normaliser time constant, scalar or (n_gvf,), > 0.
    """

    def __init__(self, n_features: int, gamma, lam=0.9, alpha=0.1, trace: str = "accumulating",
                 form: str = "cumulative", dtype=np.float64, names: Sequence[str] | None = None,
                 meta_rate=DEFAULT_META_RATE, tau=DEFAULT_TAU):
        if trace != "accumulating":
            raise ValueError(f"AutostepHorde: trace must be 'accumulating' (the only trace Autostep-TD is derived "
                             f"for here), got '{trace}'")
        gamma, lam, alpha = check_hyperparameters("AutostepHorde", n_features, gamma, lam, alpha, form)
        n = gamma.shape[0]
        mu = per_gvf(meta_rate, n, "meta_rate", "AutostepHorde")
        tau = per_gvf(tau, n, "tau", "AutostepHorde")
        if np.any(mu < 0):
            raise ValueError(f"AutostepHorde: meta_rate must be >= 0, got {mu}")
        if np.any(tau <= 0):
            raise ValueError(f"AutostepHorde: tau must be > 0, got {tau}")
        self.n_features = int(n_features)
        self.n_gvf = n
        self.gamma, self.lam, self.alpha = gamma, lam, alpha
        self.meta_rate, self.tau = mu, tau
        self.trace, self.form = trace, form
        self.dtype = np.dtype(dtype)
        if self.dtype not in (np.float32, np.float64):
            raise ValueError(f"AutostepHorde: dtype must be float32 or float64, got {self.dtype}")
        self.names = list(names) if names is not None else [f"gvf{i}" for i in range(n)]
        if len(self.names) != n:
            raise ValueError(f"AutostepHorde: {len(self.names)} names for {n} GVFs")
        self.beta = np.ones(n) if form == "cumulative" else 1.0 - gamma  # b of (1)
        self._rho = gamma * lam  # gamma lambda of (3)
        self._inv_tau = 1.0 / tau
        self.t = 0
        shape = (self.n_features, n)  # feature-major: the rows of the active features are contiguous
        self._W = np.zeros(shape, dtype=self.dtype)  # theta
        self._E = np.zeros(shape)  # e (holds gamma lambda e_{t-1} between (3) and (7) within a step)
        self._H = np.zeros(shape)  # h
        self._eta = np.zeros(shape)  # eta
        self._abar = np.broadcast_to(alpha, shape).copy()  # abar
        self._mark = np.zeros(self.n_features, dtype=np.int8)  # scratch of the kernel: 1 = in A_t, 2 = in A_{t+1}

    # ------------------------------------------------------------------------------------------------------------
    def _check_active(self, active, what: str) -> np.ndarray:
        return check_active(active, self.n_features, "AutostepHorde", what)

    def predict(self, active) -> np.ndarray:
        """Predictions theta^T phi for the feature vector with the given active indices: (n_gvf,)."""
        active = self._check_active(active, "active")
        with np.errstate(over="ignore", invalid="ignore"):
            out = self._W[active].sum(axis=0, dtype=np.float64)
        check_finite(out, self.names, self.t, "prediction", "check the cumulant")
        return out

    def update(self, active_t, active_tp1, cumulant_tp1) -> np.ndarray:
        """One Autostep TD(lambda) step on phi_t -> phi_{t+1} with cumulants c_{t+1}; returns delta_{t+1}."""
        A = self._check_active(active_t, "active_t")
        B = self._check_active(active_tp1, "active_tp1")
        c = check_cumulant(cumulant_tp1, self.n_gvf, "AutostepHorde")
        W = self._W
        s = 1.0 / max(1, A.size)  # 1 / n_t
        with np.errstate(over="ignore", invalid="ignore"):
            v_t = rows_sum(W, A, np.empty(self.n_gvf))  # theta_t^T phi_t
            v_tp1 = rows_sum(W, B, np.empty(self.n_gvf))  # theta_t^T phi_{t+1}
            delta = self.beta * c + self.gamma * v_tp1 - v_t  # (1)
        check_finite(delta, self.names, self.t, "TD error", "check the cumulant", c)  # before any state changes
        _autostep_step(W, self._E, self._H, self._eta, self._abar, A, B, self._mark, self.gamma, self._rho,
                       self.meta_rate, self._inv_tau, s, delta)  # (2)-(9)
        self.t += 1
        return delta

    # ------------------------------------------------------------------------------------------------------------
    def reset_traces(self) -> None:
        """Start a new stream: zero every eligibility trace e.  Weights, step sizes, h and eta are kept."""
        self._E[...] = 0.0

    @property
    def weights(self) -> np.ndarray:
        """(n_gvf, n_features) weights theta (a fresh array)."""
        return self._W.T.copy()

    @weights.setter
    def weights(self, theta) -> None:
        self._W[...] = self._checked(theta, "weights").T

    @property
    def step_sizes(self) -> np.ndarray:
        """(n_gvf, n_features) per-weight step sizes abar in the units of ``alpha`` (the step applied at step t is
        abar / max(1, ||phi_t||_0)); a fresh array."""
        return self._abar.T.copy()

    @step_sizes.setter
    def step_sizes(self, abar) -> None:
        a = self._checked(abar, "step_sizes")
        if np.any(a < 0):
            raise ValueError("AutostepHorde: step_sizes must be >= 0")
        self._abar[...] = a.T

    def _checked(self, x, what: str) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (self.n_gvf, self.n_features):
            raise ValueError(f"AutostepHorde: {what} must have shape ({self.n_gvf}, {self.n_features}), got {x.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError(f"AutostepHorde: {what} must be finite")
        return x

    # ------------------------------------------------------------------------------------------------------------
    def hyperparameters(self) -> dict:
        return {"learner": "autostep", "step_size": "autostep", "n_features": self.n_features,
                "gamma": self.gamma.tolist(), "lam": self.lam.tolist(), "alpha": self.alpha.tolist(),
                "meta_rate": self.meta_rate.tolist(), "tau": self.tau.tolist(), "trace": self.trace,
                "form": self.form, "dtype": self.dtype.name, "names": self.names, "t": self.t}

    def save(self, path) -> tuple[Path, Path]:
        """Write ``<path>.npz`` (weights, step sizes, h, eta) and ``<path>.json`` (hyperparameters).  No pickle.
        Traces are not saved: a loaded learner starts a new stream."""
        base = Path(path)
        base = base.with_suffix("") if base.suffix in (".npz", ".json") else base
        base.parent.mkdir(parents=True, exist_ok=True)
        npz, js = base.with_name(base.name + ".npz"), base.with_name(base.name + ".json")
        np.savez(npz, weights=self.weights, step_sizes=self.step_sizes, h=self._H.T.copy(), eta=self._eta.T.copy())
        js.write_text(json.dumps(self.hyperparameters(), indent=1))
        return npz, js

    @classmethod
    def load(cls, path) -> "AutostepHorde":
        base = Path(path)
        base = base.with_suffix("") if base.suffix in (".npz", ".json") else base
        npz, js = base.with_name(base.name + ".npz"), base.with_name(base.name + ".json")
        try:
            hp = json.loads(js.read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise ValueError(f"AutostepHorde.load: cannot read hyperparameters from {js}: {e}") from e
        required = ("n_features", "gamma", "lam", "alpha", "trace", "form", "dtype", "names", "meta_rate", "tau")
        missing = [k for k in required if k not in hp]
        if missing:
            raise ValueError(f"AutostepHorde.load: {js} lacks key(s) {missing}")
        h = cls(hp["n_features"], np.array(hp["gamma"]), np.array(hp["lam"]), np.array(hp["alpha"]),
                trace=hp["trace"], form=hp["form"], dtype=np.dtype(hp["dtype"]), names=hp["names"],
                meta_rate=np.array(hp["meta_rate"]), tau=np.array(hp["tau"]))
        try:
            with np.load(npz, allow_pickle=False) as f:
                arrays = {k: f[k] for k in ("weights", "step_sizes", "h", "eta") if k in f.files}
        except (OSError, ValueError, KeyError) as e:
            raise ValueError(f"AutostepHorde.load: cannot read {npz}: {e}") from e
        if "weights" not in arrays:
            raise ValueError(f"AutostepHorde.load: {npz} holds no 'weights'")
        for k, a in arrays.items():
            if a.shape != (h.n_gvf, h.n_features):
                raise ValueError(f"AutostepHorde.load: {npz} holds {k} of shape {a.shape}, expected "
                                 f"({h.n_gvf}, {h.n_features}) from {js}")
        h.weights = arrays["weights"]
        if "step_sizes" in arrays:
            h.step_sizes = arrays["step_sizes"]
        if "h" in arrays:
            h._H[...] = h._checked(arrays["h"], "h").T
        if "eta" in arrays:
            h._eta[...] = h._checked(arrays["eta"], "eta").T
        h.t = int(hp.get("t", 0))
        return h


@nb.njit(cache=True, nogil=True, fastmath=False, boundscheck=False)
def _autostep_step(W, E, H, eta, abar, A, B, mark, gamma, rho, mu, inv_tau, s, delta):
    """Equations (2)-(9) of the module docstring, in place, for every GVF (column) at once.  Rows are features.
    Only the rows of U = A_t u A_{t+1} (where g != 0) are touched by (2)-(7); the rest is two dense passes."""
    nf, n = W.shape
    # U = A_t u A_{t+1}, and phi_t, phi_{t+1} on U, with a scratch mark (reset before returning)
    for j in A:
        mark[j] = 1
    nU = A.size
    for j in B:
        if mark[j] == 0:
            nU += 1
        mark[j] += 2
    U = np.empty(nU, dtype=np.int64)
    q = 0
    for j in A:
        U[q] = j
        q += 1
    for j in B:
        if mark[j] == 2:
            U[q] = j
            q += 1
    for i in range(nf):  # gamma lambda e_{t-1}: the first term of (3) and (6)
        for k in range(n):
            E[i, k] *= rho[k]
    G = np.empty((nU, n))  # g on U
    Et = np.empty((nU, n))  # etilde on U
    msum = np.zeros(n)
    for r in range(nU):
        j = U[r]
        a = 1.0 if mark[j] & 1 else 0.0  # phi_{t,j}
        b = 1.0 if mark[j] & 2 else 0.0  # phi_{t+1,j}
        for k in range(n):
            g = a - gamma[k] * b  # (2)
            ebar = E[j, k] + s * a * abar[j, k]  # (3)
            x = delta[k] * g * H[j, k]  # delta g_j h_{t,j}
            ax = abs(x)
            rate = g * ebar
            if rate < 0.0:
                rate = 0.0
            et = eta[j, k] + inv_tau[k] * rate * (ax - eta[j, k])
            et = ax if ax > et else et  # (4)
            eta[j, k] = et
            if et > 0.0:
                abar[j, k] *= np.exp(mu[k] * x / et)  # (5)
            G[r, k] = g
            Et[r, k] = E[j, k] + s * a * abar[j, k]  # etilde, (6)
            msum[k] += g * Et[r, k]
    inv = np.empty(n)
    scale = False
    for k in range(n):
        M = msum[k] if msum[k] > 1.0 else 1.0  # (6): M_t
        inv[k] = 1.0 / M
        scale = scale or M > 1.0
    if scale:  # (7): abar_{t+1} = abar' / M_t and the whole trace / M_t
        for i in range(nf):
            for k in range(n):
                abar[i, k] *= inv[k]
                E[i, k] *= inv[k]
    for j in A:  # e_t = gamma lambda e_{t-1} / M_t + abar_{t+1} phi_t / n_t  ((3) with (7))
        for k in range(n):
            E[j, k] += s * abar[j, k]
    for r in range(nU):  # (9), first term: h_t [1 - g e_t]^+  (a factor 1 off U, where g = 0)
        j = U[r]
        for k in range(n):
            f = 1.0 - G[r, k] * Et[r, k] * inv[k]
            H[j, k] *= f if f > 0.0 else 0.0
        mark[j] = 0
    for i in range(nf):
        for k in range(n):
            de = delta[k] * E[i, k]
            W[i, k] += de  # (8): theta_{t+1} = theta_t + delta e_t
            H[i, k] += de  # (9), second term: + delta e_t
