"""Comparison report of a prediction-driven control sweep: ``python -m transfer.control.report SWEEP_OR_EXPERIMENT``.

Reads the ``stage=control`` runs (one per episode: ``experiment=reflex_control``) of an MLflow experiment or of one
sweep (its membership tag), counts each (arm, reflex, seed) once -- its latest run; one that did not finish is shown
as failed or running, never averaged -- and compares the cells over seeds (the seed is the unit: each seed is one
virtual robot's episode, the same start and behaviour stream in every cell, so cells are paired by seed):

* ``no reflex`` (``reflex=none``), ``from scratch`` (``adviser=none reflex=bump``: GVFs learned on the robot only) and
  one cell per sim-trained arm with the reflex (``frozen``, ``prior``, ``warm_start``, ...);
* per minute m: collisions per minute, mean over seeds with a 95 % Student-t interval (``gvf.evaluation.mean_ci``);
* collisions in the first minute, and the reduction relative to no reflex, 1 - arm / none, per seed (paired) and as
  the ratio of the means;
* **collisions avoided**, the paired difference from no reflex per seed s, d_s = (collisions with no reflex)_s -
  (collisions with the arm)_s: in the first minute, over the episode, per minute of the episode (the rates'
  difference), and per minute m of the episode (a curve); mean over the seeds both cells have, with a 95 % Student-t
  interval over them (``gvf.evaluation.mean_ci``: mean +- t_{0.975, n-1} sd(d) / sqrt(n));
* the **random reflex** (``reflex=random``: the same response at random times, at a reference cell's firing rate on
  the same seed) is its own row, ``random (matched to CELL)`` or ``random (R/min)``; matched, it also gives the
  collisions its reference cell avoided beyond it, per seed (random's collisions - the reference's), with an interval;
* diagnostics of the firings: "the counterfactual would have bumped" once per approach (``control/cf_bump_approaches``,
  ``transfer.control.metrics``) and per firing, the firings made in contact apart, the bumps "prevented" per firing
  (the old count, an overcount), false alarms per minute (firings after which driving forward would not have bumped
  within the horizon), firings per minute, the time until the reflex first prevents a bump;
* learning from scratch: the first minute whose collision rate (mean over seeds) is at most each sim-trained arm's
  first-minute rate, and the collisions it costs on the way (its collisions in the minutes before);
* the **operating curve** (``transfer.control.curve``) of an arm run at several thresholds τ (one cell per τ:
  ``CELL, τ=0.4``): collisions avoided in the first minute against false alarms per minute, and the τ the stated rule
  chooses (the most avoided with at most ``--max-false-alarms`` false alarms per minute);
* the goal per arm: a first-minute reduction >= 80 % with its interval's lower end above 60 %, at most 1 false alarm
  per minute, and at least twice the first-minute collisions avoided of the random reflex matched to it.

Writes ``<out>/<target>/control_report.md``, ``control_report.json``, ``control_report.csv`` (one row per cell),
``episodes.csv`` (one row per episode) and ``collisions_per_minute.png`` (with an operating curve,
``operating_curve.csv``, ``operating_curve.png`` and ``operating_points.json``: the chosen τ per arm); logs them and the headline metrics to a
summary run tagged ``stage=report``, ``report=control``.
"""
from __future__ import annotations

import argparse
import json
import logging
import re
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from gvf.evaluation import mean_ci
from transfer.control.curve import choose_threshold, curve_markdown, curve_table
from transfer.control.matching import run_threshold
from transfer.control.metrics import CAUSES
from transfer.control.plots import plot_collisions_per_minute, plot_operating_curve
from transfer.infra.tracking import Tracker, resolve_uri, search_all, sweep_tag

log = logging.getLogger(__name__)

__all__ = ["control_runs", "episodes_table", "build_control_report", "write_control_report", "control_report", "main",
           "cell_of", "NO_REFLEX", "SCRATCH", "RANDOM"]

NO_REFLEX, SCRATCH, RANDOM = "no reflex", "from scratch", "random"
GOAL_REDUCTION, GOAL_REDUCTION_LOW, GOAL_FALSE_ALARMS, GOAL_TIMES_RANDOM = 0.80, 0.60, 1.0, 2.0


