"""The report never hides a failed, running or missing result; each arm is selected on its own runs; a config counts
by its latest run; censored times to threshold say which way they bound the saving.

Stores are made here with MlflowClient (explicit start times and statuses); every expectation is a hand computation
written as a plain loop over the numbers put in, not the report's own output."""
import itertools
import json
import logging
import re

import numpy as np
import pytest

from transfer.infra.tracking import Tracker, sweep_tag
from transfer.report import REPORT_JSON_KEYS, main, report, stats
from transfer.report.render import _best_table

ALPHAS = (0.1, 0.3, 1.0)
LOGS = ("L1", "L2", "L3")
SEEDS = (0, 1, 2)
#: Mean AUC per (arm, alpha) on L1, L2, L3: `none` is best at alpha 0.1 and `frozen` at 1.0 on every log.
BASE = {("none", 0.1): (0.50, 0.60, 0.55), ("none", 0.3): (0.58, 0.66, 0.61), ("none", 1.0): (0.80, 0.90, 0.85),
        ("frozen", 0.1): (0.52, 0.57, 0.50), ("frozen", 0.3): (0.45, 0.50, 0.47), ("frozen", 1.0): (0.40, 0.44, 0.41)}
_clock = itertools.count()


def seed_auc(arm, alpha, log, seed):
    """The seeds differ (by up to +-4 %, and not proportionally)."""
    return BASE[(arm, alpha)][LOGS.index(log)] * (1 + 0.04 * (seed - 1)) + 0.003 * seed


@pytest.fixture
def client(tmp_path):
    """A new store (conftest starts it from the session's empty store) and its client."""
    uri = f"sqlite:///{tmp_path}/m.db"
    tr = Tracker(uri, "lb", str(tmp_path / "art"))
    return uri, tr.client, tr.experiment_id


def _run(client, exp, sweep, arm, log, seed, alpha, auc, *, role="real", status="FINISHED", tags=None,
         config=None, learner="fixed", curve=None, dt=0.5):
    """One stage=real run with an explicit start time (strictly increasing) and final status; ``auc=None``: a run
    that crashed before logging scores."""
    from mlflow.entities import Metric, Param

    t = {"stage": "real", "setting": "lb", "arm": arm, "seed": str(seed), "real_log": log, "log_role": role,
         "sweep": sweep, sweep_tag(sweep): "1", **(tags or {})}
    t["config_hash"] = config or f"{sweep}-{arm}-{t.get('sim_domain', '')}-{log}-{seed}-{alpha}-{role}-{learner}-" \
                                 f"{t.get('selection_for', '')}"
    run = client.create_run(exp, start_time=1_700_000_000_000 + 1000 * next(_clock), tags=t,
                            run_name=f"{arm}-{log}-{seed}-{alpha}")
    rid = run.info.run_id
    params = [Param("learner.alpha", str(alpha)), Param("learner.lam", "0.9"), Param("learner.step_size", learner)]
    ms = []
    if auc is not None:
        ms = [Metric(k, v, 0, 0) for k, v in (("auc_nrmse/g1", auc * 0.9), ("auc_nrmse/g2", auc * 1.1),
                                              ("nrmse/g1", auc / 2), ("nrmse/g2", auc / 2),
                                              ("jumpstart_nrmse/g1", 2 * auc), ("real/dt_s", dt))]
        ms += [Metric("curve/nrmse_mean", float(y), 0, s) for s, y in enumerate(curve if curve is not None else [])]
    client.log_batch(rid, metrics=ms, params=params)
    if status != "RUNNING":
        client.set_terminated(rid, status)
    return rid


# --------------------------------------------------------------------------------------------------------------------
# 1 and 5: a failed selected configuration; seeds that vary; arms whose best alpha differ; the sim rule; best table


def _sweep_with_failures(client, exp, sweep, failed_seeds):
    """none and frozen x ALPHAS x LOGS x SEEDS, seeds that differ; frozen at alpha 1.0 (its best) FAILED on L1 for
    ``failed_seeds``; two simulated tuning logs where frozen's best (1.0, by far on S1) FAILED on S2."""
    for arm, a, log, seed in itertools.product(("none", "frozen"), ALPHAS, LOGS, SEEDS):
        failed = arm == "frozen" and a == 1.0 and log == "L1" and seed in failed_seeds
        _run(client, exp, sweep, arm, log, seed, a, None if failed else seed_auc(arm, a, log, seed),
             status="FAILED" if failed else "FINISHED")
    sim = {("none", 0.1): (0.5, 0.5), ("none", 0.3): (0.6, 0.6), ("none", 1.0): (0.7, 0.7),
           ("frozen", 0.1): (0.7, 0.7), ("frozen", 0.3): (0.6, 0.6), ("frozen", 1.0): (0.1, None)}
    for (arm, a), values in sim.items():
        for log, v in zip(("S1", "S2"), values):
            _run(client, exp, sweep, arm, log, 0, a, v, role="sim", status="FINISHED" if v is not None else "FAILED")
    return sim


