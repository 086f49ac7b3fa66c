r"""The firing rate a random reflex matches: the reference cell's, on the same seed, read from the MLflow store.

A random reflex (``reflex=random``, :class:`transfer.control.reflex.RandomReflex`) with ``rate_per_min: null`` and
``match_sweep: SWEEP`` fires as often as the reference cell did on the same seed: the latest finished ``stage=control``
run of sweep SWEEP (membership tag ``sweep/SWEEP``, ``transfer.infra.tracking.sweep_tag``) with tags

    arm = match_arm,  reflex_source = match_source,  seed = the job's seed,  a threshold reflex (reflex != none,
    reflex_kind != random),  reflex_threshold = match_threshold (null: the only threshold there is),

as ``transfer.experiments.reflex_control`` tags its control runs (runs from before the ``reflex_threshold`` tag was
written give it by their param ``reflex.threshold``).  Its rate is

    r = control/firings / (control/duration_s / 60)                                   firings per minute,

the whole episode's.  No such run is an error naming the sweep, the cell and the seed; so are two thresholds when
``match_threshold`` is null.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from transfer.control.reflex import ReflexDef, ReflexError
from transfer.infra.tracking import search_all, sweep_tag

__all__ = ["MatchedRate", "matched_rate", "reference_cell_label", "run_threshold"]


@dataclass(frozen=True)
class MatchedRate:
    rate_per_min: float
    run_id: str
    firings: float
    duration_s: float
    threshold: float
    cell: str  # "arm=frozen reflex_source=adviser reflex_threshold=0.6" (what the runs' tags say)
    arm: str = ""
    reflex: str = ""  # the reference run's reflex (its tag ``reflex``: bump)
    source: str = ""

    def tags(self, sweep: str) -> dict:
        """The tags a random reflex's run carries to say where its rate came from (the control report names its row
        by them: ``random (matched to <the reference's cell>)``)."""
        return {"reflex_rate_source": "matched", "reflex_match_sweep": sweep, "reflex_match_run": self.run_id,
                "reflex_match_cell": self.cell, "reflex_match_arm": self.arm, "reflex_match_reflex": self.reflex,
                "reflex_match_source": self.source, "reflex_match_threshold": f"{self.threshold:g}",
                "reflex_match_firings": f"{self.firings:g}", "reflex_match_duration_s": f"{self.duration_s:g}"}


def reference_cell_label(arm: str, source: str, threshold: float | None) -> str:
    return (f"arm={arm} reflex_source={source} reflex_threshold="
            f"{'any' if threshold is None else format(float(threshold), 'g')}")


def run_threshold(run) -> float:
    """A control run's threshold: its tag ``reflex_threshold``, else its param ``reflex.threshold`` (nan: neither)."""
    v = run.data.tags.get("reflex_threshold", run.data.params.get("reflex.threshold"))
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def matched_rate(tracker, rdef: ReflexDef, seed: int) -> MatchedRate:
    """The reference cell's firings per minute on ``seed`` (see the module docstring); ``tracker``: a
    :class:`transfer.infra.tracking.Tracker` on the store holding the sweep (any of its experiments)."""
    sweep = rdef.match_sweep
    where = (f"reflex.match_sweep={sweep}: the reference cell "
             f"({reference_cell_label(rdef.match_arm, rdef.match_source, rdef.match_threshold)}, seed={seed})")
    if not sweep:
        raise ReflexError(f"reflex ({rdef.name}): match_sweep: expected the sweep of the reference cell whose rate "
                          f"the random reflex matches, got {sweep!r} (or give reflex.rate_per_min)")
    if not getattr(tracker, "enabled", False):
        raise ReflexError(f"{where}: is read from the MLflow tracking store, and tracking is disabled; enable it "
                          f"(tracking=sqlite) or give reflex.rate_per_min")
    filt = (f"tags.stage = 'control' and tags.`{sweep_tag(sweep)}` = '1' and tags.arm = '{rdef.match_arm}' "
            f"and tags.reflex_source = '{rdef.match_source}' and tags.seed = '{int(seed)}'")
    ids = [e.experiment_id for e in tracker.client.search_experiments()]
    found = search_all(tracker.client, ids, filt) if ids else []
    runs = [r for r in found if r.data.tags.get("reflex", "none") != "none"
            and r.data.tags.get("reflex_kind", "threshold") == "threshold"]
    if rdef.match_threshold is not None:
        runs = [r for r in runs if math.isclose(run_threshold(r), float(rdef.match_threshold), abs_tol=1e-12)]
    finished = [r for r in runs if r.info.status == "FINISHED"]
    if not finished:
        others = ", ".join(sorted({f"{r.info.run_id[:8]} ({r.info.status})" for r in runs})) or "none"
        raise ReflexError(f"{where}: no finished stage=control run with these tags in the tracking store "
                          f"{tracker.uri} (runs of that cell and seed: {others}); run it first (python -m "
                          f"transfer.app experiment=reflex_control adviser={rdef.match_arm} reflex=bump "
                          f"reflex.source={rdef.match_source} seed={seed} transfer.sweep={sweep}) or give "
                          f"reflex.rate_per_min")
    thresholds = sorted({run_threshold(r) for r in finished})
    if len(thresholds) > 1:
        raise ReflexError(f"{where}: {len(thresholds)} thresholds in the sweep for that seed ({thresholds}): say "
                          f"which with reflex.match_threshold")
    run = max(finished, key=lambda r: r.info.start_time)  # the latest, as the control report counts it
    m = run.data.metrics
    if "control/firings" not in m or not m.get("control/duration_s", 0) > 0:
        raise ReflexError(f"{where}: run {run.info.run_id} has no control/firings or control/duration_s metric")
    firings, duration = float(m["control/firings"]), float(m["control/duration_s"])
    return MatchedRate(firings / (duration / 60.0), run.info.run_id, firings, duration, thresholds[0],
                       reference_cell_label(rdef.match_arm, rdef.match_source, thresholds[0]), rdef.match_arm,
                       run.data.tags.get("reflex", ""), rdef.match_source)