def control_runs(tracking_uri: str, target: str) -> list:
    """The ``stage=control`` runs of the experiment named ``target``, else of the sweep ``target`` (any experiment)."""
    from mlflow.tracking import MlflowClient  # heavy (seconds to import): only where MLflow is used

    client = MlflowClient(tracking_uri=tracking_uri)
    exp = client.get_experiment_by_name(target)
    if exp is not None:
        ids, filt = [exp.experiment_id], "tags.stage = 'control'"
    else:
        ids = [e.experiment_id for e in client.search_experiments()]
        filt = f"tags.stage = 'control' and tags.`{sweep_tag(target)}` = '1'"
    runs = search_all(client, ids, filt)
    if not runs:
        raise ValueError(f"control report: no stage=control runs in experiment or sweep '{target}' at {tracking_uri}")
    return runs


def cell_of(arm: str, reflex: str, source: str = "real", kind: str = "threshold", match: str | None = None,
            rate: float | None = None) -> str:
    """The cell of an episode: no reflex; from scratch; the arm's name (with ``reflex=bump`` on its real GVFs), with
    the reflex's name or ``on the adviser`` when they differ; a random reflex: ``random (matched to CELL)`` (``match``:
    the reference's cell) or ``random (R/min)``, whatever the arm (its coin reads no prediction)."""
    if reflex == "none":
        return NO_REFLEX
    if kind == "random":
        return f"{RANDOM} (matched to {match})" if match else f"{RANDOM} ({rate:g}/min)"
    name = SCRATCH if arm == "none" else arm
    extra = [reflex] if reflex != "bump" else []
    extra += {"adviser": ["on the adviser"], "bank": ["on the bank"], "oracle": ["on the true return"]}.get(source, [])
    return f"{name} ({', '.join(extra)})" if extra else name


def _tau_label(cell: str, threshold: float) -> str:
    """A threshold cell run at several τ in one report: ``frozen (on the adviser)`` at 0.4 -> ``frozen (on the
    adviser), τ=0.4``."""
    return f"{cell}, τ={threshold:g}"


def episodes_table(runs: list) -> pd.DataFrame:
    """One row per (cell, seed): the latest run's status and metrics.  A threshold arm run at two or more thresholds
    (``reflex_threshold``) in these runs gets one cell per threshold (``CELL, τ=0.4``; ``group``: the cell without
    it), so no threshold's runs replace another's; a random reflex matched to such an arm names the reference's τ."""
    rows = []
    for r in runs:
        t = r.data.tags
        kind = t.get("reflex_kind", "threshold")
        match = None
        if kind == "random" and t.get("reflex_rate_source") == "matched":
            match = cell_of(t.get("reflex_match_arm", "?"), t.get("reflex_match_reflex", "bump"),
                            t.get("reflex_match_source", "real"))
        rate = float(t.get("reflex_rate_per_min", "nan"))
        threshold = run_threshold(r) if t.get("reflex", "none") != "none" and kind == "threshold" else np.nan
        group = cell_of(t.get("arm", "?"), t.get("reflex", "?"), t.get("reflex_source", "real"), kind, match, rate)
        rows.append({"run_id": r.info.run_id, "status": r.info.status, "start_time": r.info.start_time,
                     "arm": t.get("arm", "?"), "reflex": t.get("reflex", "?"), "seed": int(t.get("seed", -1)),
                     "reflex_source": t.get("reflex_source", "real"), "reflex_kind": kind, "reference_cell": match,
                     "reference_threshold": float(t.get("reflex_match_threshold", "nan")),
                     "reflex_rate_per_min": rate, "reflex_rate_source": t.get("reflex_rate_source", ""),
                     "group": group, "threshold": threshold, "cell": group,
                     "robot_domain": t.get("robot_domain", ""), "sim_domain": t.get("sim_domain", ""),
                     "git_commit": t.get("git_commit", ""), **r.data.metrics})
    df = pd.DataFrame(rows)
    if df.empty:
        return df
    many = df[np.isfinite(df["threshold"])].groupby("group")["threshold"].nunique()
    many = set(many[many > 1].index)
    multi = df["group"].isin(many) & np.isfinite(df["threshold"])
    df.loc[multi, "cell"] = [_tau_label(g, th) for g, th in zip(df.loc[multi, "group"], df.loc[multi, "threshold"])]
    ref = df["reference_cell"].isin(many) & np.isfinite(df["reference_threshold"])
    if ref.any():
        labels = [_tau_label(c, th) for c, th in zip(df.loc[ref, "reference_cell"], df.loc[ref, "reference_threshold"])]
        df.loc[ref, "reference_cell"] = labels
        df.loc[ref, "cell"] = [f"{RANDOM} (matched to {c})" for c in labels]
        df.loc[ref, "group"] = df.loc[ref, "cell"]
    df = df.sort_values("start_time").drop_duplicates(["cell", "seed"], keep="last")  # the latest
    return df.sort_values(["cell", "seed"]).reset_index(drop=True)


