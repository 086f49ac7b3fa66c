"""A bank of advisers over scene hypotheses (``adviser=bank``, ``adviser=safe``).

The simulator is good enough for each scene, but no single adviser covers the scenes: on the real Roomba logs the
wall distance must be right to ~2 cm, and it differs between logs, while the robot's own parameters are shared.  So
the bank trains one adviser per scene hypothesis -- the product of ``scenes`` (dotted settings of the sim config,
``*`` for every item of a list: ``arena.walls.*.distance``) and ``arenas`` (``conf/sim/arena`` files) -- in the same
(calibrated) robot, and the real stream decides online which hypothesis predicts it (``gvf.mixture.Hedge``).  The
settings may be the robot's too (``domain.*``: ``domain.wheels.speed_gain_*`` for both wheels): a bank over robot
hypotheses, as ``experiment=reflex_control`` has, where the gap is the robot, not the scene.

Beyond that grid, ``also`` lists hypotheses one by one, each a dict of an ``arena`` and/or a ``behaviour``
(``conf/sim/behaviour`` files) and dotted settings: other behaviours and arenas than the real protocol's (a robot
wandering into walls and obstacles and backing off, a robot spinning with nothing in range), so that the real stream
can say "none of the wall scenes" and the bank has a member for it.

A hypothesis owns the settings it names: a ``transfer.session_variation`` entry for one of them is dropped from that
adviser's sessions (the bank varies it itself; the others still vary, e.g. the start heading).  A hypothesis in
another arena than the experiment's also owns that arena's walls and objects: the variation of the experiment's
arena (e.g. its wall's distance) is not a variation of another room's.
"""
from __future__ import annotations

import copy
import fnmatch
import itertools
import logging
from dataclasses import dataclass, field
from typing import Dict, List, Mapping, Optional, Sequence

log = logging.getLogger(__name__)

__all__ = ["Combine", "GrowPlan", "BankPlan", "hypotheses", "named_groups", "apply_hypothesis", "hypothesis_label"]

NAMED = ("arena", "behaviour")  # hypothesis keys that name a conf/sim/<group>/<name>.yaml file


@dataclass
class Combine:
    """Settings of one online combination (``gvf.topology.MixtureDef``)."""

    eta: float | str = 1.0  # > 0, or "adaptive" (AdaHedge)
    pool: str = "all"
    half_life: Optional[float] = None
    horizon: Optional[str] = None  # "timescale" (None) | "return" | steps
    control_variate: Optional[str] = None  # off-policy targets: None | "member" | "combination" (gvf.mixture)


@dataclass
class GrowPlan:
    """A bank that grows while the log plays (``adviser.bank.grow``, :mod:`transfer.sim2real.growth`): when the bank
    explains less than ``explained`` of its targets' energy (against predicting 0) over the last ``window_s`` (not before ``min_s``), the
    scene is fitted among ``candidates`` to the stream so far (at least ``fit_min_s`` of it) with the robot fixed, an
    adviser is trained in it (``session_s`` simulated seconds) and joins the bank when it would be ready: after the
    fit's and the training's wall time (``latency_s``: None) or a given latency; at most ``max_new`` of them."""

    enabled: bool = False
    window_s: float = 4.0
    min_s: float = 6.0
    explained: float = 0.0
    fit_min_s: float = 10.0
    candidates: List[dict] = field(default_factory=list)
    session_s: float = 60.0
    max_new: int = 1
    latency_s: Optional[float] = None


@dataclass
class BankPlan:
    """The hypotheses (one dict of settings each), how the bank combines its advisers, and -- for ``safe`` -- how the
    arm combines the bank's real GVFs with learning from scratch (prior weight ``scratch_prior`` on scratch)."""

    hypotheses: List[dict] = field(default_factory=list)
    named: Dict[str, dict] = field(default_factory=dict)  # "arena/box_room" -> the sim node a hypothesis names
    combine: Combine = field(default_factory=lambda: Combine(eta=10.0, pool="all"))
    safe: Combine = field(default_factory=lambda: Combine(eta="adaptive", pool="gvf", horizon="return"))
    scratch_prior: float = 0.99
    grow: GrowPlan = field(default_factory=GrowPlan)


def named_groups(hyps: Sequence[dict]) -> list[tuple[str, str]]:
    """The (group, name) pairs of :data:`NAMED` that the hypotheses name, in first-seen order, each once."""
    return list(dict.fromkeys((g, str(h[g])) for h in hyps for g in NAMED if g in h))


