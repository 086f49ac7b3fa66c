"""The report says how each arm's settings were chosen (``transfer.report.protocol``) and flags a sweep whose runs
differ in a setting the protocol does not select.  A real MLflow store; the expectations are written from the
params put in, not from the report's output."""
import itertools
import json

import numpy as np
import pandas as pd
from mlflow.entities import Metric, Param

from transfer.infra.tracking import Tracker, sweep_tag
from transfer.report import report
from transfer.report.protocol import chosen_on, differences

_clock = itertools.count()
LOGS, SEEDS, ALPHAS = ("L1", "L2", "L3"), (0, 1), (0.1, 0.3)


def _run(client, exp, arm, log, seed, alpha, params, auc=None):
    """One FINISHED run; its AUC ``auc``, or by default one that grows with alpha and seed, lower for the bank."""
    t = {"stage": "real", "setting": "lb", "arm": arm, "seed": str(seed), "real_log": log, "log_role": "real",
         "sweep": "s", sweep_tag("s"): "1", "config_hash": f"{arm}-{log}-{seed}-{alpha}-{sorted(params.items())}"}
    run = client.create_run(exp, start_time=1_700_000_000_000 + 1000 * next(_clock), tags=t)
    auc = 0.5 + 0.1 * alpha + 0.01 * seed + (0.0 if arm == "none" else -0.1) if auc is None else auc
    ps = [Param("learner.alpha", str(alpha)), Param("learner.lam", "0.9"), Param("learner.step_size", "fixed"),
          *(Param(k, str(v)) for k, v in params.items())]
    client.log_batch(run.info.run_id, params=ps, metrics=[Metric("auc_nrmse/g1", auc, 0, 0),
                                                          Metric("nrmse/g1", auc / 2, 0, 0)])
    client.set_terminated(run.info.run_id, "FINISHED")


def test_the_rule_selects_the_swept_step_size_and_a_varying_unselected_setting_is_flagged(tmp_path):
    uri = f"sqlite:///{tmp_path}/m.db"
    tr = Tracker(uri, "lb", str(tmp_path / "art"))
    bank = {"adviser.bank.combine.pool": "all", "adviser.bank.scratch_prior": 0.99,
            "adviser.bank.combine.eta": 10.0}
    for log, seed, alpha in itertools.product(LOGS, SEEDS, ALPHAS):
        _run(tr.client, tr.experiment_id, "none", log, seed, alpha, {"adviser.bank.combine.eta": 10.0})
        # the bank's ensemble size was changed by hand between logs: 3 on L1 and L2, 5 on L3
        _run(tr.client, tr.experiment_id, "bank", log, seed, alpha,
             {**bank, "adviser.ensemble_size": 5 if log == "L3" else 3})
    _, _, out = report("s", uri, tmp_path / "out", log_to_mlflow=False)
    doc = json.loads((out / "report.json").read_text())
    c = doc["chosen_on"]
    assert set(c) == {"none", "bank"}
    assert list(c["bank"]["selected"]) == ["learner.alpha"] and list(c["none"]["selected"]) == ["learner.alpha"]
    # fixed: one value in every counted run; the arm none has no adviser settings
    assert c["none"]["fixed"] == {"learner.lam": "0.9", "learner.step_size": "fixed"}
    assert c["bank"]["fixed"] == {"learner.lam": "0.9", "learner.step_size": "fixed",
                                  "adviser.bank.combine.eta": "10.0", "adviser.bank.combine.pool": "all",
                                  "adviser.bank.scratch_prior": "0.99"}
    assert c["bank"]["unselected_varying"] == {"adviser.ensemble_size": ["3", "5"]}
    flagged = [w for w in doc["warnings"] if "does not select" in w]
    assert len(flagged) == 1 and "bank" in flagged[0] and "adviser.ensemble_size" in flagged[0]
    md = (out / "report.md").read_text()
    assert "How each arm's settings were chosen" in md and "**`adviser.ensemble_size`** ∈ {3, 5}" in md


