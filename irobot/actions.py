"""The robot's discrete actions and their wheel commands: one table for the simulator, the reflexes and the logs.

A code per action, logged in the ``action`` column of a robot log (:mod:`irobot.logs.schema`), each a (left, right)
wheel command given by the acting behaviour's speeds (:func:`wheel_commands`)::

    0 forward     (f, f)        1 backward   (b, b)   (b < 0)
    2 turn_left   (-w, w)       3 turn_right (w, -w)  (in place; left = counter-clockwise)
    4 stop        (0, 0)

The ``mu`` column beside it is the probability with which whoever acted at that step drew the action
(:func:`check_mu`); the target policies that weigh a log by it are :mod:`gvf.policies`.
"""
from __future__ import annotations

import numpy as np

__all__ = ["ACTIONS", "FORWARD", "BACKWARD", "TURN_LEFT", "TURN_RIGHT", "STOP", "ActionError", "action_code",
           "wheel_commands", "check_actions", "check_mu"]

#: action names, indexed by code (the ``action`` column of a log holds the code)
ACTIONS: tuple[str, ...] = ("forward", "backward", "turn_left", "turn_right", "stop")
FORWARD, BACKWARD, TURN_LEFT, TURN_RIGHT, STOP = range(len(ACTIONS))

class ActionError(ValueError):
    """An action code, an action name or a probability ``mu`` is wrong; the message names the column and the row."""


def action_code(name: str) -> int:
    """The code of an action name (``"forward"`` -> 0)."""
    try:
        return ACTIONS.index(name)
    except ValueError:
        raise ActionError(f"unknown action {name!r} (known: {', '.join(ACTIONS)})") from None


def wheel_commands(forward_mm_s: float, backward_mm_s: float, turn_mm_s: float) -> np.ndarray:
    """(len(ACTIONS), 2) table: row ``a`` is the (left, right) wheel velocity of action ``a``, mm/s.

    ``forward_mm_s`` > 0 drives both wheels forward, ``backward_mm_s`` < 0 both backward, ``turn_mm_s`` > 0 turns in
    place (turn_left: left wheel -w, right +w, counter-clockwise)."""
    if not forward_mm_s > 0:
        raise ValueError(f"forward_mm_s: expected > 0, got {forward_mm_s}")
    if not backward_mm_s < 0:
        raise ValueError(f"backward_mm_s: expected < 0 (the wheels turn backward), got {backward_mm_s}")
    if not turn_mm_s > 0:
        raise ValueError(f"turn_mm_s: expected > 0, got {turn_mm_s}")
    f, b, w = float(forward_mm_s), float(backward_mm_s), float(turn_mm_s)
    table = np.zeros((len(ACTIONS), 2))
    table[FORWARD] = (f, f)
    table[BACKWARD] = (b, b)
    table[TURN_LEFT] = (-w, w)
    table[TURN_RIGHT] = (w, -w)
    table[STOP] = (0.0, 0.0)
    return table


def check_actions(action, where: str = "action") -> np.ndarray:
    """``action`` as an int64 array of valid codes; a :class:`ActionError` naming ``where`` and the row otherwise."""
    a = np.asarray(action)
    if a.dtype == bool or not (np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)):
        raise ActionError(f"{where}: expected integer action codes 0..{len(ACTIONS) - 1}, got dtype {a.dtype}")
    bad = (a < 0) | (a >= len(ACTIONS))
    if a.dtype.kind == "f":
        bad |= ~np.isfinite(a) | (a != np.round(a))
    if np.any(bad):
        i = int(np.flatnonzero(np.atleast_1d(bad))[0])
        raise ActionError(f"{where}: row {i}: {np.atleast_1d(a)[i].item()!r} is not an action code "
                          f"(0..{len(ACTIONS) - 1}: {', '.join(ACTIONS)}); {int(np.sum(bad))} bad row(s)")
    return a.astype(np.int64)


def check_mu(mu, where: str = "mu") -> np.ndarray:
    """``mu`` as a float64 array of probabilities in (0, 1] (the probability of an action that was taken)."""
    m = np.asarray(mu, dtype=np.float64)
    bad = ~np.isfinite(m) | (m <= 0.0) | (m > 1.0)
    if np.any(bad):
        i = int(np.flatnonzero(np.atleast_1d(bad))[0])
        raise ActionError(f"{where}: row {i}: expected the probability of the action taken, in (0, 1], got "
                          f"{np.atleast_1d(m)[i].item()!r}; {int(np.sum(bad))} bad row(s)")
    return m
