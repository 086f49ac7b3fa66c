"""The comparison report on small MLflow stores made here, against hand computations written as plain loops."""
import itertools
import json
import re

import numpy as np
import pytest
from scipy import stats as st

from transfer.infra.tracking import Tracker, sweep_tag
from transfer.report import report, stats

ALPHAS = (0.1, 0.3, 1.0)
LOGS = ("L1", "L2", "L3")


def _log_run(tr, arm, log, seed, alpha, auc, role="real", jump=None, curve=None, status_fail=False, sweep="s1",
             learner="fixed", extra=None):
    tags = {"stage": "real", "setting": "lb", "arm": arm, "seed": str(seed), "real_log": log, "log_role": role,
            "sweep": sweep, sweep_tag(sweep): "1",
            "config_hash": f"{arm}-{log}-{seed}-{alpha}-{role}-{learner}"}
    with tr.run(f"{arm}-{log}-{seed}-{alpha}", tags) as run:
        run.log_params({"learner.alpha": alpha, "learner.lam": 0.9, "learner.step_size": learner})
        run.log_metrics({"auc_nrmse/g1": auc * 0.9, "auc_nrmse/g2": auc * 1.1, "nrmse/g1": auc / 2, "nrmse/g2": auc / 2,
                         "jumpstart_nrmse/g1": jump if jump is not None else 2 * auc, "real/dt_s": 0.5,
                         **(extra or {})})
        if curve is not None:
            run.log_points(("curve/nrmse_mean", y, s) for s, y in enumerate(curve))
        if status_fail:
            raise RuntimeError("boom")


@pytest.fixture
def new_store(tmp_path):
    """A new store (conftest starts it from the session's empty store)."""
    def make(experiment="lb"):
        uri = f"sqlite:///{tmp_path}/m.db"
        return uri, Tracker(uri, experiment, str(tmp_path / "art"))
    return make


@pytest.fixture
def store(new_store):
    """2 arms x 3 alphas x 3 real logs x 5 seeds; the seeds vary nothing (as in lightbump_transfer's `none`)."""
    uri, tr = new_store()
    rng = np.random.default_rng(0)
    auc = {(arm, a, log): rng.uniform(0.3, 1.0) for arm in ("none", "frozen") for a in ALPHAS for log in LOGS}
    for (arm, a, log), v in auc.items():
        for seed in range(5):
            _log_run(tr, arm, log, seed, a, v)
    return uri, tr, auc


def _loo_by_hand(auc, arm, log):
    best, best_mean = None, np.inf
    for a in ALPHAS:
        m = np.mean([auc[(arm, a, other)] for other in LOGS if other != log])
        if m < best_mean:
            best, best_mean = a, m
    return best


