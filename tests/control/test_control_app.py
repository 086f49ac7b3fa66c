"""``experiment=reflex_control`` end to end, in seconds: a short closed-loop episode in simulation with the reflex on a
(hand-made, frozen) adviser's prediction, and one without a reflex, both tracked in MLflow; their outputs (summary
metrics, every firing logged, the per-packet decisions), a random reflex matched to the first one's firing rate (read
from the MLflow store), and the control report over the three."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

OVERRIDES = ["experiment=reflex_control", "control.duration_s=12", "sim.behaviour.p_turn=0", "progress=false",
             "plot.enabled=true", "transfer.sweep=reflex-test", "seed=2"]


CONF = Path(__file__).resolve().parents[2] / "conf"


@pytest.fixture(scope="module")
def episodes(tmp_path_factory, handmade_adviser):
    from hydra import compose, initialize_config_dir

    import transfer.config  # noqa: F401
    from transfer.experiments import run

    tmp = tmp_path_factory.mktemp("reflex-app")
    root = [f"paths.root={tmp}", f"tracking.uri=sqlite:///{tmp}/mlflow.db"]
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        base = compose(config_name="config", overrides=OVERRIDES + root + ["adviser=frozen"])
    folder = handmade_adviser(base, tmp / "adviser")
    out = {}
    for name, extra in {"reflex": ["adviser=frozen", f"adviser.uri={folder}", "reflex=bump", "reflex.source=adviser",
                                   "reflex.threshold=0.5"],  # the hand-made fit of a 0/1 indicator: its own level,
                        "none": ["adviser=none", "reflex=none"],
                        # the control for firing itself: the rate of the frozen adviser's cell on this seed (seed=2)
                        "random": ["adviser=none", "reflex=random", "reflex.match_sweep=reflex-test",
                                   "reflex.match_arm=frozen", "reflex.match_source=adviser"]}.items():
        with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
            cfg = compose(config_name="config", overrides=OVERRIDES + root + extra)
        out[name] = (run(cfg, tmp / name), tmp / name)
    out["tmp"] = tmp
    return out


def test_where_each_collision_began_partitions_the_collisions_as_a_plain_loop_reads_the_record(episodes):
    """collisions.csv and control/collisions_<cause>: every onset once, classified from episode.parquet by a plain
    loop over the 33 packets before it (the reflex's horizon): the reflex decided one -> in_response; else the
    behaviour's forward at k-1 with the watched prediction below tau throughout -> missed; else other."""
    metrics, out = episodes["reflex"]
    ep = pd.read_parquet(out / "episode.parquet")
    causes = pd.read_csv(out / "collisions.csv")
    b = (ep["bump_left"] | ep["bump_right"]).to_numpy()
    want = []
    for k in range(len(b)):
        if not b[k] or (k > 0 and b[k - 1]):
            continue
        lo = max(0, k - 33)
        by, act, val = (ep[c].to_numpy()[lo:k] for c in ("decided_by", "decided_action", "watched"))
        if (by == 1).any():
            want.append((k, "in_response"))
        elif k > 0 and act[-1] == 0 and by[-1] == 0 and val.max() < 0.5:
            want.append((k, "missed"))
        else:
            want.append((k, "other"))
    assert list(zip(causes["k"], causes["cause"])) == want and len(want) == metrics["control/collisions"] >= 1
    assert sum(metrics[f"control/collisions_{c}"] for c in ("in_response", "missed", "other")) == len(want)
    assert "control/collisions_missed" not in episodes["none"][0]  # no threshold: "missed" is not defined


def test_causes_of_a_recorded_sweep_read_from_its_records_equal_the_episodes_own(episodes):
    """python -m transfer.control.causes: from the tracking store's episode.parquet artifacts, the same collisions and
    causes as the episode wrote (collisions.csv); the episodes without a threshold reflex are not read."""
    from transfer.control.causes import main, sweep_causes

    uri = f"sqlite:///{episodes['tmp']}/mlflow.db"
    rows, per_episode = sweep_causes("reflex-test", uri)
    own = pd.read_csv(episodes["reflex"][1] / "collisions.csv")
    assert list(per_episode["cell"]) == ["frozen (on the adviser)"]
    assert list(rows["k"]) == list(own["k"]) and list(rows["cause"]) == list(own["cause"])
    assert main(["reflex-test", "--tracking-uri", uri, "--out", str(episodes["tmp"] / "causes")]) == 0
    assert (episodes["tmp"] / "causes" / "reflex-test" / "causes.csv").exists()


def test_summary_has_the_control_metrics_and_every_firing_is_logged(episodes):
    metrics, out = episodes["reflex"]
    summary = json.loads((out / "summary.json").read_text())["metrics"]
    for key in ("control/collisions", "control/collisions_first_min", "control/collisions_per_min/1",
                "control/firings", "control/false_alarms_per_min"):
        assert key in summary, key
    fired = pd.read_csv(out / "firings.csv")
    assert len(fired) == summary["control/firings"] >= 1
    assert {"t_s", "value", "threshold", "bump_within_horizon", "cf_bump", "false_alarm", "prevented"} <= set(fired)
    assert (fired["value"] > fired["threshold"]).all()
    ep = pd.read_parquet(out / "episode.parquet")
    assert ep["fired"].sum() == len(fired) and (ep.loc[ep["fired"], "decided_by"] == 1).all()
    # the decision made on packet k is logged in packet k + 1
    np.testing.assert_array_equal(ep["action"].to_numpy()[1:], ep["decided_action"].to_numpy()[:-1])
    assert (out / "episode.png").is_file()


def test_the_reflex_fires_before_the_first_bump_of_the_episode_without_it(episodes):
    """Same seed, straight at the wall: the episode without a reflex bumps at packet K; with the reflex it fired
    before K and had not bumped by K + the horizon; the counterfactual of that firing bumps at K."""
    from transfer.control.metrics import onsets

    with_r, out_r = episodes["reflex"]
    _, out_n = episodes["none"]
    a, b = pd.read_parquet(out_r / "episode.parquet"), pd.read_parquet(out_n / "episode.parquet")
    K = int(onsets((b["bump_left"] | b["bump_right"]).to_numpy())[0])
    k = int(np.flatnonzero(a["fired"].to_numpy())[0])
    assert k < K and not (a["bump_left"] | a["bump_right"]).to_numpy()[:K + 33].any()
    first = pd.read_csv(out_r / "firings.csv").iloc[0]
    assert first["k"] == k and bool(first["prevented"])
    assert first["cf_first_s"] == pytest.approx((K - k) * 0.015)
    assert with_r["control/prevented"] >= 1 and with_r["control/first_prevented_s"] == pytest.approx(k * 0.015)


def test_control_report_over_the_sweep(episodes):
    from transfer.control.report import control_report

    tmp = episodes["tmp"]
    table, doc, out_dir = control_report("reflex-test", f"sqlite:///{tmp}/mlflow.db", tmp / "reports")
    rand = "random (matched to frozen (on the adviser))"
    assert set(table["cell"]) == {"no reflex", "frozen (on the adviser)", rand}
    r = table.set_index("cell").loc["frozen (on the adviser)"]
    none = table.set_index("cell").loc["no reflex"]
    assert r["n_seeds"] == none["n_seeds"] == 1
    assert r["reduction_first_min"] == pytest.approx(1 - r["collisions_first_min"] / none["collisions_first_min"])
    assert r["avoided"] == none["collisions"] - r["collisions"]
    assert table.set_index("cell").loc[rand, "reference_cell"] == "frozen (on the adviser)"
    assert rand in (out_dir / "control_report.md").read_text()
    for f in ("control_report.md", "control_report.json", "control_report.csv", "episodes.csv",
              "collisions_per_minute.png"):
        assert (out_dir / f).is_file(), f


def test_the_random_reflex_fires_at_the_rate_of_the_same_seed_reference_run(episodes):
    """reflex=random with match_sweep: the rate is the frozen adviser cell's firings per minute on seed 2, read from
    the run that episode logged; the run says so (tags, metrics, summary) and its mu is the mixture's."""
    from mlflow.tracking import MlflowClient

    from transfer.control.reflex import fire_probability

    ref, out_ref = episodes["reflex"]
    metrics, out = episodes["random"]
    summary = json.loads((out / "summary.json").read_text())
    ref_id = json.loads((out_ref / "summary.json").read_text())["mlflow_run_id"]
    want = ref["control/firings"] / (12.0 / 60.0)
    assert summary["reflex_kind"] == "random" and summary["reflex_rate"]["reflex_rate_source"] == "matched"
    assert summary["reflex_rate"]["reflex_match_run"] == ref_id
    assert metrics["control/reflex_rate_per_min_target"] == pytest.approx(want)
    q = fire_probability(want, 0.015, 50)
    assert metrics["control/reflex_q"] == pytest.approx(q)
    run = MlflowClient(f"sqlite:///{episodes['tmp']}/mlflow.db").get_run(summary["mlflow_run_id"])
    assert run.data.tags["reflex_rate_source"] == "matched" and run.data.tags["reflex_match_run"] == ref_id
    assert float(run.data.tags["reflex_rate_per_min"]) == pytest.approx(want)
    assert run.data.tags["reflex_kind"] == "random" and "reflex_threshold" not in run.data.tags
    assert float(json.loads((out_ref / "summary.json").read_text())["metrics"]["control/firings"]) >= 1
    ep = pd.read_parquet(out / "episode.parquet")
    fired = ep["fired"].to_numpy()
    # the behaviour's forward after its own forward (its mode forward: mu_b = 1 - p_turn = 1 here) is logged with
    # (1 - q) mu_b; a coin firing out of contact after it: mu = q exactly (the behaviour never backs off unprovoked)
    bump = (ep["bump_left"] | ep["bump_right"]).to_numpy()
    fwd = (ep["decided_by"] == 0).to_numpy() & (ep["decided_action"] == 0).to_numpy()
    after = np.concatenate([[False], fwd[:-1]])
    assert (fwd & after).any()
    np.testing.assert_allclose(ep["decided_mu"].to_numpy()[fwd & after], 1 - q, rtol=1e-12)
    free = fired & ~bump & after
    np.testing.assert_allclose(ep["decided_mu"].to_numpy()[free], q, rtol=1e-12)
