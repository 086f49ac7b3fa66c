"""End to end: the real config tree, shrunk, run in-process; config errors; multirun with both launchers."""
import json
import os
import subprocess
import sys

import pytest
from conftest import ROOT
from hydra.errors import ConfigCompositionException

from transfer.experiments import run


def test_pulses_boosting_end_to_end(compose, tmp_path):
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    cfg = compose("experiment=pulses_boosting", "pulses.steps=4000", "progress=false", f"tracking.uri={uri}",
                  f"tracking.artifact_root={tmp_path}/artifacts", "evaluation.checkpoints=[1000]")
    metrics = run(cfg, tmp_path / "out")
    strong, weak = metrics["nrmse/strong_s3_4"], metrics["nrmse/weak_s3_4"]
    assert strong < 0.5 * weak, (strong, weak)  # the boosting of Fig. 5, measured against the weak reference
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["experiment"] == "pulses_boosting"
    assert set(summary["metrics"]) >= {"nrmse/strong_s3_4", "auc_nrmse/strong_s3_4", "nrmse/primary_s2_10"}
    assert (tmp_path / "out" / "pulses_boosting_predictions.png").stat().st_size > 10_000

    from mlflow.tracking import MlflowClient
    client = MlflowClient(tracking_uri=uri)
    r = client.get_run(summary["mlflow_run_id"])
    assert r.info.status == "FINISHED" and r.info.run_name == "pulses_boosting·s0"
    assert r.data.metrics["nrmse/strong_s3_4"] == pytest.approx(strong)
    assert r.data.params["learner.trace"] == "accumulating"
    curve = client.get_metric_history(r.info.run_id, "curve/nrmse/strong_s3_4")
    assert len(curve) == 4000 // cfg.evaluation.window  # every point of the learning curve
    names = {a.path for a in client.list_artifacts(r.info.run_id)}
    assert {"pulses_boosting_predictions.png", "predictions.parquet", "config.yaml", "summary.json"} <= names


def test_unknown_key_and_wrong_type_fail_at_start_up(compose):
    with pytest.raises(ConfigCompositionException, match="learner.lamda"):
        compose("learner.lamda=0.5")
    with pytest.raises(ConfigCompositionException, match="pulses.steps"):
        compose("pulses.steps=many")


def test_bad_timescale_stops_before_learning(compose, tmp_path):
    cfg = compose("tracking=none", "progress=false", "pulses.steps=500",
                  "topology.layers.0.groups.0.timescales=[2,0.5]")
    from gvf.topology import TopologyError
    with pytest.raises(TopologyError, match="layer 'primary_s1' group 'primary_s1': timescale 0.5 steps is < 1 step"):
        run(cfg, tmp_path)
    assert not (tmp_path / "summary.json").exists()


@pytest.mark.parametrize("launcher", [pytest.param("basic", marks=pytest.mark.slow),  # 17 s; make run uses joblib
                                      "joblib"])
def test_multirun_sweep(launcher, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "transfer.app", "-m", "experiment=pulses_stochastic", "seed=0,1",
           "pulses.steps=1500", "progress=false", "plot.enabled=false", f"tracking.uri=sqlite:///{tmp_path}/m.db",
           f"tracking.artifact_root={tmp_path}/art", f"hydra.sweep.dir={tmp_path}/sweep",
           f"hydra/launcher={launcher}"]
    if launcher == "joblib":
        cmd.append("hydra.launcher.n_jobs=2")
    p = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    summaries = [json.loads((tmp_path / "sweep" / str(i) / "summary.json").read_text()) for i in (0, 1)]
    assert all(s["experiment"] == "pulses_stochastic" for s in summaries)
    # different seeds, different random pulse trains, different results
    assert summaries[0]["metrics"]["nrmse/strong_s3_4"] != summaries[1]["metrics"]["nrmse/strong_s3_4"]
    from mlflow.tracking import MlflowClient
    runs = MlflowClient(tracking_uri=f"sqlite:///{tmp_path}/m.db").search_runs(
        [MlflowClient(tracking_uri=f"sqlite:///{tmp_path}/m.db").get_experiment_by_name("pulses_stochastic").experiment_id])
    # named by what the sweep varies: only the seed (pulses.steps, plot.enabled ... are the same in every job)
    assert sorted(r.info.run_name for r in runs) == ["pulses_stochastic·s0", "pulses_stochastic·s1"]
    assert all(r.info.status == "FINISHED" for r in runs)