def test_loo_ratio_and_interval_are_over_logs_not_log_seed_pairs(store, tmp_path):
    uri, tr, auc = store
    df, metrics, out = report("s1", uri, tmp_path / "reports")
    ratios = []
    for log in LOGS:
        a_f, a_n = _loo_by_hand(auc, "frozen", log), _loo_by_hand(auc, "none", log)
        ratios.append(auc[("frozen", a_f, log)] / auc[("none", a_n, log)])
    m = np.mean(ratios)
    half = st.t.ppf(0.975, 2) * np.std(ratios, ddof=1) / np.sqrt(3)  # 3 logs: df = 2
    row = df[df.arm == "frozen"].iloc[0]
    assert row.n_logs == 3 and row.n_seeds == 5 and not row.seeds_vary
    assert row.auc_ratio_loo == pytest.approx(m)
    assert (row.auc_ratio_loo_ci_low, row.auc_ratio_loo_ci_high) == pytest.approx((m - half, m + half))
    # counting the 15 (log, seed) pairs as replicates would give a far narrower interval: this must not be it
    pairs = np.repeat(ratios, 5)
    half_pairs = st.t.ppf(0.975, 14) * np.std(pairs, ddof=1) / np.sqrt(15)
    assert row.auc_ratio_loo_ci_high - row.auc_ratio_loo_ci_low > 2 * half_pairs * 1.5
    assert metrics["transfer/auc_ratio_loo/frozen"] == pytest.approx(m)
    assert metrics["transfer/auc_ratio_loo_ci_low/frozen"] == pytest.approx(m - half)
    assert metrics["transfer/auc_ratio/frozen"] == pytest.approx(m)  # the headline is LOO
    # oracle: best on the scored log itself
    oracle = np.mean([min(auc[("frozen", a, log)] for a in ALPHAS) / min(auc[("none", a, log)] for a in ALPHAS)
                      for log in LOGS])
    assert metrics["transfer/auc_ratio_oracle/frozen"] == pytest.approx(oracle)
    assert "transfer/auc_ratio_sim/frozen" not in metrics  # no simulated sessions: the rule cannot choose
    # the transfer metrics: jumpstart = baseline's early NRMSE - the arm's (here 2 x AUC), paired per log
    jump = np.mean([2 * (auc[("none", _loo_by_hand(auc, "none", log), log)]
                         - auc[("frozen", _loo_by_hand(auc, "frozen", log), log)]) for log in LOGS])
    assert metrics["transfer/jumpstart/frozen"] == pytest.approx(jump)
    # report.json
    doc = json.loads((out / "report.json").read_text())
    cell = doc["cells"]["frozen"]
    assert doc["swept"] == ["learner.alpha"] and cell["n_logs"] == 3 and cell["n_seeds"] == 5
    assert cell["selected"]["loo"] == {log: {"learner.alpha": _loo_by_hand(auc, "frozen", log)} for log in LOGS}
    assert cell["ratios"]["loo"]["mean"] == pytest.approx(m) and cell["ratios"]["loo"]["n"] == 3
    by_alpha = {p["learner.alpha"]: p for p in cell["per_log"]["L2"]}
    assert by_alpha[0.3]["auc"] == pytest.approx(auc[("frozen", 0.3, "L2")])
    assert by_alpha[0.3]["ratio"] == pytest.approx(auc[("frozen", 0.3, "L2")] / auc[("none", 0.3, "L2")])
    assert {"jumpstart", "asymptotic", "total", "transfer_ratio"} <= set(cell["transfer_metrics"])
    md = (out / "report.md").read_text()
    assert "Seeds vary nothing here" in md and "At each arm's best value" in md
    assert (out / "sensitivity.png").exists() and (out / "auc_ratios.png").exists()
    # the summary run
    from mlflow.tracking import MlflowClient
    c = MlflowClient(uri)
    rep = c.search_runs([c.get_experiment_by_name("lb/reports").experiment_id], "tags.stage = 'report'")
    assert len(rep) == 1 and rep[0].data.metrics["transfer/auc_ratio_loo/frozen"] == pytest.approx(m)


def test_sim_selection_and_failed_runs(store, tmp_path):
    """A failed seed of the configuration LOO selects for frozen on L1: (frozen, L1) is failed, not scored on the
    other four seeds, and that configuration is no candidate for L2 and L3 (it is incomplete on L1)."""
    uri, tr, auc = store
    sim_auc = {(arm, a, log): 0.5 + 0.1 * i for arm in ("none", "frozen")
               for i, (a, log) in enumerate(itertools.product(reversed(ALPHAS), ("S1", "S2")))}
    for (arm, a, log), v in sim_auc.items():
        _log_run(tr, arm, log, 0, a, v * (0.8 if arm == "frozen" else 1.0), role="sim")
    a_bad = _loo_by_hand(auc, "frozen", "L1")
    with pytest.raises(RuntimeError):
        _log_run(tr, "frozen", "L1", 9, a_bad, 0.5, status_fail=True)
    df, metrics, out = report("s1", uri, tmp_path / "reports", log_to_mlflow=False)
    # sim rule: the alpha with the lowest mean over the simulated logs (here the largest alpha, by construction);
    # frozen is scored at it on L1 unless it is a_bad there
    a_sim = 1.0
    sim_logs = [log for log in LOGS if not (a_sim == a_bad and log == "L1")]
    expect = np.mean([auc[("frozen", a_sim, log)] / auc[("none", a_sim, log)] for log in sim_logs])
    assert metrics["transfer/auc_ratio_sim/frozen"] == pytest.approx(expect)
    # loo by hand: a_bad is no candidate wherever L1 is one of the other logs; L1 itself is failed
    ratios = []
    for log in ("L2", "L3"):
        best, best_m = None, np.inf
        for a in ALPHAS:
            if a == a_bad:
                continue
            m = np.mean([auc[("frozen", a, o)] for o in LOGS if o != log])
            if m < best_m:
                best, best_m = a, m
        ratios.append(auc[("frozen", best, log)] / auc[("none", _loo_by_hand(auc, "none", log), log)])
    row = df[df.arm == "frozen"].iloc[0]
    assert row.auc_ratio_loo == pytest.approx(np.mean(ratios)) and row.n_logs_loo == 2
    assert row.runs_failed == 1 and row.status.startswith("1 FAILED; loo: failed on L1")
    assert row.n_logs == 3  # sim logs are not scored
    doc = json.loads((out / "report.json").read_text())
    assert set(doc["cells"]["frozen"]["selected"]["sim"]) == set(LOGS)
    assert doc["cells"]["frozen"]["log_status"]["loo"]["L1"]["status"] == "failed"


