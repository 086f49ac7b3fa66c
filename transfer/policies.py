"""The robot's discrete actions, and named target policies over them (``conf/policy/*.yaml``).

Actions (one place for ``sim/`` and ``transfer/``): a code per action, logged in the ``action`` column of a robot
log (:mod:`transfer.logs.schema`), each a (left, right) wheel command given by the acting behaviour's speeds
(:func:`wheel_commands`)::

    0 forward     (f, f)        1 backward   (b, b)   (b < 0)
    2 turn_left   (-w, w)       3 turn_right (w, -w)  (in place; left = counter-clockwise)
    4 stop        (0, 0)

A target policy pi answers "what if the robot acted like this?".  An off-policy learner weighs step t of a log by
the importance sampling ratio

    rho_t = pi(A_t | S_t) / mu(A_t | S_t),

with A_t the logged ``action`` and mu(A_t | S_t) the logged ``mu``: the probability with which whoever acted at that
step (the behaviour, or a reflex that took over) drew it.  Kinds:

* ``fixed``: pi(a | s) = probs[a] whatever s (``forward``: pi(forward) = 1, "if I keep driving forward");
* ``behaviour``: pi = mu, the behaviour itself (on-policy), so rho_t = 1 at every step.

A policy that reads observations would be a third kind whose :meth:`Policy.pi` reads the log's columns (``obs``);
the ``obs`` argument is there for it.  Pi must cover only actions mu can take: where pi(a | s) > 0 but mu never
takes a (``stop`` under ``wander``), no ratio can correct for it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

__all__ = ["ACTIONS", "FORWARD", "BACKWARD", "TURN_LEFT", "TURN_RIGHT", "STOP", "action_code", "wheel_commands",
           "check_actions", "check_mu", "Policy", "KINDS", "POLICY_DIR", "PolicyError", "load_policy",
           "policy_from_mapping", "known_policies", "rho", "rho_of_log"]

#: action names, indexed by code (the ``action`` column of a log holds the code)
ACTIONS: tuple[str, ...] = ("forward", "backward", "turn_left", "turn_right", "stop")
FORWARD, BACKWARD, TURN_LEFT, TURN_RIGHT, STOP = range(len(ACTIONS))

KINDS: tuple[str, ...] = ("fixed", "behaviour")
POLICY_DIR = Path(__file__).resolve().parent.parent / "conf" / "policy"
_KEYS = ("name", "kind", "probs", "description")


class PolicyError(ValueError):
    """A policy file or value is wrong; the message names the file and the key."""


def action_code(name: str) -> int:
    """The code of an action name (``"forward"`` -> 0)."""
    try:
        return ACTIONS.index(name)
    except ValueError:
        raise PolicyError(f"unknown action {name!r} (known: {', '.join(ACTIONS)})") from None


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
    """``action`` as an int64 array of valid codes; a :class:`PolicyError` naming ``where`` and the row otherwise."""
    a = np.asarray(action)
    if a.dtype == bool or not (np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)):
        raise PolicyError(f"{where}: expected integer action codes 0..{len(ACTIONS) - 1}, got dtype {a.dtype}")
    bad = (a < 0) | (a >= len(ACTIONS))
    if a.dtype.kind == "f":
        bad |= ~np.isfinite(a) | (a != np.round(a))
    if np.any(bad):
        i = int(np.flatnonzero(np.atleast_1d(bad))[0])
        raise PolicyError(f"{where}: row {i}: {np.atleast_1d(a)[i].item()!r} is not an action code "
                          f"(0..{len(ACTIONS) - 1}: {', '.join(ACTIONS)}); {int(np.sum(bad))} bad row(s)")
    return a.astype(np.int64)


def check_mu(mu, where: str = "mu") -> np.ndarray:
    """``mu`` as a float64 array of probabilities in (0, 1] (the probability of an action that was taken)."""
    m = np.asarray(mu, dtype=np.float64)
    bad = ~np.isfinite(m) | (m <= 0.0) | (m > 1.0)
    if np.any(bad):
        i = int(np.flatnonzero(np.atleast_1d(bad))[0])
        raise PolicyError(f"{where}: row {i}: expected the probability of the action taken, in (0, 1], got "
                          f"{np.atleast_1d(m)[i].item()!r}; {int(np.sum(bad))} bad row(s)")
    return m


@dataclass(frozen=True)
class Policy:
    """A named target policy over :data:`ACTIONS`.  ``probs[a]`` = pi(a) for a ``fixed`` policy (None for
    ``behaviour``)."""

    name: str
    kind: str
    probs: tuple[float, ...] | None = None
    description: str = ""

    def pi(self, action, obs: Mapping[str, Any] | None = None) -> np.ndarray:
        """pi(A_t | S_t) for each logged action code.  ``obs`` (the log's columns) is unused by the kinds so far.
        A ``behaviour`` policy has no probabilities of its own (pi = mu): ask :func:`rho` instead."""
        a = check_actions(action)
        if self.kind == "behaviour":
            raise PolicyError(f"policy {self.name!r}: kind 'behaviour' is the behaviour itself (pi = mu); "
                              f"its pi is the logged mu")
        return np.asarray(self.probs, dtype=np.float64)[a]


def rho(policy: Policy, action, mu, obs: Mapping[str, Any] | None = None) -> np.ndarray:
    """Importance sampling ratios rho_t = pi(A_t | S_t) / mu(A_t | S_t), one per row of the ``action`` and ``mu``
    columns (for ``behaviour``: 1)."""
    a = check_actions(action)
    m = check_mu(mu)
    if a.shape != m.shape:
        raise PolicyError(f"action and mu: expected columns of one length, got shapes {a.shape} and {m.shape}")
    if policy.kind == "behaviour":
        return np.ones(m.shape)
    return policy.pi(a, obs) / m


def rho_of_log(policy: Policy, table, source: str = "log") -> np.ndarray:
    """:func:`rho` over a log table's ``action`` and ``mu`` columns; an error names a missing column."""
    missing = [c for c in ("action", "mu") if c not in table.columns]
    if missing:
        raise PolicyError(f"{source}: no column(s) {missing}: the log was not recorded by a behaviour that logs its "
                          f"actions (e.g. behaviour=wander)")
    return rho(policy, table["action"].to_numpy(), table["mu"].to_numpy(), obs=table)


# ------------------------------------------------------------------------------------------------------ loading
def policy_from_mapping(node: Mapping[str, Any], source: str = "policy") -> Policy:
    """A validated :class:`Policy` from a mapping (a ``conf/policy/*.yaml`` file, or a composed ``policy`` node).

    Errors name ``source`` and the key: an unknown key, a kind not in :data:`KINDS`, an unknown action, a
    probability that is negative or not a number, probabilities that do not sum to 1."""
    try:
        from omegaconf import DictConfig, OmegaConf
        if isinstance(node, DictConfig):
            node = OmegaConf.to_container(node, resolve=True)
    except ImportError:  # pragma: no cover - omegaconf is a dependency
        pass
    if not isinstance(node, Mapping):
        raise PolicyError(f"{source}: expected a mapping with keys {list(_KEYS)}, got {type(node).__name__}")
    unknown = [k for k in node if k not in _KEYS]
    if unknown:
        raise PolicyError(f"{source}: unknown key(s) {unknown} (known: {list(_KEYS)})")
    name = node.get("name")
    if not isinstance(name, str) or not name:
        raise PolicyError(f"{source}: name: expected a non-empty string, got {name!r}")
    kind = node.get("kind")
    if kind not in KINDS:
        raise PolicyError(f"{source}: kind: expected one of {list(KINDS)}, got {kind!r}")
    description = node.get("description") or ""
    if not isinstance(description, str):
        raise PolicyError(f"{source}: description: expected a string, got {description!r}")
    probs = node.get("probs")
    if kind == "behaviour":
        if probs is not None:
            raise PolicyError(f"{source}: probs: a 'behaviour' policy is the behaviour itself (pi = mu); "
                              f"it takes no probabilities")
        return Policy(name, kind, None, description)
    if not isinstance(probs, Mapping) or not probs:
        raise PolicyError(f"{source}: probs: expected a mapping action -> probability over {list(ACTIONS)}, "
                          f"got {probs!r}")
    values = [0.0] * len(ACTIONS)
    for key, value in probs.items():
        if key not in ACTIONS:
            raise PolicyError(f"{source}: probs.{key}: unknown action {key!r} (known: {', '.join(ACTIONS)})")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
            raise PolicyError(f"{source}: probs.{key}: expected a probability >= 0, got {value!r}")
        values[ACTIONS.index(key)] = float(value)
    total = math.fsum(values)
    if abs(total - 1.0) > 1e-9:
        raise PolicyError(f"{source}: probs: the probabilities sum to {total!r}, expected 1 "
                          f"(given: {dict(probs)})")
    return Policy(name, kind, tuple(values), description)


def known_policies(policy_dir: Path = POLICY_DIR) -> list[str]:
    """Names of the policies in ``conf/policy/``."""
    return sorted(p.stem for p in Path(policy_dir).glob("*.yaml"))


def load_policy(name_or_path: str | Path, policy_dir: Path = POLICY_DIR) -> Policy:
    """The policy ``conf/policy/<name>.yaml`` (or a YAML file given by path)."""
    import yaml

    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        path = Path(policy_dir) / f"{name_or_path}.yaml"
        if not path.is_file():
            raise PolicyError(f"policy: unknown policy {str(name_or_path)!r} (known: {known_policies(policy_dir)} "
                              f"in {policy_dir})")
    try:
        node = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise PolicyError(f"{path}: cannot read the policy file ({exc})") from exc
    except yaml.YAMLError as exc:
        raise PolicyError(f"{path}: not valid YAML ({exc})") from exc
    return policy_from_mapping(node, source=str(path))
