"""The comparison report on a small MLflow store made here, against a hand computation."""
import numpy as np
import pytest
from scipy import stats

from transfer.report import report
from transfer.tracking import Tracker


def test_report_pairs_arms_with_baseline(tmp_path):
    uri = f"sqlite:///{tmp_path}/m.db"
    tr = Tracker(uri, "create_transfer", str(tmp_path / "art"))
    auc = {}
    rng = np.random.default_rng(0)
    for log in ("a", "b"):
        for seed in range(3):
            base = rng.uniform(0.5, 1.0, 2)
            for arm, factor in (("none", 1.0), ("frozen", rng.uniform(0.5, 0.9))):
                vals = base * factor
                auc[(arm, log, seed)] = vals.mean()
                tags = {"stage": "real", "setting": "create_transfer", "arm": arm, "seed": str(seed),
                        "real_log": log, "sweep": "s1"}
                with tr.run(f"{arm}-{log}-{seed}", tags):
                    tr.log_metrics({"auc_nrmse/g1": vals[0], "auc_nrmse/g2": vals[1], "nrmse/g1": vals[0] / 2,
                                    "nrmse/g2": vals[1] / 2})
                    tr.log_points([("curve/nrmse/g1", 1.0 / (k + 1), k * 10) for k in range(5)]
                                  + [("curve/nrmse/g2", 2.0 / (k + 1), k * 10) for k in range(5)])
    # a crashed job: shown as failed, not averaged in
    with pytest.raises(RuntimeError):
        with tr.run("frozen-crash", {"stage": "real", "setting": "create_transfer", "arm": "frozen", "seed": "9",
                                     "real_log": "a", "sweep": "s1"}):
            raise RuntimeError("boom")
    from mlflow.tracking import MlflowClient
    crashed = MlflowClient(uri).search_runs([tr.experiment_id], "tags.seed = '9'")[0]
    assert crashed.info.status == "FAILED"
    tb = MlflowClient(uri).download_artifacts(crashed.info.run_id, "traceback.txt", str(tmp_path))
    assert "RuntimeError: boom" in open(tb).read()
    df, metrics, out = report("create_transfer", uri, tmp_path / "reports")
    ratios = [auc[("frozen", l, s)] / auc[("none", l, s)] for l in "ab" for s in range(3)]
    m = np.mean(ratios)
    half = stats.t.ppf(0.975, 5) * np.std(ratios, ddof=1) / np.sqrt(6)
    row = df[df.arm == "frozen"].iloc[0]
    assert row.pairs == 6 and row.runs_finished == 6 and row.runs_failed == 1 and row.status == "1 FAILED"
    assert row.auc_ratio == pytest.approx(m)
    assert metrics["transfer/auc_ratio/frozen"] == pytest.approx(m)
    assert metrics["transfer/auc_ratio_ci_low/frozen"] == pytest.approx(m - half)
    assert metrics["transfer/auc_ratio_ci_high/frozen"] == pytest.approx(m + half)
    main, per_log = (out / "report.md").read_text().split("Per real log")
    assert main.count("| create_transfer |") == 2 and per_log.count("| create_transfer | frozen |") == 2
    pl = df.attrs["per_log"]
    got = pl[(pl.arm == "frozen") & (pl.real_log == "a")].auc_ratio.iloc[0]
    assert got == pytest.approx(np.mean([auc[("frozen", "a", s)] / auc[("none", "a", s)] for s in range(3)]))
    assert (out / "learning_curves.png").exists() and (out / "auc_ratios.png").exists()
    # the summary run is in the store, tagged stage=report
    from mlflow.tracking import MlflowClient
    c = MlflowClient(uri)
    rep = c.search_runs([c.get_experiment_by_name("create_transfer").experiment_id], "tags.stage = 'report'")
    assert len(rep) == 1 and rep[0].data.metrics["transfer/auc_ratio/frozen"] == pytest.approx(m)
    # the same by sweep id
    df2, _, _ = report("s1", uri, tmp_path / "reports", log_to_mlflow=False)
    assert df2[df2.arm == "frozen"].iloc[0].auc_ratio == pytest.approx(m)


def test_report_separates_sim_domains_of_a_gap_sweep(tmp_path):
    uri = f"sqlite:///{tmp_path}/m.db"
    tr = Tracker(uri, "gap", str(tmp_path / "art"))
    for seed in range(2):
        for arm, dom, auc in (("none", "nominal", 1.0), ("none", "reality", 1.0), ("frozen", "nominal", 0.9),
                              ("frozen", "reality", 0.6)):
            tags = {"stage": "real", "setting": "s", "arm": arm, "seed": str(seed), "real_log": "x",
                    "sim_domain": "" if arm == "none" else dom}
            with tr.run(f"{arm}-{dom}-{seed}", tags):
                tr.log_metrics({"auc_nrmse/g": auc * (1 + 0.1 * seed), "nrmse/g": auc})
    df, metrics, _ = report("gap", uri, tmp_path / "rep", log_to_mlflow=False)
    assert sorted(df.sim_domain) == ["", "nominal", "reality"]  # one baseline cell, one cell per domain
    assert metrics["transfer/auc_ratio/frozen/nominal"] == pytest.approx(0.9)
    assert metrics["transfer/auc_ratio/frozen/reality"] == pytest.approx(0.6)
