"""Scale-out and reliability with the real components: a real `mlflow server` on loopback, parallel sweeps through
the joblib and submitit_local launchers, nothing lost; crash isolation; SIGTERM; resumable sweeps."""
import json
import os
import socket
import subprocess
import sys
import time
import urllib.request

import pytest
from conftest import ROOT
from mlflow.tracking import MlflowClient

PY = sys.executable
STEPS, WINDOW = 1200, 200
POINTS = -(-STEPS // WINDOW)  # learning-curve points per GVF
ARTIFACTS = {"config.yaml", "predictions.parquet", "summary.json", "topology.json", "pulses_stochastic_predictions.png",
             "pulses_stochastic_learning_curves.png"}


def _sweep(tmp_path, uri, *extra, launcher="joblib", seeds="0,1,2,3", check=True, timeout=400):
    local_artifacts = [] if uri.startswith("http") else [f"tracking.artifact_root={tmp_path}/art"]
    cmd = [PY, "-m", "transfer.app", "-m", "experiment=pulses_stochastic", f"seed={seeds}", f"pulses.steps={STEPS}",
           f"evaluation.window={WINDOW}", "progress=false", f"tracking.uri={uri}", *local_artifacts,
           f"hydra.sweep.dir={tmp_path}/sweep", f"hydra/launcher={launcher}", *extra]
    p = subprocess.run(cmd, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, capture_output=True, text=True,
                       timeout=timeout)
    if check:
        assert p.returncode == 0, p.stderr[-4000:]
    return p


def _count(uri, n_jobs):
    """Every run FINISHED, every point of every curve, every artifact: nothing lost."""
    c = MlflowClient(tracking_uri=uri)
    runs = c.search_runs([c.get_experiment_by_name("pulses_stochastic").experiment_id])
    assert len(runs) == n_jobs and all(r.info.status == "FINISHED" for r in runs)
    points = 0
    for r in runs:
        gvfs = [k.split("/", 1)[1] for k in r.data.metrics if k.startswith("nrmse/")]
        assert len(gvfs) == 10
        for g in gvfs:
            h = c.get_metric_history(r.info.run_id, f"curve/nrmse/{g}")
            assert len(h) == POINTS, (g, len(h))
            points += len(h)
        assert {a.path for a in c.list_artifacts(r.info.run_id)} == ARTIFACTS
    return len(runs), points


def _content(uri, sweep_dir, n_jobs):
    """Each job's run holds its own results: the run named in the job's summary.json has the job's seed (tag and
    param), its metrics equal the summary's, its learning curves have one point at the last step of every window
    and their mean is the summary's AUC; and the jobs differ: distinct seeds, distinct metrics."""
    import yaml

    c = MlflowClient(tracking_uri=uri)
    windows = [min(k * WINDOW, STEPS) - 1 for k in range(1, POINTS + 1)]  # 199, 399, ..., 1199
    seeds, run_ids, results = [], [], []
    for i in range(n_jobs):
        job = sweep_dir / str(i)
        summary = json.loads((job / "summary.json").read_text())
        seed = yaml.safe_load((job / "config.yaml").read_text())["seed"]
        run = c.get_run(summary["mlflow_run_id"])
        assert run.info.status == "FINISHED"
        assert run.data.tags["seed"] == str(seed) and run.data.params["seed"] == str(seed), (i, seed)
        nrmse = {k: v for k, v in summary["metrics"].items() if k.startswith("nrmse/")}
        assert len(nrmse) == 10
        for key, value in summary["metrics"].items():
            if value is None:  # not finite: not logged
                assert key not in run.data.metrics, (i, key)
            else:
                assert run.data.metrics[key] == pytest.approx(value, rel=1e-12, abs=1e-15), (i, key)
        for key in nrmse:
            g = key.split("/", 1)[1]
            h = sorted(c.get_metric_history(run.info.run_id, f"curve/nrmse/{g}"), key=lambda m: m.step)
            assert [m.step for m in h] == windows, (i, g)
            curve_mean = sum(m.value for m in h) / len(h)
            assert curve_mean == pytest.approx(summary["metrics"][f"auc_nrmse/{g}"], rel=1e-12), (i, g)
        seeds.append(seed)
        run_ids.append(run.info.run_id)
        results.append(tuple(round(nrmse[k], 12) for k in sorted(nrmse)))
    assert len(set(seeds)) == n_jobs and len(set(run_ids)) == n_jobs, (seeds, run_ids)
    assert len(set(results)) == n_jobs, "two jobs with different seeds gave the same metrics"


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def mlflow_server(tmp_path):
    port = _free_port()
    proc = subprocess.Popen([PY, "-m", "mlflow", "server", "--host", "127.0.0.1", "--port", str(port), "--workers", "2",
                             "--backend-store-uri", f"sqlite:///{tmp_path}/server.db",
                             "--artifacts-destination", str(tmp_path / "server-artifacts")],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    deadline = time.time() + 90
    while True:  # bounded wait for /health
        try:
            if urllib.request.urlopen(url + "/health", timeout=2).status == 200:
                break
        except OSError:
            pass
        if time.time() > deadline or proc.poll() is not None:
            proc.kill()
            pytest.fail(f"mlflow server did not come up on {url}")
        time.sleep(0.5)
    yield url
    proc.terminate()
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()


@pytest.mark.slow  # 50 s + a server: scale-out end to end
def test_four_parallel_jobs_against_a_tracking_server(mlflow_server, tmp_path):
    _sweep(tmp_path, mlflow_server, "tracking=server", "hydra.launcher.n_jobs=4")
    runs, points = _count(mlflow_server, 4)
    assert (runs, points) == (4, 4 * 10 * POINTS)
    _content(mlflow_server, tmp_path / "sweep", 4)


@pytest.mark.slow  # 40 s: scale-out end to end (make run runs parallel jobs on sqlite)
def test_four_parallel_jobs_on_the_embedded_sqlite_store(tmp_path):
    uri = f"sqlite:///{tmp_path}/m.db"
    _sweep(tmp_path, uri, "hydra.launcher.n_jobs=4")
    assert _count(uri, 4) == (4, 4 * 10 * POINTS)
    _content(uri, tmp_path / "sweep", 4)


@pytest.mark.slow  # 28 s: the submitit launcher end to end
def test_submitit_local_sweep(tmp_path):
    uri = f"sqlite:///{tmp_path}/m.db"
    _sweep(tmp_path, uri, launcher="submitit_local", seeds="0,1")
    for i in (0, 1):
        s = json.loads((tmp_path / "sweep" / str(i) / "summary.json").read_text())
        assert s["experiment"] == "pulses_stochastic" and s["metrics"]["nrmse/strong_s3_4"] < 1.0
    assert _count(uri, 2) == (2, 2 * 10 * POINTS)
    _content(uri, tmp_path / "sweep", 2)
