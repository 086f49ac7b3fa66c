"""Resume reuses a FINISHED run only for the same config, input files and code; sweep membership is exact."""
import json
import logging
import shutil

import pandas as pd
import pytest
from conftest import ROOT

from transfer.experiments import run
from transfer.infra.tracking import Tracker

SHIPPED = ROOT / "real_logs" / "create1_spin_reality.parquet"


def _job(compose, tmp_path, log, sweep):
    return compose("experiment=create_transfer", "adviser=none", f"real.path={log}", "real.format=parquet",
                   "transfer.real_max_s=20", "progress=false", "plot.enabled=false", f"paths.root={tmp_path}",
                   f"transfer.sweep={sweep}")


def _resumed(out):
    return json.loads((out / "summary.json").read_text()).get("resumed", False)


def test_a_rewritten_log_or_new_code_runs_again(compose, tmp_path, caplog, monkeypatch):
    log = tmp_path / "robot.parquet"
    shutil.copy(SHIPPED, log)
    caplog.set_level(logging.INFO)
    run(_job(compose, tmp_path, log, "first"), tmp_path / "a")
    assert not _resumed(tmp_path / "a")
    run(_job(compose, tmp_path, log, "first"), tmp_path / "b")
    assert _resumed(tmp_path / "b")  # same config, same bytes, same code: reused
    # the same file name, rewritten in place with one value changed
    table = pd.read_parquet(log)
    table.loc[5, "cliff_right_signal"] += 7
    table.to_parquet(log, index=False)
    caplog.clear()
    run(_job(compose, tmp_path, log, "first"), tmp_path / "c")
    assert not _resumed(tmp_path / "c")
    assert "not reused: the input files (real log / adviser folder) changed" in caplog.text
    run(_job(compose, tmp_path, log, "first"), tmp_path / "d")
    assert _resumed(tmp_path / "d")
    # a code fix: another code version
    import transfer.infra.resume
    monkeypatch.setattr(transfer.infra.resume, "code_version", lambda: "fixed+000000000000")
    caplog.clear()
    run(_job(compose, tmp_path, log, "first"), tmp_path / "e")
    assert not _resumed(tmp_path / "e")
    assert "not reused: the code version changed" in caplog.text


def test_sweep_membership_is_exact(compose, tmp_path):
    """'_' is a LIKE wildcard: a sweep named a_b must not see the runs of sweep axb."""
    from transfer.report import runs_table

    uri = f"sqlite:///{tmp_path}/mlflow.db"
    tr = Tracker(uri, "x", str(tmp_path / "art"))
    from transfer.infra.tracking import sweep_tag
    for sweep, log in (("a_b", "L1"), ("axb", "L2")):
        with tr.run(sweep, {"stage": "real", "arm": "none", "real_log": log, sweep_tag(sweep): "1"}) as r:
            r.log_metrics({"auc_nrmse/g": 1.0})
    assert runs_table(uri, "a_b").real_log.tolist() == ["L1"]
    assert runs_table(uri, "axb").real_log.tolist() == ["L2"]
    with pytest.raises(ValueError, match="transfer.sweep: 'a,b' is not a valid sweep name"):
        sweep_tag("a,b")
