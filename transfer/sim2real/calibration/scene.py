"""The scene of each real log, profiled out for one robot candidate: a grid, then refinement, simulations shared.

The robot's parameters (``domain.*``: sensor gains, offsets, bearings, wheel gains, noise) are one simulator for all
the calibration logs; the scene (``arena.*``: the wall's distance, a bearing) differs from log to log and is a
nuisance parameter of its log.  For a robot candidate ``theta`` the score of log ``k`` is its profile

    D_k(theta) = min_s D_k(theta, s),

the best the candidate can do on log ``k`` over the scene box (the ranges of the ``arena.*`` parameters, mapped to
the unit box as :class:`transfer.sim2real.calibration.params.Param` does).  The minimum is searched, not solved:

1. **grid**: ``grid`` points per scene parameter, evenly spaced over its range (a tensor product for several), each
   simulated once and scored against *every* log (scoring a simulation against another log costs nothing next to the
   simulation itself);
2. **refinement**, ``refine`` levels: with the grid step ``h`` (unit box), level ``l = 1, 2, ...`` simulates the
   neighbours ``b +- h / 2^l`` along each scene axis of every log's best point ``b`` so far; logs whose best point is
   the same share these simulations, and a point already simulated is never simulated again.

Each log then takes its best simulated point.  The resolution is ``h / 2^refine`` (with the default 5 points and 2
levels over the 0.20 m of ``conf/calibrate/lightbump.yaml``: 1.25 cm, so the chosen wall is within 0.63 cm of the
best on the final lattice).
Simulations per candidate: ``grid^d + 2 d refine m`` at most, ``m`` the number of distinct best points (1 when every
log agrees).  With no scene parameter a candidate is one simulation at the node's own scene.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from sim.config import ConfigError
from transfer.sim2real.calibration.params import Param

__all__ = ["SceneSearch", "Profile", "profile", "scene_of"]

_BAD = 100.0  # the score of a simulation the simulator refuses (finite, so the search can rank it)


@dataclass(frozen=True)
class SceneSearch:
    """``calibrate.scene_search``: grid points per scene parameter and refinement levels (see the module docstring)."""

    grid: int = 5
    refine: int = 2

    @classmethod
    def from_node(cls, node: dict | None) -> "SceneSearch":
        node = dict(node or {})
        unknown = sorted(set(node) - {"grid", "refine"})
        if unknown:
            raise ValueError(f"calibrate.scene_search: unknown key(s) {unknown} (known: grid, refine)")
        out = cls(**{k: int(v) for k, v in node.items()})
        if out.grid < 2:
            raise ValueError(f"calibrate.scene_search.grid: need at least 2 points per scene parameter, got {out.grid}")
        if out.refine < 0:
            raise ValueError(f"calibrate.scene_search.refine: must be >= 0, got {out.refine}")
        return out


@dataclass
class Profile:
    """The scene profile of one robot candidate: every simulated scene point (unit box) with its scores against every
    log, and each log's best point."""

    points: list  # [tuple of unit coordinates], in the order simulated
    scores: list  # per point: one objective dict per log ({"total": ..., terms})
    best: list  # per log: index into points
    errors: list = field(default_factory=list)  # messages of the points the simulator refused

    def totals(self) -> np.ndarray:
        """(n_points, n_logs) totals."""
        return np.asarray([[d["total"] for d in s] for s in self.scores], dtype=np.float64)

    def per_log(self) -> list[dict]:
        """Each log's objective dict at its best point."""
        return [self.scores[i][k] for k, i in enumerate(self.best)]


def _key(u: Sequence[float]) -> tuple:
    return tuple(round(float(x), 9) for x in u)


def profile(scene_params: Sequence[Param], sim_score: Callable[[list[float]], list[dict]], n_logs: int,
            search: SceneSearch) -> Profile:
    """Profile the scene of each of ``n_logs`` logs out: ``sim_score(values)`` simulates the candidate at the scene
    ``values`` (one per scene parameter, in their units) and returns one objective dict per log; ``ConfigError`` from
    it scores the point :data:`_BAD` for every log.  Deterministic: the points and their order depend only on the
    scores."""

    d = len(scene_params)
    prof = Profile(points=[], scores=[], best=[])
    seen: dict = {}

    def run(u) -> None:
        k = _key(u)
        if k in seen:
            return
        values = [p.from_unit(x) for p, x in zip(scene_params, k)]
        try:
            res = sim_score(values)
        except ConfigError as exc:
            prof.errors.append(str(exc))
            res = [{"total": _BAD, "error": str(exc)} for _ in range(n_logs)]
        seen[k] = len(prof.points)
        prof.points.append(k)
        prof.scores.append(res)

    def bests() -> list[int]:
        tot = prof.totals()
        return [int(np.argmin(tot[:, j])) for j in range(n_logs)]  # ties: the first simulated

    if d == 0:
        run(())
        prof.best = [0] * n_logs
        return prof
    axis = np.linspace(0.0, 1.0, search.grid)
    for u in itertools.product(*([axis] * d)):
        run(u)
    h = 1.0 / (search.grid - 1)
    for level in range(1, search.refine + 1):
        step = h / 2 ** level
        centres = sorted({prof.points[i] for i in bests()}, key=lambda k: seen[k])
        for b in centres:
            for i in range(d):
                for sgn in (-1.0, 1.0):
                    u = list(b)
                    u[i] = b[i] + sgn * step
                    if -1e-12 <= u[i] <= 1.0 + 1e-12:
                        u[i] = min(max(u[i], 0.0), 1.0)
                        run(u)
    prof.best = bests()
    return prof


def scene_of(scene_params: Sequence[Param], point: Sequence[float]) -> dict:
    """The scene values (``{path: value}``, in the parameters' units) of a unit-box point."""
    return {p.path: p.from_unit(x) for p, x in zip(scene_params, point)}
