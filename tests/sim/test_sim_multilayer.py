"""A short create_multilayer run end to end (the paper's Fig. 4 topology on a simulated session)."""
import json
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

import transfer.config  # noqa: F401  (registers the structured config schema)
from transfer.experiments import create_multilayer

CONF = Path(__file__).resolve().parents[2] / "conf"


def test_create_multilayer_short_run(tmp_path):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[
            "experiment=create_multilayer", "sim.duration_s=60", "progress=false",
            f"tracking.uri=sqlite:///{tmp_path}/mlflow.db", f"tracking.artifact_root={tmp_path}/artifacts",
            f"transfer.cache_dir={tmp_path}/cache", "evaluation.checkpoints=[2000]", "evaluation.window=200"])
    metrics = create_multilayer.run(cfg, tmp_path / "out")
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    names = {"nrmse/primary_right_4", "nrmse/primary_right_30", "nrmse/secondary_right_4",
             "nrmse/secondary_right_30", "nrmse/primary_left_4", "nrmse/primary_front_right_30"}
    assert names <= set(summary["metrics"])
    for n in names:
        assert 0.0 <= metrics[n] < 5.0, n
    assert (tmp_path / "out" / "create_multilayer_predictions.png").stat().st_size > 10_000
    # the second run reuses the cached simulation
    again = create_multilayer.run(cfg, tmp_path / "out2")
    assert again["nrmse/secondary_right_4"] == pytest.approx(metrics["nrmse/secondary_right_4"])
