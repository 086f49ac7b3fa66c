"""Nested leave-one-out, the report side: a cell whose simulator was calibrated leave-one-out chooses the values for
held-out log A on the nested selection runs (``selection_for = A``, calibrated without A), never falls back on runs
whose calibration read A, and every run used to score A is checked against ``calibration_logs``.

The tag contract on stage=real runs: ``calibration_mode`` (none | loo | all), ``calibration_logs`` (sorted basenames
the calibration read), ``selection_for`` ("" or the held-out log served).  Expectations are plain loops."""
import json

import numpy as np
import pytest
from mlflow.tracking import MlflowClient
from test_report_failures import _run, client  # noqa: F401  (the store fixture)

from transfer.report import report

LOGS = ("L1", "L2", "L3")
ALPHAS = (0.1, 1.0)
LOO = {"sim_domain": "d-calibrated-loo", "calibration_mode": "loo"}
ALL = {"sim_domain": "d-calibrated-all", "calibration_mode": "all", "calibration_logs": ",".join(LOGS)}
NONE = {"calibration_mode": "none", "calibration_logs": ""}
OFFSET = {"L1": 0.0, "L2": 0.05, "L3": 0.1}
#: frozen (loo-calibrated), ordinary runs: 1.0 is better on every log
ORDINARY = {0.1: 0.6, 1.0: 0.5}
#: frozen's nested selection runs for held-out A: for A = L1 alpha 0.1 is better, for L2 and L3 alpha 1.0
NESTED = {"L1": {0.1: 0.4, 1.0: 0.7}, "L2": {0.1: 0.7, 1.0: 0.4}, "L3": {0.1: 0.7, 1.0: 0.4}}
BASE = {0.1: 1.0, 1.0: 1.3}


def _others(*logs):
    return ",".join(sorted(set(LOGS) - set(logs)))


def _store(c, exp, sweep, alphas=ALPHAS, nested=True, sim=False, all_cell=False):
    for log in LOGS:
        for a in alphas:
            _run(c, exp, sweep, "none", log, 0, a, BASE[a] + OFFSET[log], tags=NONE)
            _run(c, exp, sweep, "frozen", log, 0, a, ORDINARY[a] + OFFSET[log],
                 tags={**LOO, "calibration_logs": _others(log), "selection_for": ""})
            if all_cell:
                _run(c, exp, sweep, "frozen", log, 0, a, ORDINARY[a] + OFFSET[log], tags=ALL)
    if nested:
        for held_out in LOGS:
            for b in set(LOGS) - {held_out}:
                for a in alphas:
                    _run(c, exp, sweep, "frozen", b, 0, a, NESTED[held_out][a] + OFFSET[b],
                         tags={**LOO, "calibration_logs": _others(held_out, b), "selection_for": held_out})
    if sim:
        # a loo calibration for a simulated session reads the whole pool; nested ones exist for L1 only
        for a, v in ((0.1, 0.9), (1.0, 0.2)):
            _run(c, exp, sweep, "frozen", "S1", 0, a, v, role="sim",
                 tags={**LOO, "calibration_logs": ",".join(LOGS)})
        for a, v in ((0.1, 0.3), (1.0, 0.6)):
            _run(c, exp, sweep, "frozen", "S1", 0, a, v, role="sim",
                 tags={**LOO, "calibration_logs": _others("L1"), "selection_for": "L1"})


def _loo_by_hand(table, log):
    """The alpha with the lowest mean AUC over the other logs, table[log][alpha] the AUC on a log."""
    best, best_m = None, np.inf
    for a in ALPHAS:
        m = np.mean([table[o][a] for o in LOGS if o != log])
        if m < best_m:
            best, best_m = a, m
    return best


def test_a_loo_calibrated_cell_chooses_on_its_nested_runs(client, tmp_path):
    uri, c, exp = client
    _store(c, exp, "n", sim=True, all_cell=True)
    df, metrics, out = report("n", uri, tmp_path / "rep", log_to_mlflow=False)
    doc = json.loads((out / "report.json").read_text())
    cell = doc["cells"]["frozen/d-calibrated-loo"]
    ordinary = {log: {a: ORDINARY[a] + OFFSET[log] for a in ALPHAS} for log in LOGS}
    nested = {}
    for log in LOGS:  # held-out log -> the nested runs' AUC on the other logs (and nothing on the log itself)
        nested[log] = {b: {a: NESTED[log][a] + OFFSET[b] for a in ALPHAS} for b in LOGS if b != log}
    choice = {log: _loo_by_hand({**nested[log], log: {}}, log) for log in LOGS}
    leaky = {log: _loo_by_hand(ordinary, log) for log in LOGS}
    assert choice == {"L1": 0.1, "L2": 1.0, "L3": 1.0} and leaky["L1"] == 1.0  # the nested choice differs on L1
    assert cell["selected"]["loo"] == {log: {"learner.alpha": choice[log]} for log in LOGS}
    base = {log: {a: BASE[a] + OFFSET[log] for a in ALPHAS} for log in LOGS}
    ratios = [ordinary[log][choice[log]] / base[log][_loo_by_hand(base, log)] for log in LOGS]
    assert metrics["transfer/auc_ratio_loo/frozen/d-calibrated-loo"] == pytest.approx(np.mean(ratios))
    assert cell["nested_selection"]
    # the runs used for each log: none of them had its calibration read the log; the selection runs serve it
    mc = MlflowClient(uri)
    tags = {}
    for rule, logs in cell["runs_used"].items():
        for log, used in logs.items():
            for kind in ("scored", "selection"):
                for rid in used[kind]:
                    t = tags.setdefault(rid, mc.get_run(rid).data.tags)
                    assert log not in t["calibration_logs"].split(","), (rule, log, kind, t)
                    if kind == "scored":
                        assert t["real_log"] == log and t["selection_for"] == ""
                    elif rule == "loo":
                        assert t["real_log"] != log and t["selection_for"] == log
    assert all(len(cell["runs_used"]["loo"][log]["scored"]) == 1 for log in LOGS)
    assert all(len(cell["runs_used"]["loo"][log]["selection"]) == 2 * len(ALPHAS) for log in LOGS)
    # sim: the ordinary simulated runs read every log; nested ones exist for L1 only
    assert cell["log_status"]["sim"]["L1"]["status"] == "scored"
    assert cell["selected"]["sim"] == {"L1": {"learner.alpha": 0.1}}  # 0.3 < 0.6 nested; the leaky one: 1.0 (0.2)
    for log in ("L2", "L3"):
        assert cell["log_status"]["sim"][log]["status"] == "not selectable without leakage"
    # a calibration on all logs reads the scored one by design (labelled optimistic): ordinary runs, no error
    all_cell = doc["cells"]["frozen/d-calibrated-all"]
    assert all_cell["selected"]["loo"] == {log: {"learner.alpha": leaky[log]} for log in LOGS}
    assert not all_cell["nested_selection"]