def _by_hand(failed_seeds):
    """The protocol as plain loops: seed means over finished seeds; a configuration with a failed seed on a log is
    incomplete there; LOO chooses among the configurations complete on every other log; a log whose selected
    configuration is incomplete is failed (not scored)."""
    def finished(arm, a, log):
        return [s for s in SEEDS if not (arm == "frozen" and a == 1.0 and log == "L1" and s in failed_seeds)]

    def mean(arm, a, log):
        xs = [seed_auc(arm, a, log, s) for s in finished(arm, a, log)]
        return sum(xs) / len(xs)

    def complete(arm, a, log):
        return len(finished(arm, a, log)) == len(SEEDS)

    choice, score = {}, {}
    for arm in ("none", "frozen"):
        for log in LOGS:
            best, best_m = None, np.inf
            for a in ALPHAS:
                others = [o for o in LOGS if o != log]
                if all(complete(arm, a, o) for o in others):
                    m = sum(mean(arm, a, o) for o in others) / len(others)
                    if m < best_m:
                        best, best_m = a, m
            choice[(arm, log)] = best
            score[(arm, log)] = mean(arm, best, log) if complete(arm, best, log) else None
    return choice, score, mean, complete


@pytest.mark.parametrize("failed_seeds", [(2,), SEEDS], ids=["one-seed-failed", "all-seeds-failed"])
def test_a_failed_selected_configuration_is_shown_and_leaves_the_ratio(client, tmp_path, failed_seeds):
    uri, c, exp = client
    _sweep_with_failures(c, exp, "f", failed_seeds)
    df, metrics, out = report("f", uri, tmp_path / "rep", log_to_mlflow=False)
    choice, score, mean, complete = _by_hand(failed_seeds)
    # by hand: frozen's alpha chosen on L2, L3 (1.0) FAILED on L1, so (frozen, L1) is failed; on L2 and L3 the choice
    # is made on L1 too, where 1.0 is incomplete: it changes to 0.3
    assert choice[("frozen", "L1")] == 1.0 and score[("frozen", "L1")] is None
    assert choice[("frozen", "L2")] == choice[("frozen", "L3")] == 0.3
    assert all(choice[("none", log)] == 0.1 for log in LOGS)  # the two arms' best values differ
    paired = [log for log in LOGS if score[("frozen", log)] is not None and score[("none", log)] is not None]
    assert paired == ["L2", "L3"]
    ratios = [score[("frozen", log)] / score[("none", log)] for log in paired]
    row = df[df.arm == "frozen"].iloc[0]
    assert row.auc_ratio_loo == pytest.approx(np.mean(ratios))
    assert metrics["transfer/auc_ratio_loo/frozen"] == pytest.approx(np.mean(ratios))
    assert row.n_logs == 3 and row.n_logs_loo == 2  # the cell was run on 3 logs, the ratio is over 2
    assert row.runs_failed == len(failed_seeds) + 1  # + the failed simulated run
    assert "loo: failed on L1" in row.status and "oracle" not in row.status.split("loo:")[0]
    doc = json.loads((out / "report.json").read_text())
    cell = doc["cells"]["frozen"]
    assert cell["log_status"]["loo"]["L1"]["status"] == "failed"
    assert f"{len(failed_seeds)} of 3 runs FAILED on L1" in cell["log_status"]["loo"]["L1"]["detail"]
    assert cell["selected"]["loo"] == {log: {"learner.alpha": choice[("frozen", log)]} for log in LOGS}
    assert doc["cells"]["none"]["selected"]["loo"] == {log: {"learner.alpha": 0.1} for log in LOGS}
    assert cell["ratios"]["loo"]["n"] == 2 and set(cell["ratios"]["loo"]["per_log"]) == {"L2", "L3"}
    assert cell["ratios"]["loo"]["not_paired"] == {"L1": {"status": "failed", "status_base": "scored"}}
    # the seeds vary, and the per-log means are over the finished seeds (flagged where a seed failed)
    by_alpha = {p["learner.alpha"]: p for p in cell["per_log"]["L1"]}
    assert cell["seeds_vary"] and by_alpha[0.3]["auc"] == pytest.approx(np.mean([seed_auc("frozen", 0.3, "L1", s)
                                                                              for s in SEEDS]))
    assert by_alpha[1.0]["n_failed"] == len(failed_seeds) and by_alpha[1.0]["status"] == "failed"
    assert by_alpha[1.0]["ratio"] is None
    # the per-log table shows the failed log with both statuses; report.md says which logs were not scored and why
    per_log = df.attrs["per_log"]
    fl = per_log[(per_log.arm == "frozen") & (per_log.real_log == "L1")].iloc[0]
    assert fl.status == "failed" and fl.status_base == "scored" and np.isnan(fl.auc_ratio)
    # every key written is documented (python -m transfer.report --help)
    documented = set(re.findall(r'"([\w.]+)"', REPORT_JSON_KEYS))
    assert set(doc) <= documented | {"target"} and set(cell) <= documented
    assert set(cell["ratios"]["loo"]) <= documented and set(cell["per_log"]["L1"][0]) <= documented
    assert set(doc["sensitivity"]["frozen"][0]) <= documented | {"learner.alpha"}
    md = (out / "report.md").read_text()
    assert "Not scored" in md and "| frozen | loo | L1 | failed |" in md and "n_logs_loo" in md
    assert "Incomplete configurations" in md
    # the oracle: the best complete configuration on the scored log itself
    oracle = []
    for log in LOGS:
        f = min(mean("frozen", a, log) for a in ALPHAS if complete("frozen", a, log))
        n = min(mean("none", a, log) for a in ALPHAS)
        oracle.append(f / n)
    assert row.auc_ratio_oracle == pytest.approx(np.mean(oracle)) and row.n_logs_oracle == 3