def hypotheses(scenes: Dict[str, Sequence[float]], arenas: Sequence[str] = (), also: Sequence[dict] = ()) -> list[dict]:
    """The product of the scene settings' values and the arenas, in a fixed order, then the hypotheses of ``also``:
    ``[{"arena": name?, "behaviour": name?, path: v}]``."""
    for path, values in scenes.items():
        if not list(values):
            raise ValueError(f"adviser.bank.scenes.{path}: no values")
    keys = list(scenes)
    grid = [dict(zip(keys, map(float, vals))) for vals in itertools.product(*(list(scenes[k]) for k in keys))]
    out = [{"arena": str(a), **g} for a in arenas for g in (grid or [{}])] if arenas else (grid or [{}])
    for i, h in enumerate(also):
        h = dict(h)
        if not h:
            raise ValueError(f"adviser.bank.also.{i}: an empty hypothesis (name an arena, a behaviour or a setting)")
        bad = [k for k, v in h.items() if k not in NAMED and not isinstance(v, (int, float))]
        if bad:
            raise ValueError(f"adviser.bank.also.{i}.{bad[0]}: expected a number (a dotted sim setting) or one of "
                             f"{list(NAMED)} naming a conf/sim file, got {h[bad[0]]!r}")
        out.append({k: (str(v) if k in NAMED else float(v)) for k, v in h.items()})
    return out



def hypothesis_label(h: dict) -> str:
    """``corner walls.*.distance=0.21``: a hypothesis as text (tags, plots)."""
    parts = [str(h[k]) for k in NAMED if k in h]
    parts += [f"{k.removeprefix('arena.')}={v:g}" for k, v in h.items() if k not in NAMED]
    return " ".join(parts) or "as configured"


def _targets(node: dict, path: str) -> list[tuple]:
    """(container, key) pairs a dotted path with ``*`` wildcards names in ``node`` (``*`` for every item of a list; a
    part with ``*``, ``?`` or ``[`` a pattern over a mapping's keys: ``domain.wheels.speed_gain_*``, both wheels); a
    path that names nothing is an error (a typo must not add a setting the simulator ignores)."""
    found = [(None, node)]
    parts = path.split(".")
    for i, part in enumerate(parts):
        nxt = []
        for _, obj in found:
            if part == "*" and isinstance(obj, list):
                nxt += [(obj, k) for k in range(len(obj))]
            elif isinstance(obj, dict) and any(ch in part for ch in "*?["):  # a pattern over a mapping's keys
                nxt += [(obj, k) for k in obj if fnmatch.fnmatchcase(str(k), part)]
            elif isinstance(obj, list) and part.isdigit() and int(part) < len(obj):
                nxt.append((obj, int(part)))
            elif isinstance(obj, dict) and part in obj:
                nxt.append((obj, part))
        if not nxt:
            raise ValueError(f"adviser.bank.scenes: '{path}' is not a setting of the sim config")
        found = [(c, k) if i == len(parts) - 1 else (c, c[k]) for c, k in nxt]
    return found


def apply_hypothesis(node: dict, hyp: dict, variation: Sequence, named: Mapping[str, dict]) -> tuple[dict, list]:
    """The sim config of one hypothesis (a deep copy), and the session variation without the settings it owns.
    ``named``: the sim config nodes the hypotheses name (``"arena/box_room"`` -> the arena node), as
    :func:`named_groups` lists them and the config layer loads them."""

    node = copy.deepcopy(node)
    owned = set()
    for group in NAMED:
        if group not in hyp:
            continue
        key = f"{group}/{hyp[group]}"
        if key not in named:
            raise ValueError(f"adviser.bank: no {group} '{hyp[group]}' among the named configs given "
                             f"({sorted(named) or 'none'}; transfer.config.resolve.bank_named_nodes loads them)")
        was = (node.get(group) or {}).get("name")
        node[group] = copy.deepcopy(named[key])
        if group == "arena" and node["arena"].get("name") != was:  # another room: the experiment's arena's
            owned |= {"arena.walls.*.*", "arena.objects.*.*"}        # variation is not a variation of this one
    scene = (node.get("domain") or {}).get("scene") or {}
    for path in hyp:
        if path in NAMED or not path.startswith("arena."):
            continue
        rest = path.split(".")[1:]
        clash = [k for k in scene if len(k.split(".")) == len(rest)
                 and all(a == b or a == "*" for a, b in zip(rest, k.split(".")))]
        if clash:
            raise ValueError(f"adviser.bank.scenes: '{path}' is a setting the domain "
                             f"'{node['domain'].get('name', '?')}' fixes by its scene ({clash[0]} = "
                             f"{scene[clash[0]]}): the bank would vary a setting the scene overrides when the arena is "
                             f"laid out; use a robot-only domain (no scene) for the bank")
    for path, value in hyp.items():
        if path in NAMED:
            continue
        for container, key in _targets(node, path):
            container[key] = float(value)
        owned.add(path)

    def is_owned(vpath: str) -> bool:
        vp = vpath.split(".")
        return any(len(vp) == len(o.split(".")) and all(a == b or b == "*" for a, b in zip(vp, o.split(".")))
                   for o in owned)

    kept = [v for v in variation if not is_owned(v["path"] if isinstance(v, dict) else v.path)]
    return node, kept