def test_per_fold_and_bookkeeping_settings_are_neither_fixed_nor_flagged():
    runs = pd.DataFrame({"setting": "lb", "arm": "frozen", "sim_domain": "", "learner": "fixed",
                         "learner.alpha": [0.1, 0.3, 0.1],
                         "params.learner.alpha": ["0.1", "0.3", "0.1"],
                         "params.adviser.logs_loo": ["L2,L3", "L1,L3", "L1,L2"],  # a fold's advisers: per log
                         "params.adviser.uri": ["a", "b", "c"], "params.adviser.tiles": ["8", "8", "8"]})
    rows = chosen_on(runs, ["learner.alpha"], ["setting", "arm", "sim_domain", "learner"], "leave one log out")
    assert rows[0]["fixed"] == {"adviser.tiles": "8"} and rows[0]["unselected_varying"] == {}
    assert differences(rows, lambda r: r["arm"]) == []


GRID = {"adviser.bank.combine.eta": ["10.0", "adaptive"], "adviser.bank.combine.pool": ["all", "gvf"]}
ALSO = {"none": {"adviser.bank.also": "[]"},  # as MLflow logs an empty list, and a list of two hypotheses flattened
        "behaviours": {"adviser.bank.also.0.arena": "box_room", "adviser.bank.also.0.behaviour": "wander",
                       "adviser.bank.also.1.behaviour": "wander"}}
GRID_LOGS = ("L1", "L2", "L3", "L4")


def test_a_declared_grid_of_texts_and_lists_is_selected_leave_one_log_out_as_a_plain_loop_does(tmp_path):
    """A bank swept over conf/grid-like settings -- eta a number or ``adaptive``, pool a text, the extra hypotheses a
    list MLflow holds flattened -- is selected per held-out log by the best mean AUC on the other logs, jointly with
    alpha; the expectation is a plain loop over the configurations put in."""
    uri = f"sqlite:///{tmp_path}/m.db"
    tr = Tracker(uri, "lb", str(tmp_path / "art"))
    rng = np.random.default_rng(7)
    configs = [dict(zip(GRID, v), also=a, alpha=al) for v in itertools.product(*GRID.values()) for a in ALSO
               for al in ALPHAS]
    auc = {(i, log): float(rng.uniform(0.2, 0.8)) for i in range(len(configs)) for log in GRID_LOGS}
    for log in GRID_LOGS:
        for alpha in ALPHAS:
            _run(tr.client, tr.experiment_id, "none", log, 0, alpha, {"adviser.bank.combine.eta": "10.0"}, auc=1.0)
        for i, c in enumerate(configs):
            params = {k: c[k] for k in GRID} | ALSO[c["also"]]
            _run(tr.client, tr.experiment_id, "bank", log, 0, c["alpha"], params, auc=auc[i, log])
    _, _, out = report("s", uri, tmp_path / "out", log_to_mlflow=False)
    doc = json.loads((out / "report.json").read_text())
    text = {"none": "none", "behaviours": "box_room·wander; wander"}
    for held in GRID_LOGS:
        others = [x for x in GRID_LOGS if x != held]
        best, best_mean = None, float("inf")
        for i, c in enumerate(configs):
            m = sum(auc[i, x] for x in others) / len(others)
            if m < best_mean:
                best, best_mean = c, m
        got = doc["cells"]["bank"]["selected"]["loo"][held]
        assert got == {"learner.alpha": best["alpha"], "adviser.bank.combine.eta": (
            "adaptive" if best["adviser.bank.combine.eta"] == "adaptive" else 10.0),
            "adviser.bank.combine.pool": best["adviser.bank.combine.pool"], "adviser.bank.also": text[best["also"]]}
    c = doc["chosen_on"]
    assert sorted(c["bank"]["selected"]) == sorted(["learner.alpha", *GRID, "adviser.bank.also"])
    assert list(c["none"]["selected"]) == ["learner.alpha"]  # swept for the bank, one value in none's runs
    assert c["bank"]["unselected_varying"] == {} and not [w for w in doc["warnings"] if "does not select" in w]