def test_the_sim_rule_uses_only_values_every_simulated_log_has(client, tmp_path):
    uri, c, exp = client
    sim = _sweep_with_failures(c, exp, "f", (2,))
    _, _, mean, _ = _by_hand((2,))
    df, metrics, out = report("f", uri, tmp_path / "rep", log_to_mlflow=False)
    # by hand: per arm, the alpha with the lowest mean over S1, S2 among the alphas FINISHED on both
    pick = {}
    for arm in ("none", "frozen"):
        ok = {a: np.mean(v) for (ar, a), v in sim.items() if ar == arm and None not in v}
        pick[arm] = min(ok, key=ok.get)
    assert pick == {"none": 0.1, "frozen": 0.3}  # frozen's 1.0 (0.1 on S1) FAILED on S2: not a candidate
    doc = json.loads((out / "report.json").read_text())
    assert doc["cells"]["frozen"]["selected"]["sim"] == {log: {"learner.alpha": 0.3} for log in LOGS}
    expect = np.mean([mean("frozen", pick["frozen"], log) / mean("none", pick["none"], log) for log in LOGS])
    row = df[df.arm == "frozen"].iloc[0]
    assert metrics["transfer/auc_ratio_sim/frozen"] == pytest.approx(expect) and row.n_logs_sim == 3


def test_the_best_value_table_uses_only_values_complete_on_every_log(client, tmp_path):
    uri, c, exp = client
    _sweep_with_failures(c, exp, "f", (2,))
    _, _, mean, complete = _by_hand((2,))
    _, _, out = report("f", uri, tmp_path / "rep", log_to_mlflow=False)
    doc = json.loads((out / "report.json").read_text())
    best = _best_table(doc, doc["swept"]).set_index("cell")
    for arm in ("none", "frozen"):
        means = {a: np.mean([mean(arm, a, log) for log in LOGS]) for a in ALPHAS
                 if all(complete(arm, a, log) for log in LOGS)}
        a_best = min(means, key=means.get)
        assert best.loc[arm, "alpha"] == a_best and best.loc[arm, "n_logs"] == 3
        assert best.loc[arm, "auc_nrmse"] == pytest.approx(means[a_best])
    assert best.loc["frozen", "alpha"] == 0.3  # 1.0 is frozen's best on average, but a seed of it FAILED on L1
    assert "among the values complete on every real log" in (out / "report.md").read_text()


