"""The transfer experiment: the smoke pipeline end to end, arms that differ in one thing only, the real Roomba logs."""
import json
from pathlib import Path

import numpy as np
import pytest

from transfer.experiments import run
from transfer.experiments.transfer import get_advisers, question_table, real_topology, load_real
from transfer.tracking import Tracker

from conftest import ROOT

CLEMSON = ROOT.parent / "shared" / "real" / "clemson-roomba-lightbump"


def _small(tmp_path, *extra):
    return ["progress=false", f"tracking.uri=sqlite:///{tmp_path}/m.db", f"tracking.artifact_root={tmp_path}/art",
            f"transfer.cache_dir={tmp_path}/cache", *extra]


def test_smoke_experiment_end_to_end(compose, tmp_path):
    cfg = compose("experiment=smoke", *_small(tmp_path, "transfer.sim_duration_s=60", "transfer.real_max_s=60"))
    metrics = run(cfg, tmp_path / "out")
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert "transfer/auc_ratio/frozen" in summary["metrics"]
    assert np.isfinite(metrics["transfer/auc_ratio/frozen"])
    rep = Path(summary["report"])
    assert (rep / "report.md").exists() and (rep / "learning_curves.png").exists()
    # the stages are MLflow runs
    from mlflow.tracking import MlflowClient
    c = MlflowClient(f"sqlite:///{tmp_path}/m.db")
    runs = c.search_runs([e.experiment_id for e in c.search_experiments()], f"tags.sweep = '{summary['sweep']}'")
    stages = sorted(r.data.tags["stage"] for r in runs)
    assert stages == ["adviser", "real", "real", "report", "simulate"]
    assert all(r.info.status == "FINISHED" for r in runs)


def test_arms_differ_only_where_they_should(compose, tmp_path):
    over = _small(tmp_path, "transfer.sim_duration_s=30", "transfer.real_max_s=30")
    built = {}
    for arm in ("none", "frozen", "warm_start"):
        cfg = compose("experiment=create_transfer", f"adviser={arm}", *over)
        log_table, _, path = load_real(cfg)
        table, ranges = question_table(log_table, cfg.transfer.questions, cfg.transfer.features, str(path))
        advisers = get_advisers(cfg, Tracker(cfg.tracking.uri, "t", enabled=False))
        built[arm] = (real_topology(cfg, table, ranges, advisers), advisers)
    (t_none, h_none, n_none), _ = built["none"]
    (t_frz, h_frz, n_frz), adv_f = built["frozen"]
    (t_ws, h_ws, n_ws), adv_w = built["warm_start"]
    assert n_none == n_frz == n_ws  # the same real GVFs
    own = t_none.specs[-1].describe()
    assert t_ws.specs[-1].describe() == own  # warm start: same features ...
    np.testing.assert_array_equal(h_ws[-1].weights, adv_w[0].weights)  # ... weights from the adviser
    assert not h_none[-1].weights.any()
    frozen_signals = [s["name"] for s in t_frz.specs[-1].describe()["signals"]]
    own_signals = [s["name"] for s in own["signals"]]
    assert frozen_signals[: len(own_signals)] == own_signals
    assert all(s.startswith("adv0_") for s in frozen_signals[len(own_signals):])  # only the adviser outputs added
    # same learning rate and trace everywhere; the adviser layer is frozen
    for h in (h_none[-1], h_frz[-1], h_ws[-1]):
        assert np.all(h.alpha == cfg.learner.alpha) and h.trace == cfg.learner.trace
    assert np.all(h_frz[0].alpha == 0.0)
    np.testing.assert_array_equal(h_frz[0].weights, adv_f[0].weights)


@pytest.mark.skipif(not CLEMSON.exists(), reason=f"the real Roomba logs are not here ({CLEMSON})")
def test_lightbump_transfer_on_a_real_roomba_log(compose, tmp_path):
    log = CLEMSON / "LightBump_R3_wall_1.txt"
    cfg = compose("experiment=lightbump_transfer", "adviser=frozen", f"real.path={log}",
                  *_small(tmp_path, "transfer.sim_duration_s=60", "adviser.register=false", "plot.enabled=false"))
    metrics = run(cfg, tmp_path / "out")
    names = [k for k in metrics if k.startswith("nrmse/")]
    assert len(names) == 12 and all(k.split("/")[1].startswith("light_bump_") for k in names)
    assert all(np.isfinite(metrics[k]) for k in names)
    assert metrics["real/steps"] == 2943