def _ci(values) -> dict:
    m, lo, hi = mean_ci(values)
    return {"mean": m, "low": lo, "high": hi, "n": int(np.isfinite(np.asarray(values, dtype=float)).sum())}


def _minutes(df: pd.DataFrame) -> list[int]:
    return sorted({int(c.rsplit("/", 1)[1]) for c in df.columns if c.startswith("control/collisions_per_min/")})


def _paired(g: pd.DataFrame, base: pd.DataFrame, key: str) -> np.ndarray:
    """d_s = base_s - arm_s of metric ``key`` over the seeds both have it for (finite): collisions avoided per seed."""
    if key not in g or key not in base:
        return np.zeros(0)
    seeds = sorted(set(g.index) & set(base.index))
    d = base.loc[seeds, key].to_numpy(float) - g.loc[seeds, key].to_numpy(float)
    return d[np.isfinite(d)]


def _put(row: dict, key: str, c: dict) -> None:
    row[key], row[f"{key}_ci_low"], row[f"{key}_ci_high"] = c["mean"], c["low"], c["high"]


def build_control_report(episodes: pd.DataFrame, max_false_alarms_per_min: float = GOAL_FALSE_ALARMS
                         ) -> tuple[pd.DataFrame, dict]:
    """(one row per cell, the report document; ``doc["curve"]``: the operating curve of the arms run at several
    thresholds, ``doc["chosen_thresholds"]``: the threshold :func:`transfer.control.curve.choose_threshold` chooses
    on it per arm, at most ``max_false_alarms_per_min`` false alarms per minute)."""
    done = episodes[episodes["status"] == "FINISHED"]
    minutes = _minutes(done)
    base = done[done["cell"] == NO_REFLEX].set_index("seed")
    cells, doc = [], {"cells": {}, "minutes": minutes, "goal": {"reduction_first_min": GOAL_REDUCTION,
                                                                   "false_alarms_per_min": GOAL_FALSE_ALARMS}}
    present = set(episodes["cell"])
    randoms = sorted(c for c in present if c.startswith(RANDOM + " ("))
    order = [NO_REFLEX, SCRATCH] + sorted(c for c in present if c not in (NO_REFLEX, SCRATCH, *randoms)) + randoms
    for cell in [c for c in order if c in present]:
        g = done[done["cell"] == cell].set_index("seed")
        bad = episodes[(episodes["cell"] == cell) & (episodes["status"] != "FINISHED")]
        every = episodes[episodes["cell"] == cell]
        row = {"cell": cell, "arm": g["arm"].iloc[0] if len(g) else "", "group": every["group"].iloc[0],
               "threshold": float(every["threshold"].iloc[0]), "n_seeds": len(g),
               "seeds": ",".join(map(str, sorted(g.index))), "runs_not_finished": len(bad),
               "not_finished": ", ".join(f"seed {s}: {st}" for s, st in zip(bad["seed"], bad["status"]))}
        curve = {m: _ci(g.get(f"control/collisions_per_min/{m}", pd.Series(dtype=float))) for m in minutes}
        first = _ci(g.get("control/collisions_first_min", pd.Series(dtype=float)))
        row.update({"collisions_first_min": first["mean"], "collisions_first_min_ci_low": first["low"],
                    "collisions_first_min_ci_high": first["high"]})
        total = _ci(g.get("control/collisions", pd.Series(dtype=float)))
        row["collisions"] = total["mean"]
        for key in ("false_alarms_per_min", "firings", "firings_per_min", "firings_in_contact", "cf_bump_approaches",
                    "cf_bump_firings", "prevented", "first_prevented_s", "collisions_per_min",
                    *(f"collisions_{c}_first_min" for c in CAUSES)):
            _put(row, key, _ci(g.get(f"control/{key}", pd.Series(dtype=float))))
        if "control/first_prevented_s" in g:
            row["seeds_with_a_prevented_bump"] = int(np.isfinite(g["control/first_prevented_s"].to_numpy(float)).sum())
        if cell.startswith(RANDOM + " ("):
            row["reflex_rate_per_min"] = float(np.nanmean(g["reflex_rate_per_min"].to_numpy(float))) if len(g) \
                else np.nan
            row["reference_cell"] = next((r for r in g["reference_cell"] if isinstance(r, str) and r), "")
        paired = sorted(set(g.index) & set(base.index))
        avoided_curve = {}
        if cell != NO_REFLEX and paired:
            a = g.loc[paired, "control/collisions_first_min"].to_numpy(float)
            b = base.loc[paired, "control/collisions_first_min"].to_numpy(float)
            ok = b > 0
            red = _ci(1.0 - a[ok] / b[ok])
            row.update({"reduction_first_min": red["mean"], "reduction_first_min_ci_low": red["low"],
                        "reduction_first_min_ci_high": red["high"], "n_paired": len(paired),
                        "n_paired_reduction": int(ok.sum()),
                        "reduction_first_min_of_means": 1.0 - a.mean() / b.mean() if b.mean() > 0 else np.nan})
            at, bt = g.loc[paired, "control/collisions"].to_numpy(float), base.loc[paired, "control/collisions"].to_numpy(float)
            row["reduction_total_of_means"] = 1.0 - at.mean() / bt.mean() if bt.mean() > 0 else np.nan
            # collisions avoided, paired by seed: d_s = none_s - arm_s; mean and 95 % t-interval over the seeds
            _put(row, "avoided_first_min", _ci(_paired(g, base, "control/collisions_first_min")))
            _put(row, "avoided", _ci(_paired(g, base, "control/collisions")))
            _put(row, "avoided_per_min", _ci(_paired(g, base, "control/collisions_per_min")))
            row["collisions_avoided"] = row["avoided"]
            avoided_curve = {m: _ci(_paired(g, base, f"control/collisions_per_min/{m}")) for m in minutes}
        cells.append(row)
        doc["cells"][cell] = {"row": row, "collisions_per_min": curve, "avoided_per_min": avoided_curve}
    for cell, c in doc["cells"].items():  # a matched random reflex against its reference cell, paired by seed
        ref = c["row"].get("reference_cell")
        if not ref or ref not in doc["cells"]:
            continue
        g = done[done["cell"] == cell].set_index("seed")
        r = done[done["cell"] == ref].set_index("seed")
        # the reference's avoided minus the random reflex's: (none - ref) - (none - random) = random - ref, per seed
        for key, metric in (("reference_minus_random", "control/collisions"),
                            ("reference_minus_random_first_min", "control/collisions_first_min")):
            _put(c["row"], key, _ci(_paired(r, g, metric)))
        rr, rg = doc["cells"][ref]["row"], c["row"]
        for key in ("avoided", "avoided_first_min"):
            rg[f"reference_{key}_ratio"] = (rr.get(key, np.nan) / rg[key]
                                            if np.isfinite(rg.get(key, np.nan)) and rg.get(key, 0) > 0 else np.nan)
    table = pd.DataFrame(cells)
    doc["scratch_catch_up"] = _catch_up(doc)
    doc["goals"] = _goals(table)
    doc["curve"] = curve_table(table)
    doc["max_false_alarms_per_min"] = max_false_alarms_per_min
    doc["chosen_thresholds"] = choose_threshold(doc["curve"], max_false_alarms_per_min)
    doc["episodes"] = int(len(episodes))
    doc["code_versions"] = sorted(set(episodes["git_commit"]))
    return table, doc


