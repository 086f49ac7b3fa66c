"""The transfer experiment: the smoke pipeline end to end, arms that differ in one thing only, the real Roomba logs."""
import json
from pathlib import Path

import numpy as np
import pytest
from real_data import CLEMSON, needs_real_logs

from transfer.config import adviser_plan, transfer_inputs
from transfer.experiments import run
from transfer.experiments.transfer import load_real
from transfer.infra.tracking import Tracker, sweep_filter
from transfer.sim2real import arm_topology, obtain_advisers, question_table, run_variants



def _small(tmp_path, *extra):
    return ["progress=false", f"paths.root={tmp_path}", *extra]


def _build(cfg):
    """The real stage's pieces, as the experiment builds them: the learning table, the advisers, the arm's topology."""
    inputs = transfer_inputs(cfg)
    log_table, _, path = load_real(cfg)
    table, ranges = question_table(log_table, inputs.questions, inputs.features, str(path))
    plan = adviser_plan(cfg, inputs.arm)
    advisers, _ = obtain_advisers(inputs, plan, Tracker(cfg.tracking.uri, "t", enabled=False))
    return table, advisers, arm_topology(inputs, list(table), ranges, advisers, plan.bank)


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
    c = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    runs = c.search_runs([e.experiment_id for e in c.search_experiments()], sweep_filter(summary["sweep"]))
    stages = sorted(r.data.tags["stage"] for r in runs)
    assert stages == ["adviser", "real", "real", "report", "simulate"]
    assert all(r.info.status == "FINISHED" for r in runs)


def test_arms_differ_only_where_they_should(compose, tmp_path):
    over = _small(tmp_path, "transfer.sim_duration_s=30", "transfer.real_max_s=30")
    built = {}
    for arm in ("none", "frozen", "warm_start"):
        cfg = compose("experiment=create_transfer", f"adviser={arm}", *over)
        _, advisers, at = _build(cfg)
        built[arm] = (at, advisers)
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


@needs_real_logs
def test_lightbump_transfer_on_a_real_roomba_log(compose, tmp_path):
    log = CLEMSON / "LightBump_R3_wall_1.txt"
    cfg = compose("experiment=lightbump_transfer", "adviser=frozen", f"real.path={log}",
                  *_small(tmp_path, "transfer.sim_duration_s=60", "adviser.register=false", "plot.enabled=false"))
    metrics = run(cfg, tmp_path / "out")
    names = [k for k in metrics if k.startswith("nrmse/")]
    assert len(names) == 12 and all(k.split("/")[1].startswith("light_bump_") for k in names)
    assert all(np.isfinite(metrics[k]) for k in names)
    assert metrics["real/steps"] == 2943


def test_ensemble_members_differ_and_each_feeds_the_real_gvfs(compose, tmp_path):
    cfg = compose("experiment=create_transfer", "adviser=ensemble", "adviser.ensemble_size=3",
                  *_small(tmp_path, "transfer.sim_duration_s=20", "transfer.real_max_s=20"))
    table, advisers, (topo, hordes, real_names) = _build(cfg)
    assert len(advisers) == 3
    # differently randomised simulations: no two members learned the same weights
    for i in range(3):
        for j in range(i):
            assert np.abs(advisers[i].weights - advisers[j].weights).max() > 1e-6
    assert [L.name for L in topo.layers] == ["adviser0", "adviser1", "adviser2", "real"]
    for i in range(3):  # each member frozen with its own weights
        assert np.all(hordes[i].alpha == 0.0)
        np.testing.assert_array_equal(hordes[i].weights, advisers[i].weights)
    signals = [s["name"] for s in topo.specs[-1].describe()["signals"]]
    n_q = sum(len(q.timescales) for q in cfg.transfer.questions)
    for i in range(3):  # every member's every output is a feature of the real GVFs
        assert sum(s.startswith(f"adv{i}_") for s in signals) == n_q
    # members' online predictions on the real stream differ
    Y = topo.run(table, hordes=[h for h in hordes]).predictions
    first = [topo.names.index(f"adv{i}_{cfg.transfer.questions[0].name}_4") for i in range(3)]
    assert np.abs(Y[:, first[0]] - Y[:, first[1]]).max() > 1e-6 and np.abs(Y[:, first[1]] - Y[:, first[2]]).max() > 1e-6


