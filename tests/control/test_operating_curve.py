"""The operating curve of a threshold reflex (``transfer.control.curve``) and its rule, against references written
differently: episodes in a real MLflow sqlite store, an arm run at three thresholds on the same seeds; the report must
keep one cell per threshold (no threshold's runs replacing another's), its curve must equal a plain loop over seeds
with scipy's t quantile, the chosen threshold must be the one a plain search under the stated rule picks, and a random
reflex matched to one threshold names it."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from control_helpers import t_interval_by_hand

from transfer.control.curve import choose_threshold
from transfer.control.reflex import ReflexDef
from transfer.control.report import build_control_report, control_report, control_runs, episodes_table
from transfer.experiments.reflex_control import reflex_tags
from transfer.infra.tracking import Tracker, sweep_tag

SWEEP = "curve-sweep"
TAUS = (0.3, 0.45, 0.6)
SEEDS = range(4)


def _run(tracker, seed, rdef, arm, metrics, extra_tags=None):
    tags = {"stage": "control", "arm": arm, "seed": str(seed), sweep_tag(SWEEP): "1", "git_commit": "test",
            **reflex_tags(rdef), **(extra_tags or {})}
    with tracker.run(f"{arm}-{rdef.name}-{seed}", tags) as run:
        run.log_metrics(metrics)


def _metrics(rng, firings, false_alarms_per_min):
    c1, c2 = (float(v) for v in rng.integers(2, 20, 2))
    return {"control/collisions_first_min": c1, "control/collisions_per_min/1": c1, "control/collisions_per_min/2": c2,
            "control/collisions": c1 + c2, "control/collisions_per_min": (c1 + c2) / 2, "control/firings": firings,
            "control/firings_per_min": firings / 2, "control/false_alarms_per_min": false_alarms_per_min,
            "control/duration_s": 120.0}


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("curve")
    tracker = Tracker(f"sqlite:///{tmp}/mlflow.db", "reflex_control")
    rng = np.random.default_rng(7)
    data = {}
    for seed in SEEDS:
        data["none", seed] = m = _metrics(rng, 0.0, 0.0)
        _run(tracker, seed, ReflexDef(name="none"), "none", m)
        for tau in TAUS:
            # lower thresholds fire more and raise more false alarms: 0.3 breaks the bound of 1 per minute
            fa = {0.3: 2.5, 0.45: 0.9, 0.6: 0.2}[tau] + 0.05 * seed
            data[tau, seed] = m = _metrics(rng, float(rng.integers(5, 40)), fa)
            _run(tracker, seed, ReflexDef(name="bump", predictions=["bump_fwd_33"], threshold=tau, source="adviser"),
                 "frozen", m)
    _run(tracker, 0, ReflexDef(name="random", predictions=["bump_fwd_33"], kind="random", rate_per_min=3.0),
         "none", _metrics(rng, 6.0, 0.0),
         {"reflex_rate_source": "matched", "reflex_rate_per_min": "3.0", "reflex_match_arm": "frozen",
          "reflex_match_reflex": "bump", "reflex_match_source": "adviser", "reflex_match_threshold": "0.45"})
    return tracker, data, tmp


def test_one_cell_per_threshold_and_the_random_reflex_names_its_reference_threshold(sweep):
    tracker, _, _ = sweep
    ep = episodes_table(control_runs(tracker.uri, SWEEP))
    cells = sorted(set(ep["cell"]))
    assert cells == sorted(["no reflex", *(f"frozen (on the adviser), τ={t:g}" for t in TAUS),
                            "random (matched to frozen (on the adviser), τ=0.45)"])
    assert (ep.groupby("cell").size().drop("random (matched to frozen (on the adviser), τ=0.45)") == len(SEEDS)).all()


def test_the_curve_is_the_paired_mean_over_seeds_and_the_rule_picks_by_a_plain_search(sweep):
    tracker, data, _ = sweep
    table, doc = build_control_report(episodes_table(control_runs(tracker.uri, SWEEP)), max_false_alarms_per_min=1.0)
    curve = doc["curve"].set_index("threshold")
    assert list(curve.index) == list(TAUS) and set(curve["group"]) == {"frozen (on the adviser)"}
    means = {}
    for tau in TAUS:
        d = [data["none", s]["control/collisions_first_min"] - data[tau, s]["control/collisions_first_min"]
             for s in SEEDS]
        np.testing.assert_allclose([curve.loc[tau, k] for k in ("avoided_first_min", "avoided_first_min_ci_low",
                                                                 "avoided_first_min_ci_high")], t_interval_by_hand(d), rtol=1e-12)
        fa = [data[tau, s]["control/false_alarms_per_min"] for s in SEEDS]
        np.testing.assert_allclose(curve.loc[tau, "false_alarms_per_min"], sum(fa) / len(fa), rtol=1e-12)
        means[tau] = (sum(d) / len(d), sum(fa) / len(fa))
    best = None  # the rule, by a plain search: the most avoided with <= 1 false alarm a minute; ties: larger tau
    for tau in TAUS:
        av, fa = means[tau]
        if fa <= 1.0 and (best is None or av > means[best][0] or (av == means[best][0] and tau > best)):
            best = tau
    chosen = doc["chosen_thresholds"]["frozen (on the adviser)"]
    assert chosen["threshold"] == best and chosen["meets_bound"]
    assert 0.3 != best  # 0.3 breaks the bound whatever it avoids


def test_no_threshold_meets_the_bound_gives_the_fewest_false_alarms_flagged():
    curve = pd.DataFrame({"group": ["a", "a", "a"], "threshold": [0.2, 0.4, 0.6], "avoided_first_min": [9., 5., 1.],
                          "false_alarms_per_min": [6.0, 3.0, 2.0], "n_seeds": [4, 4, 4]})
    c = choose_threshold(curve, 1.0)["a"]
    assert c["threshold"] == 0.6 and not c["meets_bound"]
    c = choose_threshold(curve, 3.0)["a"]  # 0.4 and 0.6 meet it; 0.4 avoids more
    assert c["threshold"] == 0.4 and c["meets_bound"]


def test_the_report_writes_the_curve_its_figure_and_the_chosen_thresholds(sweep):
    tracker, _, tmp = sweep
    table, doc, out = control_report(SWEEP, tracker.uri, tmp / "reports", log_to_mlflow=False)
    points = json.loads((out / "operating_points.json").read_text())
    assert points["chosen"]["frozen (on the adviser)"]["threshold"] == doc["chosen_thresholds"][
        "frozen (on the adviser)"]["threshold"]
    assert points["seeds"] == list(SEEDS)
    assert (out / "operating_curve.png").stat().st_size > 10_000
    md = (out / "control_report.md").read_text()
    assert "## Operating curve" in md and "**(chosen)**" in md