def _catch_up(doc: dict) -> dict:
    """For learning from scratch: the first minute whose mean collision rate is at most each sim-trained cell's
    first-minute rate, and its collisions before then (the mean curve's)."""
    cells = doc["cells"]
    if SCRATCH not in cells:
        return {}
    minutes = doc["minutes"]
    scratch = [cells[SCRATCH]["collisions_per_min"][m]["mean"] for m in minutes]
    out = {}
    for cell, c in cells.items():
        if cell in (NO_REFLEX, SCRATCH) or cell.startswith(RANDOM + " ("):
            continue
        target = c["collisions_per_min"][minutes[0]]["mean"] if minutes else np.nan
        reach = next((m for m, v in zip(minutes, scratch) if v <= target), None)
        before = [v for m, v in zip(minutes, scratch) if reach is None or m < reach]
        out[cell] = {"target_rate_per_min": target, "reached_in_minute": reach,
                     "collisions_before": float(np.sum(before)),
                     "excess_collisions_before": float(np.sum([v - target for v in before])),
                     "text": (f"from scratch reaches {cell}'s first-minute rate ({target:.1f}/min) in minute {reach}, "
                              f"after {np.sum(before):.1f} collisions ({np.sum([v - target for v in before]):.1f} more "
                              f"than at that rate)") if reach is not None else
                     (f"from scratch does not reach {cell}'s first-minute rate ({target:.1f}/min) within "
                      f"{len(minutes)} minutes ({np.sum(before):.1f} collisions)")}
    return out


