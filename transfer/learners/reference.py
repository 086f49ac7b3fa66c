"""Plain, dense, one-GVF-at-a-time TD(lambda): the equations written literally.

A reference for the vectorized ``Horde`` (tests compare the two on random streams) and the naive baseline of
``benchmarks/horde.py``.  Deliberately simple and slow: dense phi, dense traces, one GVF per Python object.
"""
from __future__ import annotations

import numpy as np

__all__ = ["PlainGVF", "PlainHorde"]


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
