"""TD(lambda) learners for general value functions (Sherstan & Pilarski, Sec. III), off-policy GTD(lambda) and
Autostep: one interface, :class:`Learner` (:mod:`gvf.learners.protocol`), built by :func:`make_learner`."""
import json
from pathlib import Path

import numpy as np

from gvf.learners.autostep import DEFAULT_META_RATE, DEFAULT_TAU, AutostepHorde
from gvf.learners.gtd import DEFAULT_BETA, GTDHorde
from gvf.learners.horde import FORMS, TRACES, DivergenceError, Horde
from gvf.learners.protocol import Learner
from gvf.learners.timescale import gamma_from_steps, steps_from_gamma

__all__ = ["Learner", "Horde", "AutostepHorde", "GTDHorde", "DivergenceError", "TRACES", "FORMS", "STEP_SIZES", "ALGORITHMS",
           "make_learner", "load_learner", "gamma_from_steps", "steps_from_gamma"]

STEP_SIZES = ("fixed", "autostep")
ALGORITHMS = ("td", "gtd")


def make_learner(n_features, gamma, *, lam, alpha, trace, form, dtype=np.float64, names=None, step_size="fixed",
                 meta_rate=DEFAULT_META_RATE, tau=DEFAULT_TAU, algorithm="td", beta=DEFAULT_BETA,
                 policies=None) -> Learner:
    """The learner of ``algorithm``:

    * ``"td"`` (on-policy TD(lambda)): a Horde (``step_size="fixed"``) or an AutostepHorde (``step_size="autostep"``:
      per-weight adaptive step sizes starting from ``alpha``, with ``meta_rate`` and ``tau``; accumulating traces only);
    * ``"gtd"`` (off-policy GTD(lambda) with importance sampling, ``update(..., rho_t)``): a GTDHorde with secondary
      step size ``beta`` and optional target-policy names ``policies`` (accumulating traces, fixed step sizes only).

    Each is a :class:`Learner`."""
    if algorithm not in ALGORITHMS:
        raise ValueError(f"learner.algorithm must be one of {ALGORITHMS}, got '{algorithm}'")
    if step_size not in STEP_SIZES:
        raise ValueError(f"learner.step_size must be one of {STEP_SIZES}, got '{step_size}'")
    if algorithm == "gtd":
        if trace != "accumulating":
            raise ValueError(f"learner.algorithm=gtd needs learner.trace=accumulating, got '{trace}'")
        if step_size != "fixed":
            raise ValueError(f"learner.algorithm=gtd needs learner.step_size=fixed, got '{step_size}'")
        return GTDHorde(n_features, gamma, lam, alpha, beta, trace=trace, form=form, dtype=dtype, names=names,
                        policies=policies)
    if step_size == "fixed":
        return Horde(n_features, gamma, lam, alpha, trace=trace, form=form, dtype=dtype, names=names)
    if trace != "accumulating":
        raise ValueError(f"learner.step_size=autostep needs learner.trace=accumulating, got '{trace}'")
    return AutostepHorde(n_features, gamma, lam, alpha, trace=trace, form=form, dtype=dtype, names=names,
                         meta_rate=meta_rate, tau=tau)


def load_learner(path) -> Learner:
    """Load what ``Horde.save``, ``AutostepHorde.save`` or ``GTDHorde.save`` wrote, choosing the class from the saved
    hyperparameters (``algorithm``, then ``step_size``)."""

    base = Path(path)
    base = base.with_suffix("") if base.suffix in (".npz", ".json") else base
    js = base.with_name(base.name + ".json")
    try:
        hp = json.loads(js.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError(f"load_learner: cannot read hyperparameters from {js}: {e}") from e
    if not isinstance(hp, dict):
        raise ValueError(f"load_learner: {js} holds {type(hp).__name__}, expected a mapping of hyperparameters")
    algorithm, kind = hp.get("algorithm", "td"), hp.get("step_size", "fixed")
    if algorithm not in ALGORITHMS:
        raise ValueError(f"load_learner: {js} has algorithm '{algorithm}', expected one of {ALGORITHMS}")
    if algorithm == "gtd":
        return GTDHorde.load(base)
    if kind not in STEP_SIZES:
        raise ValueError(f"load_learner: {js} has step_size '{kind}', expected one of {STEP_SIZES}")
    return (AutostepHorde if kind == "autostep" else Horde).load(base)