def _goals(table: pd.DataFrame) -> dict:
    """Issue 26's goal per arm: first-minute reduction >= 80 % with its interval's lower end above 60 %, at most 1
    false alarm per minute, and at least twice the first-minute collisions avoided of the random reflex matched to
    it (when that cell is in the report)."""
    out = {}
    randoms = {r["reference_cell"]: r for _, r in table.iterrows()
               if r["cell"].startswith(RANDOM + " (") and isinstance(r.get("reference_cell"), str)}
    for _, r in table.iterrows():
        if r["cell"] == NO_REFLEX or r["cell"].startswith(RANDOM + " ("):  # the control, not an arm
            continue
        red, low = r.get("reduction_first_min", np.nan), r.get("reduction_first_min_ci_low", np.nan)
        fa = r.get("false_alarms_per_min", np.nan)
        g = {"reduction_first_min": red, "reduction_first_min_ci_low": low,
             "meets_reduction": bool(np.isfinite(red) and red >= GOAL_REDUCTION and np.isfinite(low)
                                     and low > GOAL_REDUCTION_LOW),
             "false_alarms_per_min": fa, "meets_false_alarms": bool(np.isfinite(fa) and fa <= GOAL_FALSE_ALARMS)}
        rnd = randoms.get(r["cell"])
        if rnd is not None:
            ratio = rnd.get("reference_avoided_first_min_ratio", np.nan)
            g.update({"random_cell": rnd["cell"], "times_random_first_min": ratio,
                      "meets_random": bool(np.isfinite(ratio) and ratio >= GOAL_TIMES_RANDOM)})
        out[r["cell"]] = g
    return out


def _fmt(v, pct=False) -> str:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "–"
    return f"{100 * v:.0f} %" if pct else f"{v:.2f}"