def test_a_log_never_run_is_missing_not_failed(client, tmp_path):
    uri, c, exp = client
    for arm, a, log in itertools.product(("none", "frozen"), (0.1, 1.0), LOGS):
        if not (arm == "frozen" and log == "L3"):
            _run(c, exp, "m", arm, log, 0, a, seed_auc(arm, a, log, 0))
    df, _, out = report("m", uri, tmp_path / "rep", log_to_mlflow=False)
    row = df[df.arm == "frozen"].iloc[0]
    assert row.n_logs == 2 and row.n_logs_loo == 2 and row.n_logs_oracle == 2
    assert "loo: missing on L3" in row.status and "FAILED" not in row.status
    doc = json.loads((out / "report.json").read_text())
    assert doc["cells"]["frozen"]["log_status"]["oracle"]["L3"] == {"status": "missing", "detail": "never run on L3"}


# --------------------------------------------------------------------------------------------------------------------
# 2: the latest run of a config counts, whatever its status or code version


def test_a_failed_rerun_is_not_hidden_by_an_older_success(client, tmp_path, caplog, capsys):
    uri, c, exp = client
    v1, v2 = {"code_version": "v1"}, {"code_version": "v2"}
    auc = {("none", "L1"): 1.0, ("none", "L2"): 1.2, ("none", "L3"): 0.9,
           ("frozen", "L1"): 0.8, ("frozen", "L2"): 0.3, ("frozen", "L3"): 0.45}
    for (arm, log), v in auc.items():
        _run(c, exp, "r", arm, log, 0, 0.1, v, tags=v1, config=f"{arm}-{log}")
    # frozen is rerun under new code: on L2 it now fails, on L3 the rerun is still running
    _run(c, exp, "r", "frozen", "L2", 0, 0.1, None, status="FAILED", tags=v2, config="frozen-L2")
    _run(c, exp, "r", "frozen", "L3", 0, 0.1, None, status="RUNNING", tags=v2, config="frozen-L3")
    caplog.set_level(logging.WARNING)
    assert main(["r", "--tracking-uri", uri, "--out", str(tmp_path / "rep"), "--no-log"]) == 0
    console = capsys.readouterr().out
    out = tmp_path / "rep" / "r"
    doc = json.loads((out / "report.json").read_text())
    cell = doc["cells"]["frozen"]
    # only L1 is scored for frozen: the ratio is 0.8 / 1.0 over one log, not the stale 0.3 / 1.2 and 0.45 / 0.9
    assert cell["ratios"]["loo"]["per_log"] == {"L1": pytest.approx(0.8)} and cell["ratios"]["loo"]["n"] == 1
    assert cell["log_status"]["loo"]["L2"]["status"] == "failed"
    assert cell["log_status"]["loo"]["L3"]["status"] == "running"
    assert cell["runs_failed"] == 1 and cell["runs_running"] == 1 and cell["runs_finished"] == 1
    assert "1 FAILED; 1 RUNNING; 2 of them reruns of a config that had FINISHED before" in cell["status"]
    # two code versions among the counted runs: said in report.md, report.json and on the console, with the counts
    warning = "the counted runs come from 2 code versions: v1 (4 runs), v2 (2 runs)"
    assert doc["code_versions"] == {"v1": 4, "v2": 2} and doc["warnings"] == [warning]
    assert warning in (out / "report.md").read_text()
    assert [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING] == [warning]
    assert "n_logs_loo" in console and "running on L3" in console


# --------------------------------------------------------------------------------------------------------------------
# 4: censoring on both sides of the time to threshold


def test_saving_bound_and_robot_time_saved_by_hand():
    # s = 1 - t_arm / t_base per log; a censored time is a lower bound on the true one
    t_arm, ok_arm = [10.0, 20.0, 20.0, 5.0], [True, False, False, True]
    t_base, ok_base = [20.0, 30.0, 20.0, 20.0], [False, True, False, True]
    out = stats.robot_time_saved(t_arm, ok_arm, t_base, ok_base)
    used = [0, 1, 3]  # the third log: neither reached the threshold, it says nothing about a saving
    s = [1 - t_arm[i] / t_base[i] for i in used]
    assert out["mean"] == pytest.approx(sum(s) / 3) and out["n"] == 3
    assert (out["censored_arm"], out["censored_base"], out["censored_both"], out["censored"]) == (1, 1, 1, 3)
    assert out["bound"] == "undetermined"
    # true times T >= t where censored: check the direction of each bound against a later true time
    for ok_a, ok_b, expect in ((True, True, "exact"), (False, True, "upper"), (True, False, "lower")):
        assert stats.saving_bound([ok_a], [ok_b]) == expect
        shown = 1 - 10.0 / 20.0
        true = 1 - (10.0 if ok_a else 15.0) / (20.0 if ok_b else 40.0)
        if expect == "upper":
            assert shown >= true
        if expect == "lower":
            assert shown <= true
    assert stats.saving_bound([True, False], [False, True]) == "undetermined"
    assert stats.robot_time_saved([20.0], [False], [20.0], [False])["n"] == 0


