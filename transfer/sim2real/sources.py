"""The arm's advisers: loaded from ``uris`` (a folder, ``runs:/RUN_ID/adviser``, ``models:/NAME/VERSION``), or trained
on what ``plan.source`` names -- simulated sessions in the arm's (calibrated) simulator (``sim``), the recorded logs
``plan.logs`` (``logs``), or both (``sim+logs``).

Whatever real log the advisers' pipeline reads -- to calibrate their simulator, or to learn from -- is recorded
(:class:`CalibrationRecord`: its ``logs_read`` become the run's tag ``calibration_logs``), and leave-one-log-out
leaves the scored log out of both, by content (:func:`transfer.sim2real.reallogs.without`); :func:`run_variants` adds
the nested selection runs for both (``transfer.sim2real.calibration.plan``)."""
from __future__ import annotations

import copy
import json
from dataclasses import asdict, is_dataclass, replace
from pathlib import Path
from typing import Optional, Sequence

from irobot.provenance import content_hash
from transfer.infra.locks import locked, try_locked
from transfer.sim2real.adviser_store import load_adviser
from transfer.sim2real.bank import apply_hypothesis, hypothesis_label
from transfer.sim2real.calibration.plan import CalibrationRecord, calibrate_sim, calibration_variants
from transfer.sim2real.inputs import AdviserPlan, TransferInputs
from transfer.sim2real.reallogs import read_real_log, without
from transfer.sim2real.rollouts import fit_rollout_adviser
from transfer.sim2real.sessions import simulate_sessions
from transfer.sim2real.simcache import sim_key
from transfer.sim2real.training import train_adviser

__all__ = ["obtain_advisers", "trains", "run_variants"]


def trains(plan: AdviserPlan) -> bool:
    """Whether the plan trains its advisers (rather than loading them, or needing none)."""
    return plan.n > 0 and not plan.uris and ("logs" in plan.source or plan.sim is not None)


def run_variants(plan: AdviserPlan, scored: Path) -> list[tuple[str, list[Path]]]:
    """The runs of a job scored on ``scored``: ``[(selection_for, logs to leave out)]``, the scoring run first.  Leave-
    one-log-out applies when the calibration is ``loo`` or the advisers learn from logs with ``logs_loo``; nested
    selection runs (``transfer.calibration.nested``) leave out, besides the scored log, each other log of the pools."""
    if not trains(plan):
        return [("", [])]
    out = calibration_variants(plan.calibration, scored) if plan.source != "logs" else [("", [])]
    if "logs" in plan.source and plan.logs_loo:
        if out == [("", [])]:
            out = [("", [Path(scored)])]
        if plan.calibration.nested:
            served = {s for s, _ in out}
            gone = content_hash(scored)
            out += [(Path(a).name, [Path(scored), Path(a)]) for a in plan.logs
                    if Path(a).name not in served and content_hash(a) != gone]
    return out


