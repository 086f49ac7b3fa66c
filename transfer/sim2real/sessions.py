"""The simulated sessions an adviser learns from: the arm's simulator, varied per seed, cached (``transfer.sim2real.simcache``)."""
from __future__ import annotations

import copy
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from transfer.infra.tracking import flatten
from transfer.sim2real.inputs import AdviserPlan, Variation
from transfer.sim2real.simcache import cache_path, sim_key, simulate_cached

__all__ = ["check_variation", "vary_session", "session_seed", "simulate_sessions"]


def _spec(v: Variation | dict) -> tuple[str, float, float]:
    return (str(v["path"]), float(v["low"]), float(v["high"])) if isinstance(v, dict) else \
        (str(v.path), float(v.low), float(v.high))


def check_variation(node: dict, variation: Sequence[Variation | dict]) -> None:
    """Refuse a variation setting that the sim node's domain fixes by its ``scene`` (``domain.scene``, which the arena
    applies when it is laid out, after the variation is drawn: it would silently win).  A domain's scene and the
    session variation compose only when they name different settings; naming one in both is an error, naming both."""
    domain = node.get("domain") or {}
    scene = domain.get("scene") or {}
    for v in variation or ():
        path = _spec(v)[0]
        if path.startswith("arena.") and path[len("arena."):] in scene:
            key = path[len("arena."):]
            raise ValueError(
                f"transfer.session_variation varies {path}, which the domain '{domain.get('name', '?')}' fixes by its "
                f"scene ({key} = {scene[key]}): remove one of them (drop {path} from transfer.session_variation, or "
                f"use a domain without `scene: {{{key}: ...}}`, e.g. a robot domain written by transfer.sim2real.calibration)")


def vary_session(node: dict, variation: Sequence[Variation | dict], seed: int) -> dict:
    """The sim config of one session with every variation setting (a dotted path into the sim node, e.g.
    ``arena.robot_start.yaw_deg`` or ``arena.walls.0.distance``) drawn uniformly from [low, high] by ``seed``: what the
    seed varies in the advisers' experience (start heading, wall distance ...).  A setting the domain's ``scene``
    fixes is refused (:func:`check_variation`)."""
    if not variation:
        return node
    check_variation(node, variation)
    node = copy.deepcopy(node)
    rng = np.random.default_rng([int(seed), 0x5E55])
    for v in variation:
        path, lo, hi = _spec(v)
        obj, parts = node, path.split(".")
        try:
            for part in parts[:-1]:
                obj = obj[int(part)] if isinstance(obj, list) else obj[part]
            leaf = int(parts[-1]) if isinstance(obj, list) else parts[-1]
            obj[leaf]  # noqa: B018  (it must exist: a typo must not add a setting the simulator ignores)
        except (KeyError, IndexError, ValueError, TypeError):
            raise ValueError(f"transfer.session_variation: '{path}' is not a setting of the sim config") from None
        obj[leaf] = float(rng.uniform(lo, hi))
    return node


def session_seed(seed: int, member: int, k: int) -> int:
    """The simulator seed of session ``k`` of adviser ``member`` in a job of seed ``seed``."""
    return int(seed) * 1000 + int(member) * 100 + int(k)


def simulate_sessions(node: dict, plan: AdviserPlan, member: int, tracker, run_name: str,
                      tags: Optional[dict] = None) -> list:
    """The simulated logs of adviser ``member`` in the sim config ``node``: ``plan.sessions`` sessions of
    ``plan.duration_s``, each varied by its seed; each simulated one a ``stage=simulate`` run (a session another job
    simulated is read from the cache without a run of its own, as a cached adviser is; one that another job finished
    while this one waited for it is tagged ``cached``).  Returns ``[(table, sim key)]``."""
    tables = []
    for k in range(int(plan.sessions)):
        seed = session_seed(plan.seed, member, k)
        session = vary_session(dict(node, seed=seed, duration_s=float(plan.duration_s), gui=False), plan.variation, seed)
        key = sim_key(dict(session))
        if cache_path(session, Path(plan.cache_dir)).exists():
            table, key, _ = simulate_cached(session, Path(plan.cache_dir), progress=plan.progress)
            tables.append((table, key))
            continue
        with tracker.run(f"{run_name}-{key}", {**(tags or {}), "stage": "simulate", "sim_key": key},
                         batch=True) as run:
            table, key, cached = simulate_cached(session, Path(plan.cache_dir), progress=plan.progress)
            run.set_tags({"cached": str(cached)})
            run.log_params(flatten({"sim": session}))
            run.log_metrics({"sim/packets": len(table), "sim/duration_s": float(table["t"].iloc[-1])})
        tables.append((table, key))
    return tables