def _curves():
    k = np.arange(40)
    base = 0.2 + 1.0 / (1 + 0.25 * k)
    spike = base.copy()
    spike[-1] = 3.0  # the baseline's smoothed end rises above 1.1 x its own final level: censored
    fast = 0.2 + 1.0 / (1 + 1.0 * k)
    return k, base, spike, fast


def _tt_by_hand(y, threshold, t_s):
    """Smoothed over 5 windows (centred, fewer at the ends); the first window after which it stays within 10 %;
    never: (the log's end, False)."""
    ys = [float(np.mean(y[max(0, i - 2):i + 3])) for i in range(len(y))]
    above = [j for j in range(len(ys)) if ys[j] > threshold * 1.1]
    if not above:
        return t_s[0], True
    i = above[-1] + 1
    return (t_s[i], True) if i < len(ys) else (t_s[-1], False)


def test_time_to_threshold_censored_on_either_side(client, tmp_path):
    uri, c, exp = client
    k, base, spike, fast = _curves()
    flat = np.full(40, 0.5)
    # L1: only the baseline never gets there; L2: only the arm; L3: neither
    setup = {"L1": (spike, fast), "L2": (base, flat), "L3": (spike, np.full(40, 5.0))}
    for log, (b, a) in setup.items():
        _run(c, exp, "t", "none", log, 0, 0.1, 1.0, curve=b)
        _run(c, exp, "t", "frozen", log, 0, 0.1, 0.8, curve=a)
    for log in ("L1", "L2"):  # a second sweep where only the baseline is censored
        _run(c, exp, "t2", "none", log, 0, 0.1, 1.0, curve=spike)
        _run(c, exp, "t2", "frozen", log, 0, 0.1, 0.8, curve=fast)
    t_s = (k + 1) * 0.5
    got = {}
    for log, (b, a) in setup.items():
        threshold = float(np.mean(b[-5:]))  # the baseline's final level: its last 5 windows (2.5 s)
        got[log] = _tt_by_hand(a, threshold, t_s), _tt_by_hand(b, threshold, t_s)
    assert [(ga[1], gb[1]) for ga, gb in got.values()] == [(True, False), (False, True), (False, False)]
    df, metrics, out = report("t", uri, tmp_path / "rep", log_to_mlflow=False, smooth_s=2.5)
    saved = [1 - got[log][0][0] / got[log][1][0] for log in ("L1", "L2")]
    assert metrics["transfer/robot_time_saved/frozen"] == pytest.approx(np.mean(saved))
    assert metrics["transfer/time_to_threshold_s/frozen"] == pytest.approx(np.mean([g[0][0] for g in got.values()]))
    tm = json.loads((out / "report.json").read_text())["cells"]["frozen"]["transfer_metrics"]["robot_time_saved"]
    assert (tm["censored_arm"], tm["censored_base"], tm["censored_both"], tm["n"]) == (1, 1, 1, 2)
    assert tm["bound"] == "undetermined" and tm["censored_logs"] == {"L1": "baseline", "L2": "arm", "L3": "both"}
    assert set(tm) <= set(re.findall(r'"([\w.]+)"', REPORT_JSON_KEYS))
    row = df[df.arm == "frozen"].iloc[0]
    assert row.saving_bound == "undetermined" and "undetermined" in row.sentence
    assert "neither reached it on 1 (left out of the saving, which is over 2 logs)" in row.sentence
    assert "undetermined" in (out / "report.md").read_text()
    df2, _, out2 = report("t2", uri, tmp_path / "rep", log_to_mlflow=False, smooth_s=2.5)
    row2 = df2[df2.arm == "frozen"].iloc[0]
    assert row2.saving_bound == "lower" and "a lower bound" in row2.sentence
    tm2 = json.loads((out2 / "report.json").read_text())["cells"]["frozen"]["transfer_metrics"]["robot_time_saved"]
    assert tm2["bound"] == "lower" and tm2["censored_base"] == 2 and "a lower bound" in (out2 / "report.md").read_text()
