"""Plain, dense, one-GVF-at-a-time TD(lambda): the equations written literally.

A reference for the vectorized ``Horde`` (tests compare the two on random streams) and the naive baseline of
``benchmarks/horde.py``.  Deliberately simple and slow: dense phi, dense traces, one GVF per Python object.

``PlainAutostepGVF`` / ``PlainAutostepHorde``: the same for ``AutostepHorde`` (autostep.py): equations (1)-(9) of its
docstring, one GVF at a time and one weight at a time in plain Python loops, written from the equations, not from the
vectorized code.

``PlainGTDGVF`` / ``PlainGTDHorde``: the same for ``GTDHorde`` (gtd.py): off-policy GTD(lambda), equations (1)-(4) of
its docstring with dense phi, e, theta and w, one GVF at a time.
"""
from __future__ import annotations

import numpy as np

__all__ = ["PlainGVF", "PlainHorde", "PlainAutostepGVF", "PlainAutostepHorde", "PlainGTDGVF", "PlainGTDHorde"]


class PlainGVF:
    def __init__(self, n_features, gamma, lam, alpha, trace="accumulating", form="cumulative"):
        self.theta = np.zeros(n_features)
        self.e = np.zeros(n_features)
        self.gamma, self.lam, self.alpha = float(gamma), float(lam), float(alpha)
        self.trace, self.form = trace, form
        self.v_old = 0.0

    @staticmethod
    def dense(active, n):
        phi = np.zeros(n)
        phi[active] = 1.0
        return phi

    def update(self, phi, phi_next, c):
        g, l = self.gamma, self.lam
        alpha_t = self.alpha / max(1.0, np.count_nonzero(phi))
        r = c * (1.0 - g) if self.form == "instantaneous" else c
        v = self.theta @ phi
        v_next = self.theta @ phi_next
        delta = r + g * v_next - v
        if self.trace == "accumulating":
            self.e = g * l * self.e + alpha_t * phi
            self.theta = self.theta + delta * self.e
        elif self.trace == "replacing":
            self.e = g * l * self.e
            self.e[phi != 0] = alpha_t
            self.theta = self.theta + delta * self.e
        elif self.trace == "true_online":
            self.e = g * l * self.e + alpha_t * phi - alpha_t * g * l * (self.e @ phi) * phi
            self.theta = self.theta + (delta + v - self.v_old) * self.e - alpha_t * (v - self.v_old) * phi
            self.v_old = v_next
        else:
            raise ValueError(self.trace)
        return delta


class PlainHorde:
    """A list of PlainGVFs with the Horde's update signature."""

    def __init__(self, n_features, gamma, lam, alpha, trace="accumulating", form="cumulative"):
        n = len(gamma)
        lam = np.broadcast_to(lam, (n,))
        alpha = np.broadcast_to(alpha, (n,))
        self.n_features = n_features
        self.gvfs = [PlainGVF(n_features, gamma[i], lam[i], alpha[i], trace, form) for i in range(n)]

    def update(self, active_t, active_tp1, cumulant_tp1):
        phi = PlainGVF.dense(active_t, self.n_features)
        phi_next = PlainGVF.dense(active_tp1, self.n_features)
        return np.array([g.update(phi, phi_next, c) for g, c in zip(self.gvfs, cumulant_tp1)])

    def predict(self, active):
        phi = PlainGVF.dense(active, self.n_features)
        return np.array([g.theta @ phi for g in self.gvfs])

    @property
    def weights(self):
        return np.stack([g.theta for g in self.gvfs])


