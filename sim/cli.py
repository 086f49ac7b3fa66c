"""Command-line sugar shared by the simulator's Hydra apps.

The simulator's config groups live under ``conf/sim/`` (``sim/robot``, ``sim/arena``, ``sim/behaviour``,
``sim/domain``, ``sim/physics``), so that experiments can compose them next to their own groups.  On the command
line of ``sim.record`` and ``sim.snapshot`` the short forms ``robot=create2``, ``arena=corner``, ... are accepted
and rewritten to ``sim/robot=create2``, ... before Hydra parses the overrides (``+``, ``++`` and ``~`` prefixes and
sweeps like ``robot=create1,create2`` work as usual).
"""
from __future__ import annotations

import re
import sys

__all__ = ["GROUPS", "expand_group_aliases", "rewrite_argv"]

GROUPS = ("robot", "arena", "behaviour", "domain", "physics")
_ALIAS = re.compile(r"^(~|\+\+|\+)?(" + "|".join(GROUPS) + r")(=.*)?$")


def expand_group_aliases(args: list[str]) -> list[str]:
    """``["robot=create2", "seed=1"]`` -> ``["sim/robot=create2", "seed=1"]``."""
    out = []
    for a in args:
        m = _ALIAS.match(a)
        out.append(f"{m.group(1) or ''}sim/{m.group(2)}{m.group(3) or ''}" if m else a)
    return out


def rewrite_argv() -> None:
    """Apply :func:`expand_group_aliases` to ``sys.argv`` in place (call before the ``@hydra.main`` function)."""
    sys.argv[1:] = expand_group_aliases(sys.argv[1:])