def test_without_nested_runs_a_loo_calibrated_cell_is_not_selectable(client, tmp_path):
    uri, c, exp = client
    _store(c, exp, "nn", nested=False)
    df, metrics, out = report("nn", uri, tmp_path / "rep", log_to_mlflow=False)
    assert "transfer/auc_ratio_loo/frozen" not in metrics  # no fall-back on the leaky choice
    row = df[df.arm == "frozen"].iloc[0]
    assert row.n_logs == 3 and row.n_logs_loo == 0 and np.isnan(row.auc_ratio_loo)
    assert "loo: not selectable without leakage on L1, L2, L3" in row.status
    assert "transfer.calibration.nested=true" in row.status
    oracle = np.mean([min(ORDINARY[a] + OFFSET[log] for a in ALPHAS) / min(BASE[a] + OFFSET[log] for a in ALPHAS)
                      for log in LOGS])
    assert metrics["transfer/auc_ratio_oracle/frozen"] == pytest.approx(oracle) and row.n_logs_oracle == 3
    doc = json.loads((out / "report.json").read_text())
    st = doc["cells"]["frozen"]["log_status"]["loo"]
    assert all(st[log]["status"] == "not selectable without leakage" for log in LOGS)
    assert all(doc["cells"]["frozen"]["runs_used"]["loo"][log] == {"scored": [], "selection": []} for log in LOGS)
    md = (out / "report.md").read_text()
    assert "not selectable without leakage" in md and "run the sweep with transfer.calibration.nested=true" in md


def test_with_nothing_swept_there_is_nothing_to_select(client, tmp_path):
    uri, c, exp = client
    _store(c, exp, "one", alphas=(0.1,), nested=False)
    df, metrics, _ = report("one", uri, tmp_path / "rep", log_to_mlflow=False)
    row = df[df.arm == "frozen"].iloc[0]
    expect = np.mean([(ORDINARY[0.1] + OFFSET[log]) / (BASE[0.1] + OFFSET[log]) for log in LOGS])
    assert row.auc_ratio_loo == pytest.approx(expect)
    assert row.n_logs_loo == 3 and row.status == "ok"


def test_the_guard_refuses_a_run_whose_calibration_read_the_scored_log(client, tmp_path):
    uri, c, exp = client
    # a scoring run on L2 whose leave-one-out calibration read L2 itself
    for log in LOGS:
        _run(c, exp, "g1", "none", log, 0, 0.1, 1.0, tags=NONE)
        _run(c, exp, "g1", "frozen", log, 0, 0.1, 0.8,
             tags={**LOO, "calibration_logs": ",".join(LOGS) if log == "L2" else _others(log)})
    with pytest.raises(ValueError, match=r"calibration read L2 \(tag calibration_logs = 'L1,L2,L3'\)"):
        report("g1", uri, tmp_path / "rep", log_to_mlflow=False)
    # a nested selection run for L1 (on L3) whose calibration read L1
    _store(c, exp, "g2")
    bad = _run(c, exp, "g2", "frozen", "L3", 0, 0.1, 0.3, config="bad",
               tags={**LOO, "calibration_logs": "L1", "selection_for": "L1"})
    with pytest.raises(ValueError, match=f"run {bad} .*selection run for L1.* to score L1"):
        report("g2", uri, tmp_path / "rep", log_to_mlflow=False)


def test_runs_made_before_the_tags_are_taken_by_their_sim_domain(client, tmp_path):
    """No calibration tags (older runs): the mode is what the sim domain's name says (transfer._tags appends
    -calibrated-<mode>), and what the calibration read is unknown, so it is not selectable without nested runs."""
    uri, c, exp = client
    for log in LOGS:
        for a in ALPHAS:
            _run(c, exp, "old", "none", log, 0, a, BASE[a] + OFFSET[log])
            _run(c, exp, "old", "frozen", log, 0, a, ORDINARY[a] + OFFSET[log], tags={"sim_domain": "d-calibrated-loo"})
            _run(c, exp, "old", "warm_start", log, 0, a, ORDINARY[a] + OFFSET[log], tags={"sim_domain": "d"})
    df, metrics, _ = report("old", uri, tmp_path / "rep", log_to_mlflow=False)
    frozen, warm = df[df.arm == "frozen"].iloc[0], df[df.arm == "warm_start"].iloc[0]
    assert "loo: not selectable without leakage on L1, L2, L3" in frozen.status and frozen.n_logs_loo == 0
    assert warm.status == "ok" and warm.n_logs_loo == 3  # an uncalibrated simulator reads no real log
