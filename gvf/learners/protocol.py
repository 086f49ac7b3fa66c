"""What every learner of :mod:`gvf.learners` is: :class:`Learner`, the one interface that the TD(lambda) Horde
(:class:`~gvf.learners.horde.Horde`), GTD(lambda) (:class:`~gvf.learners.gtd.GTDHorde`) and Autostep
(:class:`~gvf.learners.autostep.AutostepHorde`) implement, and that the topology, the advisers and the experiments use.

A learner holds ``n_gvf`` linear GVFs over one binary feature vector of length ``n_features``, given as the array of
its active indices.  At each transition phi_t -> phi_{t+1} with cumulants c_{t+1}, :meth:`Learner.update` makes one
learning step and returns the TD errors delta_{t+1}; :meth:`Learner.predict` gives theta^T phi.  An off-policy
learner's ``update`` also takes the importance sampling ratios ``rho_t`` (an optional argument, so it stays a
:class:`Learner`).
"""
from __future__ import annotations

from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["Learner"]


@runtime_checkable
class Learner(Protocol):
    """The learners' interface (structural: a class implements it by having these members)."""

    n_features: int  #: length of the binary feature vector
    n_gvf: int  #: number of GVFs
    names: list  #: the GVFs' names, for messages
    gamma: np.ndarray  #: (n_gvf,) continuation probabilities
    t: int  #: transitions learned so far

    def predict(self, active) -> np.ndarray:
        """theta^T phi for the feature vector with these active indices: (n_gvf,)."""

    def update(self, active_t, active_tp1, cumulant_tp1) -> np.ndarray:
        """One learning step on phi_t -> phi_{t+1} with cumulants c_{t+1}; returns delta_{t+1}, (n_gvf,)."""

    def reset_traces(self) -> None:
        """Forget the eligibility traces (the start of a new, unrelated stream)."""

    @property
    def weights(self) -> np.ndarray:
        """The (n_gvf, n_features) primary weights theta."""

    def hyperparameters(self) -> dict:
        """What ``save`` writes beside the weights, from which :func:`gvf.learners.load_learner` rebuilds it."""

    def save(self, path) -> tuple[Path, Path]:
        """Write the weights (``.npz``) and the hyperparameters (``.json``); returns both paths."""