def test_time_to_threshold_and_robot_time_saved(new_store, tmp_path):
    uri, tr = new_store()
    k = np.arange(40)
    base = 0.2 + 1.0 / (1 + 0.25 * k)
    fast = 0.2 + 1.0 / (1 + 1.0 * k)
    for log in ("L1", "L2"):
        _log_run(tr, "none", log, 0, 0.1, 1.0, curve=base)
        _log_run(tr, "frozen", log, 0, 0.1, 0.8, curve=fast)
    # windows of 0.5 s; smoothed over 2.5 s = 5 windows; the baseline's final level: its last 5 windows
    df, metrics, out = report("s1", uri, tmp_path / "reports", log_to_mlflow=False, smooth_s=2.5)
    threshold = np.mean(base[-5:])
    t_s = (k + 1) * 0.5

    def by_hand(y):  # smoothed over 5 windows, the first window after which it stays within 10 %
        ys = np.array([y[max(0, i - 2):i + 3].mean() for i in range(len(y))])
        i = max(j for j in range(len(ys)) if ys[j] > threshold * 1.1) + 1
        return t_s[i]

    assert metrics["transfer/time_to_threshold_s/frozen"] == pytest.approx(by_hand(fast))
    assert metrics["transfer/robot_time_saved/frozen"] == pytest.approx(1 - by_hand(fast) / by_hand(base))
    row = df[df.arm == "frozen"].iloc[0]
    assert "frozen reaches the from-scratch final error after" in row.sentence and "2 logs" in row.sentence


def test_time_to_threshold_censored():
    t, ok = stats.time_to_threshold(np.arange(1, 6), np.array([5.0, 4, 3, 3, 3]), threshold=1.0, smooth_s=3)
    assert (t, ok) == (5.0, False)
    t, ok = stats.time_to_threshold(np.arange(1, 6), np.array([0.5, 0.5, 0.5, 0.5, 0.5]), threshold=1.0, smooth_s=1)
    assert (t, ok) == (1.0, True)


def test_report_separates_sim_domains_of_a_gap_sweep(new_store, tmp_path):
    uri, tr = new_store("gap")
    for log in ("x", "y"):
        for arm, dom, auc in (("none", "nominal", 1.0), ("none", "reality", 1.0), ("frozen", "nominal", 0.9),
                              ("frozen", "reality", 0.6)):
            tags = {"stage": "real", "setting": "s", "arm": arm, "seed": "0", "real_log": log,
                    "sim_domain": "" if arm == "none" else dom, "config_hash": f"{arm}{dom}{log}"}
            with tr.run(f"{arm}-{dom}-{log}", tags) as run:
                run.log_metrics({"auc_nrmse/g": auc * (1.1 if log == "y" else 1.0), "nrmse/g": auc})
                if arm != "none":  # the adviser of each domain, as wrong as its ratio says
                    run.log_metrics({"adviser/zero_shot_nrmse": 2 * auc + (0.1 if log == "y" else 0.0)})
    df, metrics, _ = report("gap", uri, tmp_path / "rep", log_to_mlflow=False)
    assert sorted(df.sim_domain) == ["", "nominal", "reality"]  # one baseline cell, one cell per domain
    assert metrics["transfer/auc_ratio/frozen/nominal"] == pytest.approx(0.9)
    assert metrics["transfer/auc_ratio/frozen/reality"] == pytest.approx(0.6)
    # the zero-shot error per arm and sim domain, named as the ratio is: the mean over the logs x and y
    assert metrics["transfer/zero_shot_nrmse/frozen/nominal"] == pytest.approx(np.mean([1.8, 1.9]))
    assert metrics["transfer/zero_shot_nrmse/frozen/reality"] == pytest.approx(np.mean([1.2, 1.3]))
    assert not any(k.startswith("transfer/zero_shot_nrmse/none") for k in metrics)  # no adviser: no number