@needs_real_logs
def test_loo_calibration_never_reads_the_scored_log(compose, tmp_path, monkeypatch):
    """transfer.calibration.mode=loo: the adviser's simulator is calibrated on the pool's other logs only."""
    import transfer.sim2real.calibration.cache as cal
    from transfer.sim2real import calibrate_sim, simulate_sessions

    logs = sorted(CLEMSON.glob("LightBump_*.txt"))[:3]
    read = []
    real_read_logs = cal.read_logs
    monkeypatch.setattr(cal, "read_logs", lambda paths, **kw: (read.append([str(p) for p in paths]),
                                                                 real_read_logs(paths, **kw))[1])
    pool = "[" + ",".join(str(p) for p in logs) + "]"
    cfg = compose("experiment=lightbump_transfer", "adviser=frozen", f"real.path={logs[0]}",
                  "transfer.calibration.mode=loo", f"transfer.calibration.logs={pool}", "transfer.calibration.budget=2",
                  "transfer.calibration.max_s=4", *_small(tmp_path, "transfer.sim_duration_s=4"))
    plan = adviser_plan(cfg)
    node, record = calibrate_sim(plan.sim, plan.calibration, exclude=[logs[0]])
    assert read == [[str(p) for p in logs[1:]]]  # the other two, never the scored one
    assert record.logs_read == sorted(p.name for p in logs[1:]) and record.mode == "loo"
    tables = simulate_sessions(node, plan, 0, Tracker(cfg.tracking.uri, "t", enabled=False), "t")
    assert len(tables) == 1
    # a second job scored on the same log reuses the calibration; another scored log gets its own
    calibrate_sim(plan.sim, plan.calibration, exclude=[logs[0]])
    assert len(read) == 1
    assert len(list((tmp_path / "cache" / "calibrations").glob("calib-*.json"))) == 1


@needs_real_logs
def test_transfer_calibration_passes_the_search_settings_through(compose, tmp_path):
    """transfer.calibration.{popsize, sigma0, converge, engine} reach the search as calibrate.* do: a population of
    3 and a test that must hold after generation 1 (any improvement is below tol = 1e9, patience 1) stop a budget of
    12 after 1 + 3 candidates; the cached result says so."""
    import json

    from transfer.sim2real import calibrate_sim

    logs = sorted(CLEMSON.glob("LightBump_*.txt"))[:2]
    pool = "[" + ",".join(str(p) for p in logs) + "]"
    cfg = compose("experiment=lightbump_transfer", "adviser=frozen", f"real.path={logs[0]}",
                  "transfer.calibration.mode=loo", f"transfer.calibration.logs={pool}", "transfer.calibration.budget=12",
                  "transfer.calibration.max_s=4", "transfer.calibration.popsize=3", "transfer.calibration.sigma0=0.1",
                  "transfer.calibration.converge={tol:1e9,patience:1}",
                  "calibrate/engine@transfer.calibration.engine=local", *_small(tmp_path, "transfer.sim_duration_s=4"))
    plan = adviser_plan(cfg)
    calibrate_sim(plan.sim, plan.calibration, exclude=[logs[0]])
    (path,) = (tmp_path / "cache" / "calibrations").glob("calib-*.json")
    res = json.loads(path.read_text())["result"]
    assert res["popsize"] == 3 and res["converged"] is True and res["converge"] == {"tol": 1e9, "patience": 1}
    assert len(res["history"]) == 4 and res["generations"] == 1 and res["settings"]["sigma0"] == 0.1, res
    with pytest.raises(ValueError, match="transfer.calibration.converge.patience"):
        adviser_plan(compose("experiment=lightbump_transfer", "transfer.calibration.mode=loo",
                             f"transfer.calibration.logs={pool}", "transfer.calibration.converge={tol:0.1,patience:0}"))


def test_transfer_calibration_session_s_sets_the_prediction_objectives_session(compose, tmp_path):
    """transfer.calibration.session_s is the prediction objective's session (null: transfer.sim_duration_s), and a
    session of 0 s is refused before anything runs (resolving the plan reads no log)."""
    logs = [tmp_path / "a.txt", tmp_path / "b.txt"]
    pool = "[" + ",".join(str(p) for p in logs) + "]"
    base = ("experiment=lightbump_transfer", "adviser=frozen", "transfer.calibration.mode=loo",
            f"transfer.calibration.logs={pool}", "transfer.calibration.objective=prediction", "transfer.sim_duration_s=77")
    assert adviser_plan(compose(*base)).calibration.objective_node["session_s"] == 77.0
    assert adviser_plan(compose(*base, "transfer.calibration.session_s=90")).calibration.objective_node[
        "session_s"] == 90.0
    with pytest.raises(ValueError, match="transfer.calibration.session_s"):
        adviser_plan(compose(*base, "transfer.calibration.session_s=0"))


def test_prior_arm_starts_as_the_adviser_and_learns_its_weight(compose, tmp_path):
    over = _small(tmp_path, "transfer.sim_duration_s=30", "transfer.real_max_s=30")
    cfg = compose("experiment=create_transfer", "adviser=prior", *over)
    table, advisers, (topo, hordes, real_names) = _build(cfg)
    assert topo.layers[-1].prior == [f"adv0_{n}" for n in real_names]  # one prior per question, in order
    Y = topo.run(table, hordes=hordes).predictions
    own = [topo.names.index(n) for n in real_names]
    adv = [topo.names.index(f"adv0_{n}") for n in real_names]
    np.testing.assert_allclose(Y[0, own], Y[0, adv], atol=1e-12)  # step 0: it copies the adviser (weights zero)
    assert not np.allclose(Y[-1, own], Y[-1, adv])  # ... then learns a correction