def _md(table: pd.DataFrame, doc: dict, target: str) -> str:
    lines = [f"# Control report: {target}", "",
             f"{doc['episodes']} episodes; code versions: {', '.join(doc['code_versions'])}. Means over seeds with 95 % "
             f"t-intervals. Collisions avoided = (collisions with no reflex) - (collisions with the arm), per seed "
             f"(paired), then the mean and its t-interval over the seeds; reduction = 1 - arm / no reflex, per seed, "
             f"in the first minute.", "",
             "| cell | seeds | collisions, 1st min | avoided, 1st min | reduction, 1st min | collisions, all "
             "| avoided, all | avoided / min | firings / min | false alarms / min |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for _, r in table.iterrows():
        ci = lambda k, pct=False: ("–" if not np.isfinite(r.get(k, np.nan)) else  # noqa: E731
                                   f"{_fmt(r.get(k), pct)} [{_fmt(r.get(k + '_ci_low'), pct)}, "
                                   f"{_fmt(r.get(k + '_ci_high'), pct)}]")
        lines.append(f"| {r['cell']} | {r['n_seeds']}{' (+' + str(r['runs_not_finished']) + ' not finished)' if r['runs_not_finished'] else ''} "
                     f"| {ci('collisions_first_min')} | {ci('avoided_first_min')} | {ci('reduction_first_min', True)} "
                     f"| {_fmt(r.get('collisions'))} | {ci('avoided')} | {ci('avoided_per_min')} "
                     f"| {ci('firings_per_min')} | {ci('false_alarms_per_min')} |")
    lines += ["", "Firings, diagnostics (mean over seeds [95 % CI]): the counterfactual \"driving forward would have "
              "bumped within the horizon\", once per approach (at most once between two contacts) and per firing, "
              "out of contact; firings made while a bumper was closed, apart; \"prevented\" per firing (the "
              "counterfactual bumped and the episode did not: an overcount, the response outlasts the horizon).", "",
              "| cell | firings | would have bumped: approaches | ... firings | firings in contact | prevented, per "
              "firing | first prevented (s) |", "|---|---|---|---|---|---|---|"]
    for _, r in table.iterrows():
        if r["cell"] == NO_REFLEX:
            continue
        ci = lambda k: ("–" if not np.isfinite(r.get(k, np.nan)) else  # noqa: E731
                        f"{_fmt(r.get(k))} [{_fmt(r.get(k + '_ci_low'))}, {_fmt(r.get(k + '_ci_high'))}]")
        lines.append(f"| {r['cell']} | {ci('firings')} | {ci('cf_bump_approaches')} | {ci('cf_bump_firings')} "
                     f"| {ci('firings_in_contact')} | {ci('prevented')} | {ci('first_prevented_s')} |")
    caused = [r for _, r in table.iterrows() if np.isfinite(r.get("collisions_missed_first_min", np.nan))]
    if caused:
        lines += ["", "Where the first-minute collisions began (mean over seeds [95 % CI]; `transfer.control.metrics`): "
                  "the reflex's response under way in the horizon before the onset; missed: driving forward with the "
                  "watched prediction below τ throughout; other: the behaviour turning or backing, or forward above τ "
                  "without a firing.", "", "| cell | collisions, 1st min | in the response | missed (forward, below τ) "
                  "| other |", "|---|---|---|---|---|"]
        for r in caused:
            ci = lambda k: ("–" if not np.isfinite(r.get(k, np.nan)) else  # noqa: E731
                            f"{_fmt(r.get(k))} [{_fmt(r.get(k + '_ci_low'))}, {_fmt(r.get(k + '_ci_high'))}]")
            lines.append(f"| {r['cell']} | {_fmt(r.get('collisions_first_min'))} | "
                         + " | ".join(ci(f"collisions_{c}_first_min") for c in CAUSES) + " |")
    randoms = [(c, d["row"]) for c, d in doc["cells"].items() if d["row"].get("reference_cell")]
    if randoms:
        lines += ["", "The random reflex against the cell whose firing rate it matches (per seed; reference minus "
                  "random = the collisions the prediction avoided beyond firing as often at random times):", ""]
        for cell, r in randoms:
            ref = r["reference_cell"]
            ci = lambda k: (f"{_fmt(r.get(k))} [{_fmt(r.get(k + '_ci_low'))}, "  # noqa: E731
                            f"{_fmt(r.get(k + '_ci_high'))}]")
            lines.append(f"- {ref}: {ci('reference_minus_random_first_min')} more avoided in the first minute, "
                         f"{ci('reference_minus_random')} over the episode, than {cell} (mean rate "
                         f"{_fmt(r.get('reflex_rate_per_min'))}/min); avoided, reference / random: "
                         f"{_fmt(r.get('reference_avoided_first_min_ratio'))} in the first minute, "
                         f"{_fmt(r.get('reference_avoided_ratio'))} over the episode"
                         + ("" if ref in doc["cells"] else " (the reference cell is not in this report)"))
    lines += ["", "Collisions avoided per minute (no reflex - arm, per seed; mean [95 % CI]):", "",
              "| cell | " + " | ".join(f"min {m}" for m in doc["minutes"]) + " |",
              "|---|" + "---|" * len(doc["minutes"])]
    for cell, c in doc["cells"].items():
        if c["avoided_per_min"]:
            lines.append(f"| {cell} | " + " | ".join(
                f"{_fmt(c['avoided_per_min'][m]['mean'])} [{_fmt(c['avoided_per_min'][m]['low'])}, "
                f"{_fmt(c['avoided_per_min'][m]['high'])}]" for m in doc["minutes"]) + " |")
    lines += ["", "Collisions per minute (mean [95 % CI]):", "",
              "| cell | " + " | ".join(f"min {m}" for m in doc["minutes"]) + " |",
              "|---|" + "---|" * len(doc["minutes"])]
    for cell, c in doc["cells"].items():
        lines.append(f"| {cell} | " + " | ".join(
            f"{_fmt(c['collisions_per_min'][m]['mean'])} [{_fmt(c['collisions_per_min'][m]['low'])}, "
            f"{_fmt(c['collisions_per_min'][m]['high'])}]" for m in doc["minutes"]) + " |")
    if doc["scratch_catch_up"]:
        lines += ["", "Learning from scratch:", ""] + [f"- {v['text']}" for v in doc["scratch_catch_up"].values()]
    lines += ["", f"Goals (first-minute reduction >= {100 * GOAL_REDUCTION:.0f} % with its interval's lower end above "
                  f"{100 * GOAL_REDUCTION_LOW:.0f} %, at most {GOAL_FALSE_ALARMS:g} false alarm per minute, at least "
                  f"{GOAL_TIMES_RANDOM:g}x the first-minute collisions avoided of the matched random reflex):", ""]
    for cell, gl in doc["goals"].items():
        met = lambda k: "met" if gl[k] else "not met"  # noqa: E731
        lines.append(f"- {cell}: reduction {_fmt(gl['reduction_first_min'], True)} (lower end "
                     f"{_fmt(gl['reduction_first_min_ci_low'], True)}; {met('meets_reduction')}), false alarms "
                     f"{_fmt(gl['false_alarms_per_min'])}/min ({met('meets_false_alarms')})"
                     + (f", {_fmt(gl['times_random_first_min'])}x the random reflex's first-minute cut "
                        f"({met('meets_random')})" if "random_cell" in gl else ""))
    lines += curve_markdown(doc.get("curve", pd.DataFrame()), doc.get("chosen_thresholds", {}),
                            doc.get("max_false_alarms_per_min", GOAL_FALSE_ALARMS))
    return "\n".join(lines) + "\n"


def write_control_report(table: pd.DataFrame, doc: dict, episodes: pd.DataFrame, out_dir: Path, target: str) -> list:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = [out_dir / "control_report.csv", out_dir / "episodes.csv", out_dir / "control_report.json",
             out_dir / "control_report.md"]
    table.to_csv(files[0], index=False)
    episodes.to_csv(files[1], index=False)
    curve = doc.get("curve", pd.DataFrame())
    files[2].write_text(_json({**doc, "curve": curve.to_dict("records")}))
    files[3].write_text(_md(table, doc, target))
    if not curve.empty:  # the operating curve, its figure and the chosen thresholds
        files.append(out_dir / "operating_curve.csv")
        curve.to_csv(files[-1], index=False)
        files.append(out_dir / "operating_points.json")
        files[-1].write_text(_json({"target": target, "max_false_alarms_per_min": doc["max_false_alarms_per_min"],
                                    "seeds": sorted(int(s) for s in episodes["seed"].unique()),
                                    "chosen": doc["chosen_thresholds"]}))
        files.append(plot_operating_curve(out_dir / "operating_curve.png", curve, doc["chosen_thresholds"],
                                          doc["max_false_alarms_per_min"], f"{target}: operating curve"))
    curves = {cell: {"minute": doc["minutes"], "n": c["row"]["n_seeds"],
                     **{k: [c["collisions_per_min"][m][k] for m in doc["minutes"]] for k in ("mean", "low", "high")}}
              for cell, c in doc["cells"].items()}
    files.append(plot_collisions_per_minute(out_dir / "collisions_per_minute.png", curves,
                                            f"{target}: collisions per minute"))
    return files


def _json(doc) -> str:
    return json.dumps(doc, indent=1, default=lambda x: None if isinstance(x, float) and not np.isfinite(x)
                      else (x.item() if hasattr(x, "item") else str(x)))


def _metrics(table: pd.DataFrame) -> dict:
    out = {}
    for _, r in table.iterrows():
        key = re.sub(r"[^A-Za-z0-9_.\- /:]+", "", r["cell"].replace("τ=", "tau ")).strip().replace(" ", "_")  # MLflow's metric-name characters
        for k in ("collisions_first_min", "reduction_first_min", "false_alarms_per_min", "collisions", "prevented",
                  "first_prevented_s", "avoided", "avoided_first_min", "avoided_per_min", "firings_per_min",
                  "cf_bump_approaches", "firings_in_contact", "reference_minus_random",
                  "reference_minus_random_first_min"):
            v = r.get(k)
            if v is not None and isinstance(v, (int, float)) and np.isfinite(v):
                out[f"control/{k}/{key}"] = float(v)
    return out


def control_report(target: str, tracking_uri: str = "sqlite:///runs/mlflow.db", out_root: Path = Path("runs/reports"),
                   log_to_mlflow: bool = True, max_false_alarms_per_min: float = GOAL_FALSE_ALARMS
                   ) -> tuple[pd.DataFrame, dict, Path]:
    uri = resolve_uri(tracking_uri)
    runs = control_runs(uri, target)
    episodes = episodes_table(runs)
    table, doc = build_control_report(episodes, max_false_alarms_per_min)
    out_dir = Path(out_root) / target
    files = write_control_report(table, doc, episodes, out_dir, target)
    if log_to_mlflow:
        from mlflow.tracking import MlflowClient  # heavy (seconds to import): only where MLflow is used

        exp = MlflowClient(tracking_uri=uri).get_experiment(runs[0].info.experiment_id).name
        with Tracker(uri, exp).run(f"control-report-{target}", tags={"stage": "report", "report": "control",
                                                                     "sweep": target, sweep_tag(target): "1"}) as run:
            run.log_metrics(_metrics(table))
            for f in files:
                run.log_artifact(f, "report")
    return table, doc, out_dir


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m transfer.control.report", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("target", help="an MLflow experiment name (reflex_control) or a sweep id (transfer.sweep)")
    p.add_argument("--tracking-uri", default="sqlite:///runs/mlflow.db")
    p.add_argument("--out", type=Path, default=Path("runs/reports"), help="reports go to OUT/TARGET/")
    p.add_argument("--no-log", action="store_true", help="do not log a summary run to MLflow")
    p.add_argument("--max-false-alarms", type=float, default=GOAL_FALSE_ALARMS, metavar="R",
                   help="the operating curve's rule: per arm, the threshold with the most first-minute collisions "
                        "avoided with at most R false alarms per minute (default %(default)g)")
    a = p.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    table, doc, out_dir = control_report(a.target, a.tracking_uri, a.out, not a.no_log, a.max_false_alarms)
    print((out_dir / "control_report.md").read_text())
    print(f"report: {out_dir}/control_report.md  (json, csv, png beside it)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