def _zero_shot(arm, alpha, log, seed):
    """A zero-shot error that differs per seed, per log and (unlike the real one) per alpha: taking it from runs at
    another alpha than the selected one, or averaging (log, seed) pairs, gives other numbers."""
    return 0.5 + 0.1 * LOGS.index(log) + 0.01 * seed + 0.3 * ALPHAS.index(alpha) + (0.2 if arm == "bank" else 0.0)


@pytest.fixture
def adviser_store(new_store):
    """none, frozen and bank x 3 alphas x 3 real logs x 2 seeds, with the advisers' diagnostics logged; frozen lacks
    its TD error on one seed of L3, bank its settle time on every seed of L2."""
    uri, tr = new_store()
    rng = np.random.default_rng(1)
    auc = {(arm, a, log): rng.uniform(0.3, 1.0) for arm in ("none", "frozen", "bank") for a in ALPHAS for log in LOGS}
    logged = {}
    for (arm, a, log), v in auc.items():
        for seed in (0, 1):
            extra = {}
            if arm != "none":
                extra = {"adviser/zero_shot_nrmse": _zero_shot(arm, a, log, seed),
                         "adviser/td_error_5s": 0.1 * _zero_shot(arm, a, log, seed)}
                if arm == "frozen" and log == "L3" and seed == 1:
                    del extra["adviser/td_error_5s"]
                if arm == "bank" and log != "L2":
                    extra["bank/settle_s"] = 10.0 * (1 + LOGS.index(log)) + seed + a
            logged[(arm, a, log, seed)] = extra
            _log_run(tr, arm, log, seed, a, v, extra=extra)
    return uri, auc, logged