def test_the_seed_varies_the_advisers_session_as_configured(compose):
    from omegaconf import OmegaConf

    from transfer.sim2real import vary_session

    cfg = compose("experiment=lightbump_transfer", "adviser=frozen")
    node = OmegaConf.to_container(cfg.sim, resolve=True)
    var = OmegaConf.to_container(cfg.transfer.session_variation)
    a, b, a2 = vary_session(node, var, 0), vary_session(node, var, 1000), vary_session(node, var, 0)
    assert a == a2 and a != b  # deterministic by seed; another seed, another session
    for n in (a, b):
        assert 0 <= n["arena"]["robot_start"]["yaw_deg"] < 360 and 0.16 <= n["arena"]["walls"][0]["distance"] <= 0.24
    assert node["arena"]["walls"][0]["distance"] == 0.19  # the config itself is left alone
    off = compose("experiment=lightbump_transfer", "adviser=frozen", "transfer.session_variation=[]")
    assert vary_session(node, OmegaConf.to_container(off.transfer.session_variation), 0) == node
    with pytest.raises(ValueError, match="transfer.session_variation: 'arena.walls.3.distance' is not a setting"):
        vary_session(node, [{"path": "arena.walls.3.distance", "low": 0, "high": 1}], 0)


@needs_real_logs
def test_advisers_from_recorded_logs_leave_the_scored_log_out_by_content(compose, tmp_path, monkeypatch):
    """adviser.source=logs: the adviser learns the pool's other logs, one stream each; a copy of the scored log under
    another name is left out too (content, not name); sim+logs learns simulated sessions and the logs."""
    import shutil

    import transfer.sim2real.sources as src

    logs = sorted(CLEMSON.glob("LightBump_*.txt"))[:3]
    twin = tmp_path / "renamed_copy_of_the_scored_log.txt"
    shutil.copy(logs[0], twin)
    pool = "[" + ",".join(str(p) for p in [*logs, twin]) + "]"
    read = []
    real_read = src.read_real_log
    monkeypatch.setattr(src, "read_real_log", lambda p, node, *a: (read.append(Path(p).name), real_read(p, node, *a))[1])
    over = ["experiment=lightbump_transfer", "adviser=warm_start", f"real.path={logs[0]}", "adviser.source=logs",
            f"adviser.logs={pool}", "adviser.register=false", *_small(tmp_path)]
    cfg = compose(*over)
    inputs, plan = transfer_inputs(cfg), adviser_plan(cfg)
    assert plan.sim_domain == "logs-loo"
    (variant,) = run_variants(plan, logs[0])
    advisers, record = obtain_advisers(inputs, plan, Tracker(cfg.tracking.uri, "t", enabled=False), exclude=variant[1])
    assert sorted(read) == sorted(p.name for p in logs[1:])  # neither the scored log nor its renamed twin
    assert record.logs_read == sorted(p.name for p in logs[1:]) and record.mode == "loo"
    assert advisers[0].meta["sim_sessions"] == 2  # one stream per log
    both = compose(*over, "adviser.source=sim+logs", "transfer.sim_duration_s=5")
    bplan = adviser_plan(both)
    assert bplan.sim_domain == "nominal+logs-loo"
    advisers, _ = obtain_advisers(transfer_inputs(both), bplan, Tracker(cfg.tracking.uri, "t", enabled=False),
                                  exclude=[logs[0]])
    assert advisers[0].meta["sim_sessions"] == 3  # the simulated session and the two logs
    with pytest.raises(ValueError, match="needs 21 advisers from simulated variations"):
        adviser_plan(compose(*over, "adviser=bank"))


@needs_real_logs
def test_nested_selection_runs_for_advisers_from_logs(compose, tmp_path):
    """transfer.calibration.nested=true is what the report asks for on a logs-loo cell: with adviser.source=logs and
    logs_loo it adds one selection run per other log of the pool (leaving out that log and the scored one); with no
    leave-one-out anywhere in the pipeline it is refused, naming both settings."""
    logs = sorted(CLEMSON.glob("LightBump_*.txt"))[:3]
    pool = "[" + ",".join(str(p) for p in logs) + "]"
    cfg = compose("experiment=lightbump_transfer", "adviser=warm_start", "adviser.source=logs", f"adviser.logs={pool}",
                  "transfer.calibration.nested=true", f"real.path={logs[0]}", f"paths.root={tmp_path}")
    variants = run_variants(adviser_plan(cfg), logs[0])
    assert variants == [("", [logs[0]]), (logs[1].name, [logs[0], logs[1]]), (logs[2].name, [logs[0], logs[2]])]
    with pytest.raises(ValueError, match=r"nested=true needs a leave-one-out pipeline: .*got mode 'none', source 'sim'"):
        adviser_plan(compose("experiment=lightbump_transfer", "adviser=warm_start", "transfer.calibration.nested=true",
                             f"real.path={logs[0]}", f"paths.root={tmp_path}"))