class PlainAutostepGVF:
    """One GVF, Autostep TD(lambda) with accumulating traces, one weight at a time (equations (1)-(9) of autostep.py)."""

    def __init__(self, n_features, gamma, lam, alpha, meta_rate, tau, form="cumulative"):
        n = int(n_features)
        self.n = n
        self.theta = [0.0] * n
        self.e = [0.0] * n
        self.h = [0.0] * n
        self.eta = [0.0] * n
        self.abar = [float(alpha)] * n
        self.gamma, self.lam, self.mu, self.tau = float(gamma), float(lam), float(meta_rate), float(tau)
        self.form = form

    def update(self, phi, phi_next, c):
        n, g_, gl = self.n, self.gamma, self.gamma * self.lam
        phi = [float(p) for p in phi]
        phi_next = [float(p) for p in phi_next]
        n_t = max(1.0, float(sum(1 for p in phi if p != 0.0)))
        b = 1.0 if self.form == "cumulative" else 1.0 - g_
        v = sum(self.theta[i] * phi[i] for i in range(n))
        v_next = sum(self.theta[i] * phi_next[i] for i in range(n))
        delta = b * c + g_ * v_next - v  # (1)
        g = [phi[i] - g_ * phi_next[i] for i in range(n)]  # (2)
        abar_new = [0.0] * n
        for i in range(n):
            ebar = gl * self.e[i] + self.abar[i] / n_t * phi[i]  # (3)
            x = delta * g[i] * self.h[i]
            rate = max(g[i] * ebar, 0.0)
            self.eta[i] = max(abs(x), self.eta[i] + rate / self.tau * (abs(x) - self.eta[i]))  # (4)
            if self.eta[i] > 0.0:
                abar_new[i] = self.abar[i] * np.exp(self.mu * x / self.eta[i])  # (5)
            else:
                abar_new[i] = self.abar[i]
        etilde = [gl * self.e[i] + abar_new[i] / n_t * phi[i] for i in range(n)]  # (6)
        M = max(1.0, sum(g[i] * etilde[i] for i in range(n)))  # (6)
        for i in range(n):
            self.abar[i] = abar_new[i] / M  # (7)
            self.e[i] = etilde[i] / M  # (7)
            self.theta[i] = self.theta[i] + delta * self.e[i]  # (8)
            self.h[i] = self.h[i] * max(1.0 - g[i] * self.e[i], 0.0) + delta * self.e[i]  # (9)
        return delta


class PlainAutostepHorde(PlainHorde):
    """A list of PlainAutostepGVFs with the Horde's update signature."""

    def __init__(self, n_features, gamma, lam, alpha, meta_rate, tau, form="cumulative"):
        n = len(gamma)
        b = [np.broadcast_to(x, (n,)) for x in (lam, alpha, meta_rate, tau)]
        self.n_features = n_features
        self.gvfs = [PlainAutostepGVF(n_features, gamma[k], b[0][k], b[1][k], b[2][k], b[3][k], form)
                     for k in range(n)]

    @property
    def step_sizes(self):
        return np.array([g.abar for g in self.gvfs])


class PlainGTDGVF:
    """One off-policy GVF by GTD(lambda) with importance sampling, dense vectors: equations (1)-(4) of gtd.py as
    written there (Maei 2011; White 2015), with n_t = max(1, ||phi_t||_0) inside the trace and in the w update."""

    def __init__(self, n_features, gamma, lam, alpha, beta, form="cumulative"):
        self.theta = np.zeros(n_features)
        self.w = np.zeros(n_features)
        self.e = np.zeros(n_features)
        self.gamma, self.lam, self.alpha, self.beta = float(gamma), float(lam), float(alpha), float(beta)
        self.form = form

    def update(self, phi, phi_next, c, rho):
        g, l = self.gamma, self.lam
        n_t = max(1.0, float(np.count_nonzero(phi)))
        b = 1.0 if self.form == "cumulative" else 1.0 - g
        delta = b * c + g * (self.theta @ phi_next) - self.theta @ phi  # (1)
        self.e = rho * (g * l * self.e + phi / n_t)  # (2)
        theta = self.theta + self.alpha * (delta * self.e - g * (1.0 - l) * (self.e @ self.w) * phi_next)  # (3)
        self.w = self.w + self.beta * (delta * self.e - (self.w @ phi) * phi / n_t)  # (4), with w_t
        self.theta = theta
        return delta


class PlainGTDHorde(PlainHorde):
    """A list of PlainGTDGVFs with GTDHorde's update signature (rho per GVF)."""

    def __init__(self, n_features, gamma, lam, alpha, beta, form="cumulative"):
        n = len(gamma)
        b = [np.broadcast_to(x, (n,)) for x in (lam, alpha, beta)]
        self.n_features = n_features
        self.gvfs = [PlainGTDGVF(n_features, gamma[k], b[0][k], b[1][k], b[2][k], form) for k in range(n)]

    def update(self, active_t, active_tp1, cumulant_tp1, rho_t=None):
        phi = PlainGVF.dense(active_t, self.n_features)
        phi_next = PlainGVF.dense(active_tp1, self.n_features)
        rho = np.ones(len(self.gvfs)) if rho_t is None else np.broadcast_to(rho_t, (len(self.gvfs),))
        return np.array([g.update(phi, phi_next, c, r) for g, c, r in zip(self.gvfs, cumulant_tp1, rho)])

    @property
    def secondary_weights(self):
        return np.stack([g.w for g in self.gvfs])