def test_zero_shot_diagnostics_per_cell_at_the_selected_values(adviser_store, tmp_path):
    uri, auc, logged = adviser_store

    def by_hand(arm, metric, logs=LOGS):
        """The plain mean over logs of the seed mean at the LOO-selected alpha of each log."""
        per_log = []
        for log in logs:
            a = _loo_by_hand(auc, arm, log)
            per_log.append(np.mean([logged[(arm, a, log, seed)][metric] for seed in (0, 1)]))
        return np.mean(per_log)

    df, metrics, out = report("s1", uri, tmp_path / "reports")
    frozen, bank = df[df.arm == "frozen"].iloc[0], df[df.arm == "bank"].iloc[0]
    assert frozen.zero_shot_nrmse == pytest.approx(by_hand("frozen", "adviser/zero_shot_nrmse"))
    assert bank.zero_shot_nrmse == pytest.approx(by_hand("bank", "adviser/zero_shot_nrmse"))
    assert metrics["transfer/zero_shot_nrmse/frozen"] == pytest.approx(by_hand("frozen", "adviser/zero_shot_nrmse"))
    # frozen's TD error is missing on a seed of L3: L3 has none (not the other seed's, not 0), the mean is over L1, L2
    assert frozen.td_error_5s == pytest.approx(by_hand("frozen", "adviser/td_error_5s", ("L1", "L2")))
    assert frozen.n_logs_td_error_5s == 2 and frozen.n_logs_zero_shot_nrmse == 3
    assert bank.bank_settle_s == pytest.approx(by_hand("bank", "bank/settle_s", ("L1", "L3")))
    assert metrics["transfer/bank_settle_s/bank"] == pytest.approx(bank.bank_settle_s)
    assert "transfer/bank_settle_s/frozen" not in metrics and np.isnan(frozen.bank_settle_s)  # not a bank
    assert not any(k.startswith("transfer/zero_shot_nrmse/none") for k in metrics)
    # report.md: the headline's columns, with the logs they cover where fewer than the cell's
    md = (out / "report.md").read_text()
    assert md.index("## The answer") < md.index("## The comparison")
    comparison = md[md.index("## The comparison"):]
    head = next(line for line in comparison.splitlines() if line.startswith("| arm |"))
    cols = [c.strip() for c in head.strip("|").split("|")]
    assert {"zero-shot", "TD err 5 s", "settle s"} <= set(cols)
    row = next(line for line in comparison.splitlines() if line.startswith("| frozen |"))
    cell = dict(zip(cols, [c.strip() for c in row.strip("|").split("|")]))
    assert cell["zero-shot"] == f"{by_hand('frozen', 'adviser/zero_shot_nrmse'):.3f}"
    assert cell["TD err 5 s"] == f"{by_hand('frozen', 'adviser/td_error_5s', ('L1', 'L2')):.3f} (2 of 3 logs)"
    assert cell["settle s"] == ""
    assert "zero_shot_vs_ratio.png" in md
    # zero_shot.csv: one row per (cell, log); the missing value is missing, and says on how many runs
    import pandas as pd
    zs = pd.read_csv(out / "zero_shot.csv")
    assert len(zs) == 6 and set(zs.key) == {"frozen", "bank"}
    l3 = zs[(zs.key == "frozen") & (zs.real_log == "L3")].iloc[0]
    assert np.isnan(l3.td_error_5s) and l3.missing == "td_error_5s on 1 of 2 runs"
    a = _loo_by_hand(auc, "frozen", "L3")
    assert l3["learner.alpha"] == a and l3.zero_shot_nrmse == pytest.approx(
        np.mean([_zero_shot("frozen", a, "L3", s) for s in (0, 1)]))
    assert l3.auc_ratio_loo == pytest.approx(auc[("frozen", a, "L3")] / auc[("none", _loo_by_hand(auc, "none", "L3"),
                                                                                "L3")])
    # report.json
    doc = json.loads((out / "report.json").read_text())
    z = doc["cells"]["bank"]["zero_shot"]
    assert z["n_logs"] == {"zero_shot_nrmse": 3, "td_error_5s": 3, "bank_settle_s": 2} and z["of_logs"] == 3
    assert z["per_log"]["L2"]["bank_settle_s"] is None and "zero_shot" not in doc["cells"]["none"]
    assert doc["diagnostics"]["td_error_5s"] == "adviser/td_error_5s"
    from transfer.report import REPORT_JSON_KEYS
    documented = set(re.findall(r'"([\w.]+)"', REPORT_JSON_KEYS))
    assert {"zero_shot", "diagnostics"} <= documented and set(z) <= documented
    assert set(doc["diagnostics"]) <= documented and set(z["per_log"]["L1"]) <= documented | {"learner.alpha"}
    # the figure and the summary run
    assert (out / "zero_shot_vs_ratio.png").stat().st_size > 1000
    from mlflow.tracking import MlflowClient
    c = MlflowClient(uri)
    (rep,) = c.search_runs([c.get_experiment_by_name("lb/reports").experiment_id], "tags.stage = 'report'")
    assert rep.data.metrics["transfer/zero_shot_nrmse/bank"] == pytest.approx(by_hand("bank",
                                                                                      "adviser/zero_shot_nrmse"))
    assert "report/zero_shot_vs_ratio.png" in {a.path for a in c.list_artifacts(rep.info.run_id, "report")}


