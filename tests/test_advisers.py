"""Advisers: freeze -> save/log/register -> load by each URI kind -> the same predictions; bad advisers refused."""
import json

import numpy as np
import pytest

from gvf.advisers import Adviser, AdviserError
from gvf.features import FeatureSpec, SignalRange
from gvf.learners import Horde, gamma_from_steps
from transfer.infra.tracking import Tracker
from transfer.sim2real.adviser_store import load_adviser, log_adviser


@pytest.fixture
def trained():
    rng = np.random.default_rng(0)
    T = 400
    table = {"cliff_right_signal": rng.uniform(0, 4095, T), "wall_signal": rng.uniform(0, 4095, T)}
    spec = FeatureSpec([SignalRange("cliff_right_signal", 0, 4095, 4), SignalRange("wall_signal", 0, 4095, 4)],
                       pairs="all", tilings=2, history=1)
    act = spec.encode_table(table)
    h = Horde(spec.n_features, gamma_from_steps([4, 30]), 0.9, 0.1, names=["adv_4", "adv_30"])
    c = table["cliff_right_signal"] / 4095
    for t in range(T - 1):
        h.update(act[t], act[t + 1], [c[t + 1]] * 2)
    return table, spec, act, h


def test_round_trip_by_every_uri_kind(trained, tmp_path):
    table, spec, act, h = trained
    adv = Adviser.from_horde(h, spec, ["cliff_right_signal"] * 2, meta={"sim": "test"})
    # the frozen predictions are the Horde's own: theta^T phi_t at every step
    expect = np.stack([h.predict(a) for a in act])
    np.testing.assert_allclose(adv.predict_table(table), expect, atol=1e-12)
    import mlflow
    before = (mlflow.get_tracking_uri(), mlflow.get_registry_uri())
    tracker = Tracker(f"sqlite:///{tmp_path}/m.db", "advisers", str(tmp_path / "art"))
    with tracker.run("adviser") as run:
        uris = log_adviser(run, adv, tmp_path / "adviser", registered_name="cliff_adviser")
        # still being logged to: not ended by a fluent start_run
        assert tracker.client.get_run(run.run_id).info.status == "RUNNING"
        run.log_metrics({"after": 1.0})
    assert tracker.client.get_run(run.run_id).info.status == "FINISHED"
    assert (mlflow.get_tracking_uri(), mlflow.get_registry_uri()) == before  # no process-wide URI was set
    assert uris["registered"] == "models:/cliff_adviser/1"
    for uri in (uris["path"], uris["run_uri"], uris["registered"]):
        got = load_adviser(uri, tracking_uri=tracker.uri)
        assert got.names == ["adv_4", "adv_30"] and got.meta == {"sim": "test"}
        np.testing.assert_array_equal(got.predict_table(table), adv.predict_table(table))
    # the registered pyfunc model predicts from a table of signals
    import pandas as pd
    from mlflow.tracking import MlflowClient
    source = MlflowClient(tracker.uri, tracker.uri).get_model_version_download_uri("cliff_adviser", "1")
    local = mlflow.artifacts.download_artifacts(source, tracking_uri=tracker.uri, dst_path=str(tmp_path / "dl"))
    out = mlflow.pyfunc.load_model(local).predict(pd.DataFrame(table))
    np.testing.assert_allclose(out.to_numpy(), expect, atol=1e-12)


def test_spec_check_refuses_missing_signals(trained):
    table, spec, act, h = trained
    adv = Adviser.from_horde(h, spec, ["cliff_right_signal"] * 2)
    with pytest.raises(AdviserError, match=r"its features read \['wall_signal'\], which the log does not have"):
        adv.check_signals(["cliff_right_signal", "t"], "the log")


def test_refuses_wrong_shape_pickles_and_foreign_files(trained, tmp_path):
    table, spec, act, h = trained
    folder = Adviser.from_horde(h, spec, ["cliff_right_signal"] * 2).save(tmp_path / "a")
    np.savez(folder / "weights.npz", weights=np.zeros((2, 7)))
    with pytest.raises(AdviserError, match=r"weights have shape \(2, 7\)"):
        load_adviser(str(folder))
    np.savez(folder / "weights.npz", weights=np.array([{"evil": 1}], dtype=object))
    with pytest.raises(AdviserError, match="no pickle"):
        load_adviser(str(folder))
    (folder / "adviser.json").write_text(json.dumps({"format": "something/else"}))
    with pytest.raises(AdviserError, match="is not an adviser file"):
        load_adviser(str(folder))
    with pytest.raises(AdviserError, match="neither a folder nor an MLflow URI"):
        load_adviser(str(tmp_path / "nowhere"))


def test_frozen_horde_does_not_learn(trained):
    table, spec, act, h = trained
    adv = Adviser.from_horde(h, spec, ["cliff_right_signal"] * 2)
    fh = adv.frozen_horde()
    for t in range(20):
        fh.update(act[t], act[t + 1], [1.0, 1.0])
    np.testing.assert_array_equal(fh.weights, adv.weights)
