r"""Off-policy GVFs: GTD(lambda) with importance sampling, for many GVFs on one shared binary feature vector.

Sources.
  [M]  H. R. Maei, "Gradient temporal-difference learning algorithms", PhD thesis, University of Alberta, 2011,
       Ch. 6-7: GTD(lambda) with importance sampling; the same e, theta, w updates as GQ(lambda) of
       H. R. Maei & R. S. Sutton, "GQ(lambda): a general gradient algorithm for temporal-difference prediction
       learning with eligibility traces", AGI 2010 (with state values instead of action values).
  [W]  A. White, "Developing a predictive approach to knowledge", PhD thesis, University of Alberta, 2015, the
       chapter on GTD(lambda) for GVFs; and RLPark's GTDLambda.java (T. Degris), which implements exactly
       e = rho (gamma lambda e + x_t), v += alpha_v (delta e - gamma (1 - lambda) (e.w) x_{t+1}),
       w += alpha_w (delta e - (w.x_t) x_t).
  [T]  R. S. Sutton, H. R. Maei, D. Precup, S. Bhatnagar, D. Silver, Cs. Szepesvari, E. Wiewiora, "Fast
       gradient-descent methods for temporal-difference learning with linear function approximation", ICML 2009:
       TDC, which is GTD(lambda) at lambda = 0.
  [S]  Sherstan & Pilarski, Eqs. 1-4: the TD error, the cumulative/instantaneous forms and the step size normalised
       by ||phi||_0 inside the trace, exactly as ``Horde`` (horde.py) implements them.

Every GVF i has its own cumulant c, gamma, lambda, alpha, beta and target policy pi; rho_t = pi(A_t|S_t) / mu(A_t|S_t)
is the importance-sampling ratio of the action the behaviour mu took at step t (given per GVF: GVFs about
different target policies get different rho).  phi_t is binary, given by its active indices A_t, and
n_t = max(1, ||phi_t||_0).  One step on the transition phi_t -> phi_{t+1} with cumulant c_{t+1}, theta_t and w_t
the weights before the update:

  (1) delta_t = b c_{t+1} + gamma theta_t^T phi_{t+1} - theta_t^T phi_t,   b = 1 (form="cumulative", [S] Eq. 1)
                                                                           or 1 - gamma ("instantaneous", Eq. 2)
  (2) e_t = rho_t (gamma lambda e_{t-1} + phi_t / n_t)                     ([M]/[W] trace, with [S] Eq. 3's 1/n_t)
  (3) theta_{t+1} = theta_t + alpha [delta_t e_t - gamma (1 - lambda) (e_t^T w_t) phi_{t+1}]       ([M], [W])
  (4) w_{t+1} = w_t + beta [delta_t e_t - (w_t^T phi_t) phi_t / n_t]                              ([M], [W])

With rho = 1 and w = 0 (beta = 0), (2)-(3) are exactly the Horde's accumulating TD(lambda): alpha e_t of (2) is its
trace gamma lambda e + alpha_t phi_t with alpha_t = alpha / n_t ([S] Eq. 3), so the two agree even when ||phi_t||_0
varies (test_gtd.py checks it to 1e-10).  When n_t = n is constant (tile coding) (1)-(4) are [M]'s GTD(lambda)
with step sizes alpha / n and beta / n (write e = e'/n with e' = rho (gamma lambda e' + phi): alpha e, the correction
alpha (e^T w) and beta (w^T phi) phi / n all carry one factor 1/n).  When n_t varies, 1/n_t inside the trace and
in (4) is [M]'s GTD(lambda) with a state-dependent *interest* i(s) = 1 / ||phi(s)||_0 on every state's lambda-return
error: the expected updates are those of the MSPBE weighted by d_mu(s) i(s), namely E[delta_t e_t] =
Phi^T D_mu I (T^lambda_pi v - v), and E[(w^T phi_t) phi_t / n_t] = Phi^T D_mu I Phi w in (4), so w still estimates
(Phi^T D_mu I Phi)^{-1} E[delta e] and, by [M]'s derivation with i(s) carried in the trace, (3) is the gradient
correction of that objective.  [M] and [W] were not at hand when this was written: (2)-(4) were checked against
RLPark's GTDLambda.java, quoted above, and we found nothing to correct in this reading.
TDC [T] (lambda = 0, e_t = rho_t phi_t / n_t):  theta += alpha_t rho_t (delta phi_t - gamma (phi_t^T w) phi_{t+1}),
w += beta_t (rho_t delta - phi_t^T w) phi_t, with alpha_t = alpha / n_t, beta_t = beta / n_t.

Traces are accumulating only.  ``reset_traces`` zeroes e; theta and w are learned quantities and are kept.

Implementation (exact; O(n_gvf x n_active) per step except where said).
Trace groups: GVFs share one trace e when they share gamma*lambda AND their rho sequence, i.e. their target-policy
name (``policies``; default: one policy for all).  ``update`` refuses a rho that differs within a group.  For a
group with gamma*lambda > 0 the shared trace is e_t = S_t a (a scalar S per group, a vector a), and per GVF
theta = W + a P, w = U + a Q with running sums P, Q of the deferred delta e updates (as in the Horde):
  * (2): S_t = rho_t gamma lambda S_{t-1}, then a_j += rho_t / (n_t S_t) on A_t; the bump da changes a P and a Q
    there, so W[A] -= da P_t, U[A] -= da Q_t keep theta_t and w_t unchanged.
  * (3), (4), the delta e terms: P += alpha delta_t S_t, Q += beta delta_t S_t (O(n_gvf)).
  * (3), the correction: e_t^T w_t = S_t (a^T U + (a^T a) Q), from the dot products a^T a (per group) and a^T U
    (per GVF) maintained at the rows of A_t only, since only they change (O(n_gvf x n_active)); then W[A_{t+1}] -=
    alpha gamma (1 - lambda) (e_t^T w_t), a row update on the active features of phi_{t+1}.
  * (4), the decay: U[A_t] -= beta (w_t^T phi_t) / n_t, and a^T U -= (sum_{A_t} a) beta (w_t^T phi_t) / n_t.
Where the cost is not O(n_gvf x n_active), and why it is amortised.  Both cases below are a "fold" of one group:
W += a P, U += a Q, a *= S (or 0), P = Q = 0, S = 1, and a^T a, a^T U recomputed.  theta and w are unchanged.  A
fold scans the n_features entries of a (skipped when a = 0) and costs O(n_gvf) per nonzero a_j; a_j is nonzero
only at the rows bumped since the group's last reset, so |supp a| <= min(n_features, n_active x steps since then).
  * Epoch move ("rescale", as in the Horde): when the values S took since the epoch began (1 included) would span
    more than R (max S / min S > R; R = 1e4 for float64, 16 for float32, the Horde's limit, which bounds the
    round-off of the scaled representation), the fold keeps the trace (a *= S).  S shrinks by gamma lambda every step
    and grows when rho_t gamma lambda > 1, so an epoch lasts at least ln R / max_t |ln(rho_t gamma lambda)| steps
    (about 920 steps on-policy at gamma lambda = 0.99, the Horde's epoch): O(n_features + n_gvf x |supp a|) once
    per epoch.
  * rho_t = 0 (the behaviour took an action the target policy never takes): e_t = rho_t (...) = 0 exactly, so the
    trace is reset, a fold with a = 0.  It costs O(n_gvf) per row bumped since the last reset, at most the cost of
    the bumps it undoes: on average at most one more pass over the active rows per step (plus the O(n_features)
    scan, skipped on consecutive zeros).
  * Groups with gamma lambda = 0 (TDC, or gamma = 0) keep e_t = rho_t phi_t / n_t implicit and update theta and w
    directly at A_t and A_{t+1} (no fold).
Round-off: the representation reorders floating-point operations only (nothing is truncated); errors grow with R.
All groups step in one numba kernel (``_gtd_step``): one fused pass over the rows of A_t (read and write W and U),
one over the rows of A_{t+1} (read and write W), one over the rows of A_t (read and write U): four row-passes that
write, against the Horde's three passes over W's rows of which one writes.  Where a step is bound by memory traffic
(the nexting scale) GTD is therefore a few times slower than the Horde; where Python overhead dominates (a dozen
GVFs) the single kernel makes it as fast.  benchmarks/gtd.py measures both (README, "Benchmarks").
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence

import numba as nb
import numpy as np

from gvf.learners.checks import check_active, check_cumulant, check_finite, check_hyperparameters, per_gvf

__all__ = ["GTDHorde", "DEFAULT_BETA"]

# beta of (4), normalised by ||phi_t||_0 as alpha is: beta / alpha = 1/2 at the default alpha = 0.1.  On the binary
# counterexample of test_gtd.py (where off-policy TD diverges) the expected update of (theta, w) is unstable for
# beta / alpha = 0.1, stable from 1/4 and fastest near 1/2.  Measured online there (alpha = 0.1, 20,000 steps, 3
# seeds): beta = 0.01 and 0.02 diverge, 0.05 / 0.1 / 0.2 / 0.4 end 0.8-1.6% / 1.2-2.1% / 2.2-3.7% / 4.4-7.4% from
# theta* (a larger beta makes w, hence theta, noisier); on a second, 5-state counterexample beta = 0.05 was also
# the best of that grid.  On-policy w -> 0 and any beta > 0 is sound (TD(lambda) plus a zero-mean correction).
DEFAULT_BETA = 0.05
_WHO = "GTDHorde"


class GTDHorde:
    """Many off-policy GVFs over one binary feature vector, learned by GTD(lambda) with importance sampling.

    Same interface as ``Horde``, plus ``rho_t`` in ``update`` and the secondary weights w; see the module
    docstring for the equations.

    Args:
      n_features: length of the (binary) feature vector.
      gamma: (n_gvf,) continuation probabilities in [0, 1).
      lam: trace decay, scalar or (n_gvf,), in [0, 1].
      alpha: step size of theta before normalisation by ||phi||_0, scalar or (n_gvf,).
      beta: step size of w before normalisation by ||phi||_0, scalar or (n_gvf,), >= 0 (0: w stays 0, i.e.
        off-policy TD(lambda) with importance sampling, which may diverge).
      trace: only "accumulating".
      form: "cumulative" (Eq. 1) | "instantaneous" (Eq. 2, cumulant scaled by b = 1 - gamma).
      dtype: dtype of theta and w (float32 or float64; the trace bookkeeping is float64).
      names: optional GVF names used in error messages.
      policies: optional target-policy name per GVF; GVFs with the same name must get the same rho_t.  Default:
        one policy for all GVFs.

    ``update`` assumes consecutive calls form one stream (``active_tp1`` of a call is ``active_t`` of the next);
    call ``reset_traces()`` at the start of a new, unrelated stream.  Active index arrays must not repeat an index
    (a repeat is refused, before anything changes).
    """

    def __init__(self, n_features: int, gamma, lam=0.9, alpha=0.1, beta=DEFAULT_BETA, trace: str = "accumulating",
                 form: str = "cumulative", dtype=np.float64, names: Sequence[str] | None = None,
                 policies: Sequence[str] | None = None):
        if trace != "accumulating":
            raise ValueError(f"{_WHO}: trace must be 'accumulating' (GTD(lambda) is derived for accumulating "
                             f"traces), got '{trace}'")
        gamma, lam, alpha = check_hyperparameters(_WHO, n_features, gamma, lam, alpha, form)
        n = gamma.shape[0]
        beta = per_gvf(beta, n, "beta", _WHO)
        if np.any(beta < 0):
            raise ValueError(f"{_WHO}: beta must be >= 0, got {beta}")
        self.n_features = int(n_features)
        self.n_gvf = n
        self.gamma, self.lam, self.alpha, self.beta = gamma, lam, alpha, beta
        self.trace, self.form = trace, form
        self.dtype = np.dtype(dtype)
        if self.dtype not in (np.float32, np.float64):
            raise ValueError(f"{_WHO}: dtype must be float32 or float64, got {self.dtype}")
        self.names = list(names) if names is not None else [f"gvf{i}" for i in range(n)]
        if len(self.names) != n:
            raise ValueError(f"{_WHO}: {len(self.names)} names for {n} GVFs")
        if policies is None:
            self.policies = ["target"] * n
        elif isinstance(policies, str):
            raise ValueError(f"{_WHO}: policies must be a sequence of {n} target-policy names, got the string "
                             f"'{policies}'")
        else:
            self.policies = [str(p) for p in policies]
            if len(self.policies) != n:
                raise ValueError(f"{_WHO}: {len(self.policies)} policies for {n} GVFs")
        self.t = 0
        # the most S may vary within one epoch (max S / min S): the round-off bound of the Horde's limit
        self._limit = 1e4 if self.dtype == np.float64 else 16.0
        gl = gamma * lam
        keys: dict[tuple, list[int]] = {}
        for i in range(n):
            keys.setdefault((gl[i], self.policies[i]), []).append(i)
        # columns of W and U are ordered by trace group: group g owns columns span[0, g]:span[1, g]
        self._order = np.array([i for members in keys.values() for i in members], dtype=np.intp)
        self._identity = bool(np.all(self._order == np.arange(n)))  # the columns are already in GVF order
        sizes = np.array([len(m) for m in keys.values()])
        stop = np.cumsum(sizes)
        self._span = np.stack([stop - sizes, stop]).astype(np.int64)
        self._group_of = np.repeat(np.arange(len(sizes)), sizes)  # column -> group
        self._gl = np.array([k[0] for k in keys])
        self._group_policy = [k[1] for k in keys]
        o = self._order
        b = np.ones(n) if form == "cumulative" else 1.0 - gamma[o]  # b of (1)
        self._coef = np.stack([alpha[o], beta[o], b, gamma[o], gamma[o] * (1.0 - lam[o])])  # (3)'s gamma (1 - lambda)
        G = len(sizes)
        shape = (self.n_features, n)  # feature-major: the rows of the active features are contiguous
        self._W = np.zeros(shape, dtype=self.dtype)  # theta = W + a P
        self._U = np.zeros(shape, dtype=self.dtype)  # w = U + a Q
        self._a = np.zeros((G, self.n_features))  # each group's scaled trace: e = S a
        self._col = np.zeros((3, n))  # P, Q, a^T U per column
        self._grp = np.zeros((4, G))  # S, a^T a, max S and min S over the epoch, per group
        self._grp[[0, 2, 3]] = 1.0
        self._empty = np.ones(G, dtype=np.bool_)  # a == 0 (and P = Q = 0)
        self._ones_g = np.ones(G)
        self._rho_buf = np.ones(G)

    # ------------------------------------------------------------------------------------------------------------
    def _check_active(self, active, what: str) -> np.ndarray:
        return check_active(active, self.n_features, _WHO, what)

    def _rho_groups(self, rho_t) -> np.ndarray:
        """rho_t (None, scalar or (n_gvf,)) checked, as one value per trace group."""
        if rho_t is None:
            return self._ones_g
        r = np.asarray(rho_t, dtype=np.float64)
        if r.ndim == 0:  # one ratio for every GVF: no group can disagree
            x = float(r)
            if not 0.0 <= x < np.inf:
                raise ValueError(f"{_WHO}: rho_t must be finite and >= 0 (a ratio pi(a|s) / mu(a|s)), got {x} at "
                                 f"step {self.t}")
            self._rho_buf[:] = x
            return self._rho_buf
        if r.shape != (self.n_gvf,):
            raise ValueError(f"{_WHO}: rho_t must be None, a scalar or have shape ({self.n_gvf},), got shape "
                             f"{np.shape(rho_t)}")
        code, i = _rho_per_group(r, self._order, self._span, self._rho_buf)
        if code == 1:
            raise ValueError(f"{_WHO}: rho_t must be finite and >= 0 (a ratio pi(a|s) / mu(a|s)); GVF "
                             f"'{self.names[i]}' got {r[i]} at step {self.t}")
        if code == 2:
            g = self._group_of[np.flatnonzero(self._order == i)[0]]
            first = self._order[self._span[0, g]]
            raise ValueError(f"{_WHO}: at step {self.t} rho_t differs within a trace group (target policy "
                             f"'{self._group_policy[g]}', gamma*lambda = {self._gl[g]:g}): GVF "
                             f"'{self.names[first]}' has {r[first]}, GVF '{self.names[i]}' has {r[i]}; GVFs about "
                             f"different target policies need different names in `policies`")
        return self._rho_buf

    def _in_gvf_order(self, v: np.ndarray) -> np.ndarray:
        if self._identity:
            return v
        out = np.empty(self.n_gvf)
        out[self._order] = v
        return out

    def predict(self, active) -> np.ndarray:
        """Predictions theta^T phi for the feature vector with the given active indices: (n_gvf,)."""
        active = self._check_active(active, "active")  # 1-D, in range, no index repeated (horde.check_active)
        out = self._in_gvf_order(_values(self._W, self._a, self._col[0], active, self._span))
        check_finite(out, self.names, self.t, "prediction", "lower alpha or check the cumulant")
        return out

    def update(self, active_t, active_tp1, cumulant_tp1, rho_t=None) -> np.ndarray:
        """One GTD(lambda) step on the transition phi_t -> phi_{t+1} with cumulants c_{t+1} and importance-sampling
        ratios rho_t (per GVF, scalar or (n_gvf,); None: 1, on-policy); returns delta_t (Eq. 1), (n_gvf,)."""
        A = self._check_active(active_t, "active_t")
        B = self._check_active(active_tp1, "active_tp1")
        c = check_cumulant(cumulant_tp1, self.n_gvf, _WHO)
        rg = self._rho_groups(rho_t)
        d = np.empty(self.n_gvf)
        # (numba kernels raise no floating-point warnings: non-finite results are caught just below)
        _gtd_step(self._W, self._U, self._a, self._col, self._grp, self._empty, A, B,
                  c if self._identity else c[self._order], rg, 1.0 / max(1, A.size), self._gl, self._span,
                  self._coef, self._limit, d)
        delta = self._in_gvf_order(d)
        check_finite(delta, self.names, self.t, "TD error", "lower alpha or beta, or check the cumulant and rho", c)
        self.t += 1
        return delta

    # ------------------------------------------------------------------------------------------------------------
    def reset_traces(self) -> None:
        """Start a new stream: zero every eligibility trace e.  theta and w are kept."""
        for g in range(self._gl.size):
            _fold(self._W, self._U, self._a, self._col, self._grp, self._empty, g, self._span[0, g],
                  self._span[1, g], 0.0)

    def _dense(self, M: np.ndarray, R: np.ndarray) -> np.ndarray:
        """(n_gvf, n_features) in GVF order of M + a R (per group)."""
        out = np.empty((self.n_gvf, self.n_features), dtype=self.dtype)
        for g in range(self._gl.size):
            k = slice(self._span[0, g], self._span[1, g])
            out[self._order[k]] = (M[:, k] + np.outer(self._a[g], R[k])).T
        return out

    def _set_dense(self, M: np.ndarray, R: np.ndarray, x, what: str) -> None:
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (self.n_gvf, self.n_features):
            raise ValueError(f"{_WHO}: {what} must have shape ({self.n_gvf}, {self.n_features}), got {x.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError(f"{_WHO}: {what} must be finite")
        for g in range(self._gl.size):
            k = slice(self._span[0, g], self._span[1, g])
            M[:, k] = x[self._order[k]].T - np.outer(self._a[g], R[k])
            self._col[2, k] = self._a[g] @ self._U[:, k]  # a^T U for the new U (unchanged if M is W)

    @property
    def weights(self) -> np.ndarray:
        """(n_gvf, n_features) primary weights theta (a fresh array)."""
        return self._dense(self._W, self._col[0])

    @weights.setter
    def weights(self, theta) -> None:
        self._set_dense(self._W, self._col[0], theta, "weights")

    @property
    def secondary_weights(self) -> np.ndarray:
        """(n_gvf, n_features) secondary weights w of Eq. 4 (a fresh array)."""
        return self._dense(self._U, self._col[1])

    @secondary_weights.setter
    def secondary_weights(self, w) -> None:
        self._set_dense(self._U, self._col[1], w, "secondary_weights")

    # ------------------------------------------------------------------------------------------------------------
    def hyperparameters(self) -> dict:
        return {"learner": "gtd", "algorithm": "gtd", "step_size": "fixed", "n_features": self.n_features,
                "gamma": self.gamma.tolist(), "lam": self.lam.tolist(), "alpha": self.alpha.tolist(),
                "beta": self.beta.tolist(), "trace": self.trace, "form": self.form, "dtype": self.dtype.name,
                "names": self.names, "policies": self.policies, "t": self.t}

    def save(self, path) -> tuple[Path, Path]:
        """Write ``<path>.npz`` (weights theta and secondary weights w) and ``<path>.json`` (hyperparameters).
        No pickle.  Traces are not saved: a loaded learner starts a new stream."""
        base = Path(path)
        base = base.with_suffix("") if base.suffix in (".npz", ".json") else base
        base.parent.mkdir(parents=True, exist_ok=True)
        npz, js = base.with_name(base.name + ".npz"), base.with_name(base.name + ".json")
        np.savez(npz, weights=self.weights, secondary_weights=self.secondary_weights)
        js.write_text(json.dumps(self.hyperparameters(), indent=1))
        return npz, js

    @classmethod
    def load(cls, path) -> "GTDHorde":
        base = Path(path)
        base = base.with_suffix("") if base.suffix in (".npz", ".json") else base
        npz, js = base.with_name(base.name + ".npz"), base.with_name(base.name + ".json")
        try:
            hp = json.loads(js.read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise ValueError(f"{_WHO}.load: cannot read hyperparameters from {js}: {e}") from e
        required = ("n_features", "gamma", "lam", "alpha", "beta", "trace", "form", "dtype", "names", "policies")
        missing = [k for k in required if k not in hp]
        if missing:
            raise ValueError(f"{_WHO}.load: {js} lacks key(s) {missing}")
        h = cls(hp["n_features"], np.array(hp["gamma"]), np.array(hp["lam"]), np.array(hp["alpha"]),
                np.array(hp["beta"]), trace=hp["trace"], form=hp["form"], dtype=np.dtype(hp["dtype"]),
                names=hp["names"], policies=hp["policies"])
        try:
            with np.load(npz, allow_pickle=False) as f:
                arrays = {k: f[k] for k in ("weights", "secondary_weights") if k in f.files}
        except (OSError, ValueError, KeyError) as e:
            raise ValueError(f"{_WHO}.load: cannot read weights from {npz}: {e}") from e
        for k in ("weights", "secondary_weights"):
            if k not in arrays:
                raise ValueError(f"{_WHO}.load: {npz} holds no '{k}'")
            if arrays[k].shape != (h.n_gvf, h.n_features):
                raise ValueError(f"{_WHO}.load: {npz} holds {k} of shape {arrays[k].shape}, expected "
                                 f"({h.n_gvf}, {h.n_features}) from {js}")
        h.weights = arrays["weights"]
        h.secondary_weights = arrays["secondary_weights"]
        h.t = int(hp.get("t", 0))
        return h


_opts = dict(cache=True, nogil=True, fastmath=False, boundscheck=False)


@nb.njit(**_opts)
def _rho_per_group(rho, order, span, out):
    """Check rho (per GVF) and write one value per trace group into ``out``.  Returns (0, -1), or (1, i) when GVF i
    has a negative or non-finite rho, or (2, i) when GVF i's rho differs from the first of its group's."""
    for i in range(rho.shape[0]):
        x = rho[i]
        if not (x >= 0.0 and x < np.inf):
            return 1, i
    for g in range(span.shape[1]):
        x = rho[order[span[0, g]]]
        for k in range(span[0, g] + 1, span[1, g]):
            if rho[order[k]] != x:
                return 2, order[k]
        out[g] = x
    return 0, -1


@nb.njit(**_opts)
def _values(W, a, P, idx, span):
    """theta^T phi per column: sum over idx of W[j] + a_g[j] P (theta = W + a P, module docstring)."""
    out = np.zeros(W.shape[1])
    for g in range(span.shape[1]):
        for j in idx:
            aj = a[g, j]
            for k in range(span[0, g], span[1, g]):
                out[k] += W[j, k] + aj * P[k]
    return out


@nb.njit(**_opts)
def _fold(W, U, a, col, grp, empty, g, k0, k1, scale):
    """Start a new epoch of group g now: W += a P, U += a Q on its columns k0:k1, a *= scale (scale = S keeps the
    trace, 0 resets it), P = Q = 0, S = 1; a^T U and a^T a recomputed.  theta and w are unchanged."""
    P, Q, aU = col[0], col[1], col[2]
    if not empty[g]:
        for k in range(k0, k1):
            aU[k] = 0.0
        aa = 0.0
        for j in range(W.shape[0]):
            aj = a[g, j]
            if aj != 0.0:
                an = aj * scale
                for k in range(k0, k1):
                    W[j, k] += aj * P[k]
                    U[j, k] += aj * Q[k]
                    aU[k] += an * U[j, k]
                a[g, j] = an
                aa += an * an
        for k in range(k0, k1):
            P[k] = 0.0
            Q[k] = 0.0
        grp[1, g] = aa
        empty[g] = scale == 0.0
    grp[0, g] = 1.0
    grp[2, g] = 1.0
    grp[3, g] = 1.0


@nb.njit(**_opts)
def _gtd_step(W, U, a, col, grp, empty, A, B, c, rho, s, gl, span, coef, limit, delta):
    """Equations (1)-(4) of the module docstring for every trace group, in place.  Columns are in group order
    (group g owns span[0, g]:span[1, g]); ``rho`` holds one value per group; col = (P, Q, a^T U) per column;
    grp = (S, a^T a, max S, min S over the epoch) per group; coef = (alpha, beta, b, gamma, gamma (1 - lambda)) per
    column.  Writes delta_t into ``delta``.  A and B are checked before (distinct indices in range: the kernel runs
    without bounds checks)."""
    n = W.shape[1]
    P, Q, aU = col[0], col[1], col[2]
    alpha, beta, b, gamma, corr = coef[0], coef[1], coef[2], coef[3], coef[4]
    v_t = np.zeros(n)  # theta_t^T phi_t
    v_tp1 = np.zeros(n)  # theta_t^T phi_{t+1}
    wphi = np.zeros(n)  # w_t^T phi_t
    ew = np.zeros(n)  # e_t^T w_t
    for g in range(gl.shape[0]):
        k0, k1 = span[0, g], span[1, g]
        r = rho[g]
        if r * gl[g] == 0.0:
            # gamma lambda = 0 (a direct group: e_t = rho_t phi_t / n_t), or rho_t = 0: e_t = rho_t (...) = 0 by (2),
            # so reset the trace (fold, a = 0); the same when rho_t gamma lambda underflows to 0 (rho_t < 1e-300),
            # where e_t = rho_t phi_t / n_t to double precision.  Then theta = W, w = U.
            _fold(W, U, a, col, grp, empty, g, k0, k1, 0.0)
            for j in A:
                for k in range(k0, k1):
                    v_t[k] += W[j, k]
                    wphi[k] += U[j, k]
            for k in range(k0, k1):
                ew[k] = r * s * wphi[k]  # e_t^T w_t
            for j in B:
                for k in range(k0, k1):
                    v_tp1[k] += W[j, k]
                    W[j, k] -= alpha[k] * corr[k] * ew[k]  # (3): - alpha gamma (1 - lambda) (e_t^T w_t) phi_{t+1}
            for k in range(k0, k1):
                delta[k] = b[k] * c[k] + gamma[k] * v_tp1[k] - v_t[k]  # (1)
            for j in A:
                for k in range(k0, k1):
                    W[j, k] += alpha[k] * delta[k] * r * s  # (3): + alpha delta_t e_t
                    U[j, k] += beta[k] * s * (delta[k] * r - wphi[k])  # (4)
            continue
        # (2): S_t = rho_t gamma lambda S_{t-1}; start a new epoch first if S over the epoch would span more than R
        Sn = grp[0, g] * r * gl[g]
        hi = max(grp[2, g], Sn)
        lo = min(grp[3, g], Sn)
        if hi > limit * lo:
            _fold(W, U, a, col, grp, empty, g, k0, k1, grp[0, g])
            Sn = r * gl[g]
            hi = max(1.0, Sn)
            lo = min(1.0, Sn)
        grp[2, g] = hi
        grp[3, g] = lo
        da = r * s / Sn  # a_j += rho_t / (n_t S_t) on A_t, so that S_t a = e_t
        aag = grp[1, g]
        sa_old = 0.0
        sa = 0.0
        for j in A:  # a at A_t: the bump, a^T a, and sum_A a before and after
            aj = a[g, j]
            an = aj + da
            a[g, j] = an
            aag += an * an - aj * aj
            sa_old += aj
            sa += an
        for j in A:  # one pass over W[A], U[A]: sum_A W, sum_A U, and the bump's compensation W -= da P, U -= da Q
            for k in range(k0, k1):
                wj = W[j, k]
                uj = U[j, k]
                v_t[k] += wj
                wphi[k] += uj
                W[j, k] = wj - da * P[k]
                U[j, k] = uj - da * Q[k]
        for k in range(k0, k1):
            # a^T U changes by sum_A [(a_j + da)(U_j - da Q) - a_j U_j] = da (sum_A U_j - Q sum_A (a_j + da))
            aU[k] += da * (wphi[k] - sa * Q[k])
            v_t[k] += sa_old * P[k]  # theta_t^T phi_t = sum_A (W_j + a_j P)
            wphi[k] += sa_old * Q[k]  # w_t^T phi_t = sum_A (U_j + a_j Q)
        grp[0, g] = Sn
        grp[1, g] = aag
        empty[g] = False
        for k in range(k0, k1):
            ew[k] = Sn * (aU[k] + aag * Q[k])  # e_t^T w_t = S_t a^T (U + a Q)
        sb = 0.0
        for j in B:
            sb += a[g, j]
        for j in B:  # theta_t^T phi_{t+1} (the bump left theta_t unchanged), and (3)'s correction on phi_{t+1}
            for k in range(k0, k1):
                wj = W[j, k]
                v_tp1[k] += wj
                W[j, k] = wj - alpha[k] * corr[k] * ew[k]
        for k in range(k0, k1):
            v_tp1[k] += sb * P[k]
            delta[k] = b[k] * c[k] + gamma[k] * v_tp1[k] - v_t[k]  # (1)
            P[k] += alpha[k] * delta[k] * Sn  # (3): theta += alpha delta_t e_t
            Q[k] += beta[k] * delta[k] * Sn  # (4): w += beta delta_t e_t
        for k in range(k0, k1):
            wphi[k] *= beta[k] * s  # beta (w_t^T phi_t) / n_t
            aU[k] -= sa * wphi[k]
        for j in A:  # (4): w -= beta (w_t^T phi_t) phi_t / n_t
            for k in range(k0, k1):
                U[j, k] -= wphi[k]
    return 0