def obtain_advisers(inputs: TransferInputs, plan: AdviserPlan, tracker, tags: Optional[dict] = None,
                    exclude: Sequence = (), run_prefix: Optional[str] = None) -> tuple[list, CalibrationRecord]:
    """``(advisers, record)``: the ``plan.n`` advisers of the arm, and what real logs their pipeline read
    (:class:`CalibrationRecord`; empty when loaded).  ``exclude``: the logs to leave out (:func:`run_variants`).
    ``tags``: added to the ``simulate``/``adviser``/``calibrate`` runs.  Each adviser is made once, whoever needs it:
    parallel jobs that need several first make those no other job is making (a claim lock per adviser under
    ``plan.cache_dir/claims``), then take the others from the cache; a process keeps what it made or loaded for its
    next jobs (a copy each, while the adviser's cache folder is there).  The order of the list is the members'."""
    if plan.n == 0:
        return [], CalibrationRecord()
    if plan.uris:
        return [load_adviser(u, tracking_uri=tracker.uri) for u in plan.uris], CalibrationRecord()
    if "logs" not in plan.source and plan.sim is None:
        raise ValueError(f"adviser={inputs.arm.name} needs a simulator config (`sim`) to train an adviser, or "
                         f"adviser.uri=...")
    prefix = run_prefix or inputs.setting
    record = CalibrationRecord()
    log_tables = _log_tables(inputs, plan, exclude, record) if "logs" in plan.source else []
    node = None
    if plan.source != "logs":
        node, cal = calibrate_sim(plan.sim, plan.calibration, exclude, tracker,
                                  {k: v for k, v in (tags or {}).items() if k != "stage"})
        record = CalibrationRecord(mode="loo" if "loo" in (cal.mode, record.mode) else cal.mode if cal.mode != "none"
                                   else record.mode, logs_read=sorted(set(cal.logs_read) | set(record.logs_read)),
                                   key=cal.key)
    # what an adviser is made from (not the arm, nor the real GVFs' step size: jobs of other arms share it)
    common = _describe({"setting": inputs.setting, "questions": inputs.questions, "features": inputs.features,
                        "form": inputs.learner.form, "feature_defaults": inputs.feature_defaults,
                        "learner": plan.learner, "sessions": plan.sessions, "duration_s": plan.duration_s,
                        "seed": plan.seed, "cache_dir": plan.cache_dir, "register": plan.register_name,
                        "source": plan.source, "real": plan.real, "logs": [k for _, k in log_tables],
                        **({"fit": plan.fit, "rollouts": plan.rollouts} if plan.fit != "td" else {})})

    def member_plan(member: int):
        mnode, mplan = node, plan
        if node is not None and plan.bank is not None:  # one adviser per hypothesis; it owns the settings it names
            mnode, variation = apply_hypothesis(node, plan.bank.hypotheses[member], plan.variation, plan.bank.named)
            mplan = replace(plan, variation=variation)
        return mnode, mplan, sim_key({"common": common, "node": mnode, "variation": _describe(mplan.variation),
                                      "member": member})

    def make(member: int, mnode, mplan, key: str):
        adviser = _made.get(key)
        if adviser is not None and (Path(plan.cache_dir) / "advisers" / str(adviser.meta.get("adviser_key")) /
                                    "adviser.json").exists():
            return copy.deepcopy(adviser)
        if plan.fit == "rollouts":  # least squares on the returns of forward rollouts (adviser.fit=rollouts)
            adviser = fit_rollout_adviser(inputs, mplan, mnode, member, tracker, f"{prefix}-adviser", tags)
        else:
            tables = [] if mnode is None else simulate_sessions(mnode, mplan, member, tracker, f"{prefix}-simulate",
                                                                tags)
            adviser = train_adviser(inputs, mplan, tables + log_tables, member, tracker, f"{prefix}-adviser", tags)
        if plan.bank is not None:
            adviser.meta["hypothesis"] = hypothesis_label(plan.bank.hypotheses[member])
        _made[key] = copy.deepcopy(adviser)
        return adviser

    plans = [member_plan(m) for m in range(plan.n)]
    made, later = {}, []
    for member, (mnode, mplan, key) in enumerate(plans):
        if key in _made or plan.n == 1:
            made[member] = make(member, mnode, mplan, key)
            continue
        # parallel jobs that need the same advisers each make those no other job is making, then take the others
        with try_locked(Path(plan.cache_dir) / "claims" / f"adviser-{key}") as mine:
            if mine:
                made[member] = make(member, mnode, mplan, key)
            else:
                later.append(member)
    for member in later:
        mnode, mplan, key = plans[member]
        with locked(Path(plan.cache_dir) / "claims" / f"adviser-{key}"):
            made[member] = make(member, mnode, mplan, key)
    return [made[m] for m in range(plan.n)], record


#: The advisers this process made or loaded (:func:`obtain_advisers`), by what they are made from: the jobs of a sweep
#: that one process runs share them (a copy each) as long as their cache folder is there.
_made: dict = {}


def _describe(x) -> str:
    """A stable text of plain values, dataclasses and paths (for a key)."""
    return json.dumps(x, sort_keys=True, default=lambda o: asdict(o) if is_dataclass(o) else str(o))


def _log_tables(inputs: TransferInputs, plan: AdviserPlan, exclude: Sequence, record: CalibrationRecord) -> list:
    """The recorded logs the advisers learn from, as ``[(table, key)]`` (key: ``log:<sha256>``), without ``exclude``
    when ``logs_loo``; fills in ``record``."""
    logs = without(plan.logs, exclude) if plan.logs_loo else [Path(p) for p in plan.logs]
    if not logs:
        raise ValueError(f"adviser.logs: no log left to train the advisers on once {[Path(x).name for x in exclude]} "
                         f"are left out (the pool has {len(plan.logs)})")
    out = []
    for p in logs:
        table, _ = read_real_log(p, plan.real)
        out.append((table, f"log:{content_hash(p)[:16]}"))
    record.mode = "loo" if plan.logs_loo else "all"
    record.logs_read = sorted({p.name for p in logs})
    return out
