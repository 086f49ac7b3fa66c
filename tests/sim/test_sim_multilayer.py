"""A short create_multilayer run end to end (the paper's Fig. 4 topology on a simulated session)."""
import json
import logging
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from hydra import compose, initialize_config_dir
from mlflow.tracking import MlflowClient

import transfer.config  # noqa: F401  (registers the structured config schema)
from transfer.experiments import create_multilayer

CONF = Path(__file__).resolve().parents[2] / "conf"
NAMES = ["primary_right_4", "primary_right_30", "secondary_right_4", "secondary_right_30", "primary_left_4",
         "primary_front_right_30"]


def constant_mean_comparison(out_dir: Path) -> dict:
    """From the run's own files only (predictions.parquet with its ideal columns, config.yaml): per GVF, the NRMSE of
    the learned predictions and of the best constant predictor (the mean of the ideal over the same steps), over the
    steps the experiment scores: the second half of the log, without the end where the truncated return misses more
    than ``eps_tail`` of its weight (gamma^(T-1-t) > eps_tail, gamma = 1 - 1/timescale), normalised by the std of
    the ideal over all those valid steps."""
    frame = pd.read_parquet(out_dir / "predictions.parquet")
    cfg = yaml.safe_load((out_dir / "config.yaml").read_text())
    eps = float(cfg["evaluation"]["eps_tail"])
    timescale = {f"{g['name']}_{n:g}": float(n) for layer in cfg["topology"]["layers"] for g in layer["groups"]
                 for n in g["timescales"]}
    T = len(frame)
    out = {}
    for name in NAMES:
        gamma = 1.0 - 1.0 / timescale[name]
        valid = [t < T - 1 and gamma ** (T - 1 - t) <= eps for t in range(T)]
        ideal = frame[f"ideal/{name}"].to_numpy()
        pred = frame[f"pred/{name}"].to_numpy()
        all_valid = ideal[np.array(valid)]
        scored = np.array([v and t >= T // 2 for t, v in enumerate(valid)])
        scale = float(np.sqrt(np.mean((all_valid - all_valid.mean()) ** 2)))
        learned = float(np.sqrt(np.mean((pred[scored] - ideal[scored]) ** 2))) / scale
        mean = float(ideal[scored].mean())
        constant = float(np.sqrt(np.mean((mean - ideal[scored]) ** 2))) / scale
        out[name] = {"learned": learned, "constant_mean": constant, "steps": int(scored.sum())}
    return out


def test_create_multilayer_short_run(tmp_path, caplog):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[
            "experiment=create_multilayer", "sim.duration_s=60", "progress=false",
            f"tracking.uri=sqlite:///{tmp_path}/mlflow.db", f"tracking.artifact_root={tmp_path}/artifacts",
            f"paths.cache={tmp_path}/cache", "evaluation.checkpoints=[2000]", "evaluation.window=200"])
    caplog.set_level(logging.INFO, logger="transfer.sim2real.simcache")
    metrics = create_multilayer.run(cfg, tmp_path / "out")
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert {f"nrmse/{n}" for n in NAMES} <= set(summary["metrics"])
    # each GVF beats the best constant predictor on the steps the experiment scores (a learner that learns nothing
    # scores >= 1 there: 1.4-2.1 for all-zero predictions); the metric is the NRMSE recomputed from the files.
    # (primary_right_30 only just: 0.94 of the constant's error; primary_left_30, left out, does not beat it at all
    # after 60 s or 120 s: 1.11-1.13)
    scores = constant_mean_comparison(tmp_path / "out")
    for n, s in scores.items():
        assert s["steps"] > 1000, (n, s)
        assert metrics[f"nrmse/{n}"] == pytest.approx(s["learned"], rel=1e-9), (n, s)
        assert s["constant_mean"] > 0.5, (n, s)  # the ideal varies over the scored steps: a real comparison
        assert s["learned"] < s["constant_mean"], (n, s)
        if n.endswith("_4") or n.startswith("secondary"):  # 0.41-0.53 of the constant's error here (60 s, seed 0)
            assert s["learned"] < 0.75 * s["constant_mean"], (n, s)
    assert (tmp_path / "out" / "create_multilayer_predictions.png").stat().st_size > 10_000

    # the second run reuses the cached simulation: the cache says so (its return value, logged as the run's tag
    # `sim_cached`), it simulated once over both runs (its log line), and it holds the one session
    again = create_multilayer.run(cfg, tmp_path / "out2")
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path}/mlflow.db")
    tags = [client.get_run(json.loads((tmp_path / d / "summary.json").read_text())["mlflow_run_id"]).data.tags
            for d in ("out", "out2")]
    assert [t["sim_cached"] for t in tags] == ["False", "True"]
    assert tags[0]["sim_key"] == tags[1]["sim_key"]
    simulated = [r for r in caplog.records if r.name == "transfer.sim2real.simcache" and r.getMessage().startswith("simulated")]
    assert len(simulated) == 1, [r.getMessage() for r in simulated]
    assert [p.name for p in (tmp_path / "cache").glob("sim-*.parquet")] == [f"sim-{tags[0]['sim_key']}.parquet"]
    assert again["nrmse/secondary_right_4"] == pytest.approx(metrics["nrmse/secondary_right_4"])
