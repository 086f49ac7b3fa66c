"""The arm's advisers: loaded from ``uris`` (a folder, ``runs:/RUN_ID/adviser``, ``models:/NAME/VERSION``), or trained
in the arm's simulator, calibrated as the plan says."""
from __future__ import annotations

from dataclasses import replace
from typing import Optional, Sequence

from ..advisers import load_adviser
from .bank import apply_hypothesis, hypothesis_label
from .calibration import CalibrationRecord, calibrate_sim
from .inputs import AdviserPlan, TransferInputs
from .sessions import simulate_sessions
from .training import train_adviser

__all__ = ["obtain_advisers"]


def obtain_advisers(inputs: TransferInputs, plan: AdviserPlan, tracker, tags: Optional[dict] = None,
                    exclude: Sequence = (), run_prefix: Optional[str] = None) -> tuple[list, CalibrationRecord]:
    """``(advisers, calibration)``: the ``plan.n`` advisers of the arm, and what the calibration of their simulator read
    (:class:`CalibrationRecord`; empty when loaded or not calibrated).  ``exclude``: the logs the calibration must
    leave out (``calibration_variants``).  ``tags``: added to the ``simulate``/``adviser``/``calibrate`` runs."""
    if plan.n == 0:
        return [], CalibrationRecord()
    if plan.uris:
        return [load_adviser(u, tracking_uri=tracker.uri) for u in plan.uris], CalibrationRecord()
    if plan.sim is None:
        raise ValueError(f"adviser={inputs.arm.name} needs a simulator config (`sim`) to train an adviser, or "
                         f"adviser.uri=...")
    prefix = run_prefix or inputs.setting
    node, record = calibrate_sim(plan.sim, plan.calibration, exclude, tracker,
                                 {k: v for k, v in (tags or {}).items() if k != "stage"})
    advisers = []
    for member in range(plan.n):
        mnode, mplan = node, plan
        if plan.bank is not None:  # one adviser per scene hypothesis; the hypothesis owns the settings it names
            hyp = plan.bank.hypotheses[member]
            mnode, variation = apply_hypothesis(node, hyp, plan.variation)
            mplan = replace(plan, variation=variation)
        tables = simulate_sessions(mnode, mplan, member, tracker, f"{prefix}-simulate", tags)
        advisers.append(train_adviser(inputs, mplan, tables, member, tracker, f"{prefix}-adviser", tags))
        if plan.bank is not None:
            advisers[-1].meta["hypothesis"] = hypothesis_label(plan.bank.hypotheses[member])
    return advisers, record
