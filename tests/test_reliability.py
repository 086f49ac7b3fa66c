"""Reliability of sweeps with the real components: a crashing job fails alone and a resumed sweep completes; SIGTERM
leaves the run KILLED.  (Split from test_scaleout.py so that the two files run on different pytest-xdist workers.)"""
import os
import signal
import subprocess
import time

from conftest import ROOT
from mlflow.tracking import MlflowClient
from test_scaleout import PY, _sweep
import pytest


@pytest.mark.slow  # 87 s: a whole sweep twice; the resume logic is covered by tests/test_resume.py
def test_a_crashing_job_fails_alone_and_resume_completes_the_sweep(tmp_path):
    uri = f"sqlite:///{tmp_path}/m.db"
    # the job with alpha = 1e6 diverges: its run ends FAILED with the traceback; the other job finishes
    p = _sweep(tmp_path, uri, "learner.alpha=0.1,1e6", seeds="0", launcher="basic", check=False)
    assert p.returncode != 0 and "diverged" in p.stderr
    c = MlflowClient(tracking_uri=uri)
    eid = c.get_experiment_by_name("pulses_stochastic").experiment_id
    runs = c.search_runs([eid])
    assert sorted(r.info.status for r in runs) == ["FAILED", "FINISHED"]
    failed = next(r for r in runs if r.info.status == "FAILED")
    tb = c.download_artifacts(failed.info.run_id, "traceback.txt", str(tmp_path))
    assert "DivergenceError: GVF" in open(tb).read()
    # re-running the good part plus a new seed: the FINISHED config is skipped, only the new one runs
    p = _sweep(tmp_path, uri, "learner.alpha=0.1", seeds="0,1", launcher="basic")
    assert "already FINISHED" in p.stderr + p.stdout and "skipped" in p.stderr + p.stdout
    runs = c.search_runs([eid], "attributes.status = 'FINISHED'")
    assert sorted(r.data.tags["seed"] for r in runs) == ["0", "1"]
    p = _sweep(tmp_path, uri, "learner.alpha=0.1", "resume=false", seeds="1", launcher="basic")
    assert len(c.search_runs([eid], "attributes.status = 'FINISHED'")) == 3  # resume=false forces


@pytest.mark.slow  # 15 s: a job subprocess killed mid-run
def test_sigterm_leaves_the_run_killed(tmp_path):
    uri = f"sqlite:///{tmp_path}/m.db"
    cmd = [PY, "-m", "transfer.app", "experiment=pulses_stochastic", "pulses.steps=3000000", "progress=false",
           f"tracking.uri={uri}", f"tracking.artifact_root={tmp_path}/art", f"hydra.run.dir={tmp_path}/run"]
    proc = subprocess.Popen(cmd, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    c = MlflowClient(tracking_uri=uri)
    deadline = time.time() + 120
    run = None
    while time.time() < deadline and run is None:  # wait until its run is RUNNING
        time.sleep(1)
        try:
            exp = c.get_experiment_by_name("pulses_stochastic")
            rs = c.search_runs([exp.experiment_id]) if exp else []
            run = rs[0] if rs and rs[0].info.status == "RUNNING" else None
        except Exception:
            pass
    assert run is not None, "the job never started its run"
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=60)
    assert c.get_run(run.info.run_id).info.status == "KILLED"
