"""Which calibrated simulator an adviser learns in, and which real logs the calibration read.

``mode`` (``transfer.calibration.mode``): ``none`` (the simulator as configured), ``loo`` (calibrated on the pool's
logs but the scored one, which the calibration never opens) or ``all`` (on every log of the pool, the scored one
included: optimistic).  Calibrations are cached by the content of the logs they used (``transfer.sim2real.calibration.calibrated``),
so the calibration of a pool is shared by every arm, seed and step size.  The calibration fits the robot; each
calibration log's scene is a nuisance parameter of that log, recorded in the node's ``domain.scene_fit`` and not
applied, so the session variation (``transfer.session_variation``, e.g. the wall distance) still varies it.

``objective`` (``transfer.calibration.objective``): what the calibration minimises, ``statistics`` (signal
statistics) or ``prediction`` (the zero-shot NRMSE on the calibration logs of an adviser for the run's questions,
features and advisers' learner: ``prediction``, filled by ``transfer.config.adviser_plan``).

**Nested leave-one-out** (``nested=True``, with ``mode=loo``).  Choosing the step size for scored log A from runs
scored on B and C is leave-one-out only if those runs never saw A either; but under ``loo`` the simulator of a run on
B is calibrated on the pool without B, which holds A.  So a job scored on B also runs, for every other log A of the
pool, a *selection run* whose simulator is calibrated without A and B (tag ``selection_for=A``): the report chooses
A's hyperparameters from those runs only (:func:`calibration_variants`).  Every run records the logs its calibration
read (tag ``calibration_logs``), so a reader can check that nothing used to score A ever read A.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import List, Optional, Sequence

from transfer.sim2real.calibration import cache
from transfer.sim2real.calibration.engine import Engine
from transfer.sim2real.inputs import MODES, OBJECTIVES, CalibrationPlan

log = logging.getLogger(__name__)

__all__ = ["CalibrationPlan", "CalibrationRecord", "calibrate_sim", "calibration_variants", "MODES", "OBJECTIVES"]

@dataclass
class CalibrationRecord:
    """What a run's simulator calibration was: the mode, the logs it read (basenames, sorted), the cache key, the
    objective."""

    mode: str = "none"
    logs_read: List[str] = field(default_factory=list)
    key: str = ""
    objective: str = ""

    def tags(self) -> dict:
        return {"calibration_mode": self.mode, "calibration_logs": ",".join(self.logs_read),
                "calibration_key": self.key, "calibration_objective": self.objective}


def _same(a: Path, b: Path) -> bool:
    return Path(a).resolve() == Path(b).resolve()


def calibration_variants(plan: CalibrationPlan, scored: Path) -> list[tuple[str, list[Path]]]:
    """The runs a job scored on ``scored`` makes: ``[(selection_for, excluded logs)]``; first the scoring run
    (``selection_for = ""``), then, in nested mode, one selection run per other log A of the pool (excluding A and the
    scored log)."""
    plan.check()
    if plan.mode != "loo":
        return [("", [])]
    if not any(_same(p, scored) for p in plan.logs):
        raise ValueError(f"transfer.calibration.mode=loo: the scored log {scored} is not among "
                         f"transfer.calibration.logs (leave-one-out leaves the scored log out of that pool)")
    out = [("", [Path(scored)])]
    if plan.nested:
        out += [(Path(a).name, [Path(scored), Path(a)]) for a in plan.logs if not _same(a, scored)]
    return out


def calibrate_sim(node: dict, plan: CalibrationPlan, exclude: Sequence[Path] = (), tracker=None,
                  tags: Optional[dict] = None) -> tuple[dict, CalibrationRecord]:
    """The sim node calibrated as ``plan`` says, on the pool without ``exclude`` (``loo``: the scored log, and in a
    nested selection run the log it serves too); returns the node and what the calibration read."""
    plan.check()
    if plan.mode == "none":
        return node, CalibrationRecord()

    rest = [Path(p) for p in plan.logs if not any(_same(p, x) for x in exclude)] if plan.mode == "loo" else \
        [Path(p) for p in plan.logs]
    if plan.mode == "loo" and not exclude:
        raise ValueError("calibrate_sim: mode=loo needs the scored log to exclude")
    if not rest:
        raise ValueError(f"transfer.calibration.logs: no logs left to calibrate on once "
                         f"{[Path(x).name for x in exclude]} are left out (the pool has {len(plan.logs)})")
    if plan.params is None or plan.scene_search is None or plan.objective_node is None:
        raise ValueError("calibrate_sim: the plan has no params / scene_search / objective_node (build it with "
                         "transfer.config.adviser_plan, which resolves them from conf/calibrate/)")
    out, key, cached = cache.calibrated(node, rest, mapping=plan.mapping, budget=int(plan.budget), seed=int(plan.seed),
                                      cache_dir=Path(plan.cache_dir), n_jobs=int(plan.n_jobs), max_s=plan.max_s,
                                      tracker=tracker, tags=tags, objective=plan.objective_node, params=plan.params,
                                      scene_search=plan.scene_search, popsize=plan.popsize, sigma0=float(plan.sigma0),
                                      converge=plan.converge, shipped_dir=plan.shipped_dir,
                                      engine=Engine.from_node(plan.engine, "transfer.calibration.engine"))
    out["domain"]["name"] = f"{node['domain'].get('name', '')}-{plan.label()}"
    log.info("sim calibrated (%s on %s, objective %s, key %s, %s)", plan.mode, [p.name for p in rest], plan.objective,
             key, "cached" if cached else "computed")
    return out, CalibrationRecord(plan.mode, sorted(p.name for p in rest), key, plan.objective)
