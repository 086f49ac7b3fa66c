"""Named target policies over the robot's actions (:mod:`irobot.actions`; ``conf/policy/*.yaml``), and rho.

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
import yaml
from omegaconf import DictConfig, OmegaConf

from irobot.actions import ACTIONS, ActionError, check_actions, check_mu
from irobot.paths import conf_dir

__all__ = ["Policy", "KINDS", "POLICY_DIR", "PolicyError", "load_policy", "policy_from_mapping", "known_policies",
           "rho", "rho_of_log"]

KINDS: tuple[str, ...] = ("fixed", "behaviour")
POLICY_DIR = conf_dir() / "policy"
_KEYS = ("name", "kind", "probs", "description")


class PolicyError(ActionError):
    """A policy file or value is wrong; the message names the file and the key.  A bad action code or ``mu`` given
    to a policy is one too (an :class:`irobot.actions.ActionError` from the check, raised again as this)."""


def _checked(check, values, where: str) -> np.ndarray:
    try:
        return check(values, where)
    except PolicyError:
        raise
    except ActionError as e:
        raise PolicyError(str(e)) from None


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
        a = _checked(check_actions, action, "action")
        if self.kind == "behaviour":
            raise PolicyError(f"policy {self.name!r}: kind 'behaviour' is the behaviour itself (pi = mu); "
                              f"its pi is the logged mu")
        return np.asarray(self.probs, dtype=np.float64)[a]


def rho(policy: Policy, action, mu, obs: Mapping[str, Any] | None = None) -> np.ndarray:
    """Importance sampling ratios rho_t = pi(A_t | S_t) / mu(A_t | S_t), one per row of the ``action`` and ``mu``
    columns (for ``behaviour``: 1)."""
    a = _checked(check_actions, action, "action")
    m = _checked(check_mu, mu, "mu")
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
    if isinstance(node, DictConfig):
        node = OmegaConf.to_container(node, resolve=True)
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