def test_a_later_config_at_the_same_point_supersedes_instead_of_pooling(store, tmp_path):
    """A sweep rerun after a default changed (a new config hash at every point of one arm): at each (cell, log, seed,
    alpha) only the latest run counts -- pooling the two as if seeds would report neither -- and the report says how
    many were superseded and which logged params differ."""
    uri, tr, auc = store
    new = dict(auc)
    for a in ALPHAS:
        for log in LOGS:
            new[("frozen", a, log)] = auc[("frozen", a, log)] * (0.5 if log == "L2" else 1.0)
            for seed in range(5):
                tags = {"stage": "real", "setting": "lb", "arm": "frozen", "seed": str(seed), "real_log": log,
                        "log_role": "real", "sweep": "s1", sweep_tag("s1"): "1",
                        "config_hash": f"frozen-v2-{log}-{seed}-{a}"}
                with tr.run(f"frozen-v2-{log}-{seed}-{a}", tags) as run:
                    run.log_params({"learner.alpha": a, "learner.lam": 0.9, "learner.step_size": "fixed",
                                    "adviser.mix": "adaptive"})
                    v = new[("frozen", a, log)]
                    run.log_metrics({"auc_nrmse/g1": v * 0.9, "auc_nrmse/g2": v * 1.1, "nrmse/g1": v / 2,
                                     "nrmse/g2": v / 2, "jumpstart_nrmse/g1": 2 * v, "real/dt_s": 0.5})
    df, metrics, out = report("s1", uri, tmp_path / "reports")
    ratios = [new[("frozen", _loo_by_hand(new, "frozen", log), log)] / new[("none", _loo_by_hand(new, "none", log), log)]
              for log in LOGS]
    row = df[df.arm == "frozen"].iloc[0]
    assert row.n_seeds == 5 and row.auc_ratio_loo == pytest.approx(np.mean(ratios))
    doc = json.loads((out / "report.json").read_text())
    w = [x for x in doc["warnings"] if "superseded" in x]
    assert len(w) == 1 and w[0].startswith("45 runs were superseded") and "adviser.mix" in w[0]
    assert "45 runs were superseded" in (out / "report.md").read_text()


def test_answer_ends_on_the_loo_row_its_interval_and_worst_log(store, tmp_path, capsys):
    """``--answer``: the from-scratch row, then one row per arm with the LOO ratio, its t-interval over logs and the
    log with the largest ratio, all recomputed here by plain loops; the sentence, the figure, report.json's answer;
    and the dashboard tag on exactly the runs scored at each log's LOO step size."""
    from mlflow.tracking import MlflowClient

    from transfer.infra.dashboard import scored_tag
    from transfer.report.cli import main

    uri, tr, auc = store
    assert main(["s1", "--tracking-uri", uri, "--out", str(tmp_path / "reports"), "--answer", "--kind", "real",
                 "--title", "a test"]) == 0
    out = capsys.readouterr().out.splitlines()
    ratios = {log: auc[("frozen", _loo_by_hand(auc, "frozen", log), log)] /
              auc[("none", _loo_by_hand(auc, "none", log), log)] for log in LOGS}
    m = np.mean(list(ratios.values()))
    half = st.t.ppf(0.975, 2) * np.std(list(ratios.values()), ddof=1) / np.sqrt(3)
    worst = max(ratios, key=ratios.get)
    head = next(i for i, line in enumerate(out) if line.startswith("arm "))
    assert out[head + 1].startswith("none (from scratch)")
    row = out[head + 2].split()
    assert row[0] == "frozen" and row[1] == f"{m:.3f}"
    assert f"[{m - half:.3f}, {m + half:.3f}]" in out[head + 2]
    assert out[head + 2].rstrip().endswith(f"{ratios[worst]:.3f} {worst}")
    sentence = out[head + 3]
    assert sentence.startswith("Below 1 an arm learns faster") and "3 real logs" in sentence
    if m + half < 1:
        assert "below 1 with 95 % confidence" in sentence
    elif m - half > 1:
        assert "slower" in sentence
    else:
        assert "cannot be told from learning from scratch" in sentence
    assert out[-2].startswith("figure: ") and out[-1].startswith("report: ")
    rep = tmp_path / "reports" / "s1"
    assert (rep / "ratios_per_log.png").exists()
    doc = json.loads((rep / "report.json").read_text())
    (a,) = doc["answer"]["rows"]
    assert a["cell"] == "frozen" and a["worst_log"] == worst and a["worst_ratio"] == pytest.approx(ratios[worst])
    assert doc["title"] == "a test" and doc["target"] == "s1"
    assert (rep / "report.md").read_text().startswith("# a test\n")
    # the tag: per arm and log, the 5 seeds' runs at that log's LOO alpha, and nothing else
    c = MlflowClient(uri)
    tagged = c.search_runs([c.get_experiment_by_name("lb").experiment_id], f"tags.`{scored_tag('s1')}` = '1'")
    got = sorted((r.data.tags["arm"], r.data.tags["real_log"], float(r.data.params["learner.alpha"]))
                 for r in tagged)
    want = sorted((arm, log, _loo_by_hand(auc, arm, log)) for arm in ("none", "frozen") for log in LOGS
                  for _ in range(5))
    assert got == want
