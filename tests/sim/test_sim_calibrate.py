"""transfer.sim2real.calibration: CMA-ES calibration of the robot to real logs, each log's scene profiled out (issue 10 §1, §2).

Fast: short sessions and a handful of simulations.  The scene search against a known score surface (no simulator);
two synthetic "real" logs made by the simulator with different walls and known wheel gains: the calibration recovers
each log's wall and fits the robot closer than the nominal one; the same seed gives the same result with one worker
or two; the leave-one-log-out calibration never opens the held-out log; the objective chosen by
``transfer.calibration.objective`` reaches ``transfer.sim2real.calibration.calibrated``; the command line with
``objective=prediction`` writes a robot domain the transfer experiment uses; on the real Roomba logs (when ../shared
has them) the Hydra app writes a domain that loads and an MLflow run with the curve, the fitted parameters and the
overlay.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from omegaconf import OmegaConf
from real_data import CLEMSON, needs_real_logs

from sim.config import ConfigError, compose, load
from sim.record import record
from transfer.config import objective_node
from transfer.calibrate import app as calibrate_app
from transfer.sim2real import calibration as cal

ROOT = Path(__file__).resolve().parents[2]
TRUTH = {"arena.walls.0.distance": 0.27, "domain.wheels.speed_gain_left": 1.15,
         "domain.wheels.speed_gain_right": 1.25}
FAST = cal.SceneSearch(grid=3, refine=0)  # three walls per candidate: the tests' budget


def _base_node(duration_s: float | None = None) -> dict:
    over = ["sim/robot=create2", "sim/arena=wall", "sim/behaviour=spin_constant"]
    node = OmegaConf.to_container(compose(over, config_name="record").sim, resolve=True)
    node["duration_s"] = duration_s
    return node


def _params(paths=tuple(TRUTH)) -> list[cal.Param]:
    ranges = {"arena.walls.0.distance": [0.15, 0.35], "domain.wheels.speed_gain_left": [0.8, 1.5],
              "domain.wheels.speed_gain_right": [0.8, 1.5]}
    return cal.parse_params({p: ranges[p] for p in paths})


def _synthetic_log(path: Path, duration_s: float, truth: dict = TRUTH, seed: int = 7) -> Path:
    """A stand-in for a real log: the simulator with known scene and wheel parameters, as canonical CSV."""
    node = _base_node(duration_s)
    node["seed"] = seed
    params = cal.parse_params({k: [0.01, 10.0] for k in truth})
    df = record(cal.apply_params(node, params, list(truth.values())))
    df.to_csv(path, index=False)
    return path


# ------------------------------------------------------------------------------------------ small pieces
def test_param_box_mapping_and_parsing():
    p = cal.Param("domain.light_bump.d0", 0.01, 0.1, log=True)
    assert p.from_unit(p.to_unit(0.04)) == pytest.approx(0.04)
    assert p.from_unit(0.5) == pytest.approx(np.sqrt(0.01 * 0.1))
    q = cal.parse_params({"arena.walls.0.distance": [0.18, 0.4], "domain.light_bump.gain": [1000, 9000, "log"]})
    assert [x.log for x in q] == [False, True]
    # a nested entry (a command-line override +calibrate.params.domain.light_bump.gain=[..]) replaces a flat one
    q2 = cal.parse_params({"arena.walls.0.distance": [0.18, 0.4], "domain.light_bump.gain": [1000, 9000, "log"],
                           "domain": {"light_bump": {"gain": [2000, 3000]}}})
    assert [(x.path, x.low, x.log) for x in q2] == [("arena.walls.0.distance", 0.18, False),
                                                   ("domain.light_bump.gain", 2000.0, False)]
    with pytest.raises(ValueError, match="calibrate.params.domain.x: expected"):
        cal.parse_params({"domain.x": [1.0, 0.5]})
    with pytest.raises(ValueError, match="bearing_offset_deg"):
        cal.parse_params({"robot.light_bumps.0.yaw_deg": [50, 80]})
    assert calibrate_app.rewrite_list_args(["real.path=a/b.txt,c.txt", "budget=3", "real.path=[x,y]"]) == \
        ["real.path=[a/b.txt,c.txt]", "budget=3", "real.path=[x,y]"]
    # the objective's short forms choose the config group (the objective's settings come with it)
    assert calibrate_app.rewrite_list_args(["objective=prediction", "calibrate.objective.name=statistics",
                                  "calibrate.objective.session_s=20"]) == \
        ["calibrate/objective=prediction", "calibrate/objective=statistics", "calibrate.objective.session_s=20"]
    robot, scene = cal.split_params(q)
    assert [p.path for p in robot] == ["domain.light_bump.gain"] and [p.path for p in scene] == \
        ["arena.walls.0.distance"]


def test_scene_and_per_sensor_offsets_and_bearings_are_domain_settings():
    node = _base_node(3.0)
    prm = cal.parse_params({"arena.walls.0.distance": [0.18, 0.4], "domain.light_bump.sensor_offset.left": [-5, 50],
                            "domain.light_bump.bearing_offset_deg.right": [-8, 8]})
    assert [cal.nominal_value(node, p) for p in prm] == [0.19, 0.0, 0.0]
    out = cal.apply_params(node, prm, [0.3, 40.0, 5.0])
    assert out["domain"]["scene"] == {"walls.0.distance": 0.3}
    assert node["domain"].get("scene", {}) == {}  # the input is not modified
    cfg = load(out)
    assert cfg.arena.walls[0].distance == 0.19  # the arena config stays; the layout applies the scene
    from sim.arena import layout
    wall = layout(cfg.arena, cfg.domain).obstacles[0]
    assert wall.center[0] == pytest.approx(0.3 + 0.025)
    bad = cal.apply_params(node, cal.parse_params({"arena.walls.3.distance": [0.1, 1]}), [0.2])
    with pytest.raises(ConfigError, match=r"domain.scene.walls.3.distance: arena 'wall' has no setting"):
        load(bad)
    # defaults are unchanged: the nominal node gives exactly the old signals; an offset shifts one sensor
    a = record(load(node))
    b = record(load(cal.apply_params(node, prm[1:2], [40.0])))
    assert np.array_equal(a["light_bump_right_signal"], b["light_bump_right_signal"])
    assert (b["light_bump_left_signal"] - a["light_bump_left_signal"]).min() >= 39


# ------------------------------------------------------------------------------------------- the scene search
def test_the_scene_search_finds_each_logs_minimum_and_shares_simulations():
    """A known score surface instead of the simulator: log k scores |s - t_k| at the wall s (metres)."""
    wall = cal.Param("arena.walls.0.distance", 0.15, 0.35)
    calls = []

    def sim_score(truths):
        def f(values):
            calls.append(round(values[0], 9))
            return [{"total": abs(values[0] - t), "t": float(t)} for t in truths]
        return f

    search = cal.SceneSearch(grid=5, refine=2)  # 0.15, 0.20, ..., 0.35; then +-0.025, +-0.0125
    prof = cal.profile([wall], sim_score([0.21, 0.29]), 2, search)
    best = [wall.from_unit(prof.points[i][0]) for i in prof.best]
    # the lattice after two levels has a step of 0.0125: each log's best point is the lattice point nearest its wall
    assert best == pytest.approx([0.2125, 0.2875])
    assert len(calls) == len(set(calls)) == len(prof.points)  # nothing simulated twice
    assert len(calls) == 5 + 2 * 2 * 2  # the grid, then two points per level for each of the two best points
    # logs that agree share the refinement: one centre per level (0.20 both times), two simulations per level
    calls.clear()
    prof2 = cal.profile([wall], sim_score([0.205, 0.21, 0.2115]), 3, search)
    assert len(calls) == 5 + 2 * 2
    assert [wall.from_unit(prof2.points[i][0]) for i in prof2.best] == pytest.approx([0.2, 0.2125, 0.2125])
    assert prof2.per_log()[1]["t"] == 0.21  # each log's own terms at its best point
    # at a boundary, no point outside the range; two scene parameters: a grid over both, refined along each axis
    calls.clear()
    cal.profile([wall], sim_score([0.15]), 1, cal.SceneSearch(grid=3, refine=1))
    assert sorted(calls) == pytest.approx([0.15, 0.2, 0.25, 0.35])
    bear = cal.Param("arena.walls.1.bearing_deg", 60.0, 120.0)
    prof3 = cal.profile([wall, bear], lambda v: [{"total": abs(v[0] - 0.25) + abs(v[1] - 90.0) / 100}], 1,
                        cal.SceneSearch(grid=3, refine=1))
    assert len(prof3.points) == 9 + 4 and prof3.points[prof3.best[0]] == (0.5, 0.5)
    # no scene parameter: one simulation at the node's own scene
    calls.clear()
    assert cal.profile([], lambda v: (calls.append(v), [{"total": 1.0}])[1], 1, search).points == [()]
    assert calls == [[]]
    with pytest.raises(ValueError, match="calibrate.scene_search.grid: need at least 2"):
        cal.SceneSearch.from_node({"grid": 1})
    with pytest.raises(ValueError, match=r"calibrate.scene_search: unknown key\(s\) \['levels'\]"):
        cal.SceneSearch.from_node({"levels": 2})


# ------------------------------------------------------------------------------------- recovery, determinism
def test_calibration_recovers_each_logs_wall_and_a_shared_robot_parameter(tmp_path):
    """Two simulated "real" logs, walls 0.21 and 0.29 m, one robot (left wheel gain 1.15): the wall of each log is
    found to the search's resolution, the robot parameter closer than nominal, and the output is the robot only."""
    truth_walls = {"near.csv": 0.21, "far.csv": 0.29}
    paths = [_synthetic_log(tmp_path / n, 6.0, {"arena.walls.0.distance": w, "domain.wheels.speed_gain_left": 1.15})
             for n, w in truth_walls.items()]
    logs = cal.read_logs(paths)
    obj = cal.Objective()
    search = cal.SceneSearch(grid=5, refine=1)  # 0.15, ..., 0.35, then +-0.025: a lattice of 0.025
    prm = _params(["arena.walls.0.distance", "domain.wheels.speed_gain_left"])
    res = cal.calibrate(_base_node(), logs, prm, obj, budget=5, seed=0, n_jobs=2, popsize=4, scene_search=search)
    assert len(res.history) == 5 and res.generations == 1
    assert 5 * 5 <= res.simulations <= 5 * (5 + 2 * 2)  # the grid, then at most 2 points for each of 2 best points
    for n, w in truth_walls.items():
        assert abs(res.scene_final[n]["arena.walls.0.distance"] - w) <= 0.0125 + 1e-9, (n, res.scene_final[n])
    truth, nominal = 1.15, res.nominal["domain.wheels.speed_gain_left"]
    assert abs(res.best["domain.wheels.speed_gain_left"] - truth) < 0.5 * abs(nominal - truth)
    assert res.final < res.initial
    # the output is the robot: the wheel gain set, the walls recorded per log in scene_fit, not applied
    dom = res.node["domain"]
    assert dom["wheels"]["speed_gain_left"] == res.best["domain.wheels.speed_gain_left"]
    assert dom["scene"] == {}
    fit = dom["scene_fit"]["walls.0.distance"]
    assert fit["per_log"] == {n: res.scene_final[n]["arena.walls.0.distance"] for n in truth_walls}
    assert fit["range"] == [min(fit["per_log"].values()), max(fit["per_log"].values())]
    assert res.scene_range["arena.walls.0.distance"] == fit["range"]
    assert load(res.node).arena.walls[0].distance == 0.19  # loads; the arena's own wall
    assert res.node["duration_s"] is None
    # re-scored, with each log's scene profiled again: the objective reported
    again = cal.evaluate_on(res.node, logs, obj, sim_seed=res.settings["sim_seed"],
                            max_lag=res.settings["max_lag_steps"], scene_params=res.scene_params, scene_search=search)
    assert np.mean([again[r["name"]]["total"] for r in logs]) == pytest.approx(res.final, rel=1e-9)
    assert {n: again[n]["scene"] for n in truth_walls} == res.scene_final


def test_same_seed_same_result_with_one_or_two_workers(tmp_path):
    real = _synthetic_log(tmp_path / "synthetic_real.csv", duration_s=6.0)
    logs = cal.read_logs([real])
    obj = cal.Objective()
    run = lambda seed, n_jobs: cal.calibrate(_base_node(), logs, _params(), obj, budget=4, seed=seed,  # noqa: E731
                                             n_jobs=n_jobs, popsize=3, scene_search=FAST)
    a, b, c = run(0, 1), run(0, 2), run(1, 1)
    assert a.history == b.history and a.best == b.best and a.scene_final == b.scene_final
    assert a.simulations == b.simulations == 4 * 3
    assert a.history != c.history


# ----------------------------------------------------------------------------------------- leave one out
class _FakeTracker:
    """The handle form of transfer.infra.tracking.Tracker: ``with tr.run(name, tags) as run: run.log_...``."""

    def __init__(self):
        self.runs, self.points, self.params, self.metrics, self.artifacts = [], [], {}, {}, []

    def run(self, run_name, tags=None):
        from contextlib import contextmanager

        @contextmanager
        def _run():
            self.runs.append((run_name, dict(tags or {})))
            yield self
        return _run()

    def log_points(self, points):
        self.points += list(points)

    def log_params(self, params):
        self.params.update(params)

    def log_metrics(self, metrics, step=0):
        self.metrics.update(metrics)

    def log_artifact(self, path, artifact_path=None):
        self.artifacts.append(str(path))


def test_loo_calibration_never_reads_the_held_out_log_and_is_cached(tmp_path, monkeypatch):
    import irobot.logs as tlogs

    paths = [_synthetic_log(tmp_path / f"log{k}.csv", 8.0, dict(TRUTH, **{"arena.walls.0.distance": d}))
             for k, d in enumerate([0.22, 0.26, 0.30])]
    loaded, opened = [], []
    real_load = tlogs.load_log

    def spy_load(path, *a, **kw):
        loaded.append(Path(path).resolve())
        return real_load(path, *a, **kw)

    monkeypatch.setattr(tlogs, "load_log", spy_load)
    watch = {"on": True}

    def hook(event, args):  # every file this process opens (pandas, hashing, ...)
        if watch["on"] and event == "open" and args and isinstance(args[0], (str, bytes, Path)):
            opened.append(Path(str(args[0] if not isinstance(args[0], bytes) else args[0].decode())).resolve())

    sys.addaudithook(hook)
    try:
        kw = dict(mapping=None, budget=3, seed=0, cache_dir=tmp_path / "cache",
                  params=_params(["arena.walls.0.distance", "domain.wheels.speed_gain_left"]), n_jobs=1, popsize=2,
                  scene_search=FAST)
        node, key, cached = cal.calibrated_loo(_base_node(), paths, held_out=paths[1], **kw)
        held = paths[1].resolve()
        assert not cached
        assert held not in loaded and held not in opened
        assert {paths[0].resolve(), paths[2].resolve()} <= set(loaded)
        assert paths[0].resolve() in opened  # the hook does see the logs that are read
        assert set(node["domain"]["scene_fit"]["walls.0.distance"]["per_log"]) == {"log0.csv", "log2.csv"}
        assert "walls.0.distance" not in node["domain"]["scene"]  # the robot only: the scene is recorded, not applied
        # the same set of logs, in any order: the cached calibration, and still nothing read of the held-out log
        loaded.clear()
        node2, key2, cached2 = cal.calibrated(_base_node(), [paths[2], paths[0]], **kw)
        assert (key2, cached2, node2) == (key, True, node)
        assert loaded == [] and held not in opened
        # a caller with another sim seed / duration gets the same calibration applied to its own node
        other = dict(_base_node(60.0), seed=5)
        node4, key4, cached4 = cal.calibrated(other, [paths[0], paths[2]], **kw)
        assert (key4, cached4) == (key, True)
        assert node4["seed"] == 5 and node4["duration_s"] == 60.0 and node4["domain"] == node["domain"]
        # another held-out log: another calibration (logged as a run when a tracker is given; the MLflow store
        # itself is tested with the app below)
        tr = _FakeTracker()
        _, key3, cached3 = cal.calibrated_loo(_base_node(), paths, held_out=paths[0], tracker=tr, **kw)
        assert key3 != key and not cached3
        assert paths[0].resolve() not in loaded[-2:]
        assert sorted(p.name for p in (tmp_path / "cache").glob("calib-*.json")) == sorted(
            [f"calib-{key}.json", f"calib-{key3}.json"])
    finally:
        watch["on"] = False
    with pytest.raises(ValueError, match="not among real_paths"):
        cal.calibrated_loo(_base_node(), paths[:1], held_out=paths[2], **kw)
    with pytest.raises(ValueError, match=r"give the parameter ranges \(params\) and the scene search"):
        cal.calibrated(_base_node(), paths[:1], **{**kw, "params": None})  # the library does not read conf/
    (name, tags), = tr.runs
    assert tags["stage"] == "calibrate" and tags["calibration_key"] == key3
    assert sorted(tags["real_log"].split(",")) == ["log1.csv", "log2.csv"]
    assert [s for k, _, s in tr.points if k == "calibrate/discrepancy"] == [0, 1, 2]
    assert "fit.domain.wheels.speed_gain_left" in tr.params and "fit.arena.walls.0.distance" not in tr.params
    assert {"scene_fit.arena.walls.0.distance.range", "scene_fit.arena.walls.0.distance.log1",
            "scene_fit.arena.walls.0.distance.log2"} <= set(tr.params)
    assert [Path(a).name for a in tr.artifacts] == [f"calib-{key3}-overlay.png"]


# ----------------------------------------------------------------------------------- the app, on real logs
@needs_real_logs
def test_app_on_real_logs_writes_a_loadable_domain_and_an_mlflow_run(tmp_path):
    from mlflow.tracking import MlflowClient

    logs = [CLEMSON / "LightBump_R3_wall_1.txt", CLEMSON / "LightBump_R6_wall_1.txt"]
    out = tmp_path / "conf" / "sim" / "domain" / "cal_test.yaml"
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    cfg = compose([f"real.path=[{logs[0]},{logs[1]}]", "budget=5", "seed=0", "n_jobs=1", "progress=false",
                   "calibrate.max_s=10", "calibrate.popsize=4", "calibrate.scene_search.grid=3",
                   "calibrate.scene_search.refine=0", f"out={out}", f"plot={tmp_path}/overlay.png",
                   f"tracking.uri={uri}", f"tracking.artifact_root={tmp_path}/art",
                   f"checkpoint_dir={tmp_path}/ckpt"], config_name="calibrate")
    res = calibrate_app.run_app(cfg, command="pytest")
    assert list((tmp_path / "ckpt").glob("*.ckpt.pkl")) == []  # written during the search, removed once kept
    assert res.final <= res.initial and len(res.history) == 5
    text = out.read_text()
    assert "LightBump_R3_wall_1.txt  " + cal.file_sha256(logs[0]) in text
    assert "budget 5 robot candidates" in text and "git commit" in text and "initial (nominal)" in text
    assert "objective `statistics`" in text and "scene_fit" in text
    domain = yaml.safe_load(text)
    assert domain["name"] == "cal_test"
    node = OmegaConf.to_container(cfg.sim, resolve=True)
    node["domain"] = domain
    sc = load(node)  # a full, valid domain
    nominal = load(OmegaConf.to_container(cfg.sim, resolve=True)).domain
    assert sc.domain.scene == {}  # a robot domain: composes with the session variation of the wall
    assert sc.domain.scene_fit["walls.0.distance"].per_log == pytest.approx(
        {n: s["arena.walls.0.distance"] for n, s in res.scene_final.items()})
    assert sc.domain.light_bump.d0 != nominal.light_bump.d0
    assert sc.domain.wheels.speed_gain_left != nominal.wheels.speed_gain_left
    assert sc.domain.cliff == nominal.cliff  # not fitted: unchanged
    client = MlflowClient(tracking_uri=uri)
    exp = client.get_experiment_by_name("lightbump_transfer")
    (run,) = client.search_runs([exp.experiment_id])
    assert run.data.tags["stage"] == "calibrate" and run.info.status == "FINISHED"
    curve = client.get_metric_history(run.info.run_id, "calibrate/discrepancy")
    assert sorted(m.step for m in curve) == list(range(5))
    assert float(run.data.params["fit.domain.light_bump.d0"]) == pytest.approx(res.best["domain.light_bump.d0"],
                                                                               rel=1e-5)
    assert run.data.metrics["calibrate/final_discrepancy"] == pytest.approx(res.final)
    arts = {a.path for a in client.list_artifacts(run.info.run_id)}
    assert {"overlay.png", "cal_test.yaml"} <= arts


def test_help_lists_the_settings():
    out = subprocess.run([sys.executable, "-m", "transfer.calibrate", "--help"], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    assert out.returncode == 0, out.stderr
    for word in ("real.path=A.txt,B.txt", "budget=", "seed=", "out=", "calibrate.max_s", "stage=calibrate",
                 "objective=prediction", "calibrate.scene_search", "engine=submitit", "calibrate.engine.cluster",
                 "checkpoint_dir="):
        assert word in out.stdout


# ------------------------------------------------------------------------- the objective, from the transfer run
def test_transfer_calibration_objective_reaches_sim_calibrate(compose, tmp_path, monkeypatch):
    """transfer.calibration.objective picks the objective transfer.sim2real.calibration.calibrated minimises; the prediction
    objective gets the run's questions, features and advisers' learner; the runs' domain names keep them apart."""
    from transfer.config import adviser_plan
    from transfer.sim2real import calibrate_sim
    from transfer.sim2real.calibration import objectives

    log = _synthetic_log(tmp_path / "a.csv", 3.0)
    seen = []
    monkeypatch.setattr(cal.cache, "calibrated", lambda node, paths, **kw: (seen.append((paths, kw)), (node, "k", True))[1])
    names = {}
    for objective in ("statistics", "prediction", None):
        over = ["experiment=lightbump_transfer", "adviser=frozen", "transfer.calibration.mode=all",
                f"transfer.calibration.logs=[{log}]", f"paths.root={tmp_path}", "adviser.learner.alpha=0.2"]
        cfg = compose(*over, *([f"transfer.calibration.objective={objective}"] if objective else []))
        plan = adviser_plan(cfg)
        node, record = calibrate_sim(plan.sim, plan.calibration)
        obj = objectives.from_node(seen[-1][1]["objective"])
        assert obj.name == (objective or "statistics") == record.objective == record.tags()["calibration_objective"]
        # what it fits and how it searches the scenes: conf/calibrate/lightbump.yaml's, read here as plain YAML
        conf = yaml.safe_load((ROOT / "conf" / "calibrate" / "lightbump.yaml").read_text())
        assert [(p.path, p.low, p.high) for p in seen[-1][1]["params"]] == [
            (k, float(v[0]), float(v[1])) for k, v in conf["params"].items()]
        assert (seen[-1][1]["scene_search"].grid, seen[-1][1]["scene_search"].refine) == (
            conf["scene_search"]["grid"], conf["scene_search"]["refine"])
        names[objective] = (plan.sim_domain, node["domain"]["name"])
        if objective == "prediction":
            assert [q["name"] for q in obj.questions] == [q.name for q in cfg.transfer.questions]
            assert obj.learner["alpha"] == 0.2 and obj.learner["form"] == "instantaneous"  # the advisers' learner
            assert [s["name"] for s in obj.features["signals"]] == [s.name for s in cfg.transfer.features.signals]
            assert obj.session_s == cfg.transfer.sim_duration_s == 180.0  # the experiment's advisers' session
        else:
            assert obj == objectives.from_node(objective_node("statistics")) == cal.Objective()
    assert names["statistics"] == names[None] == ("nominal-calibrated-all", "nominal-calibrated-all")
    assert names["prediction"] == ("nominal-calibrated-all-prediction", "nominal-calibrated-all-prediction")
    cfg = compose("experiment=lightbump_transfer", "adviser=frozen", "transfer.calibration.mode=all",
                  f"transfer.calibration.logs=[{log}]", "transfer.calibration.objective=nrmse")
    with pytest.raises(ValueError, match=r"transfer.calibration.objective: 'nrmse' \(expected statistics or "
                                         r"prediction\)"):
        adviser_plan(cfg)


def test_cli_objective_prediction_writes_a_robot_domain_the_transfer_experiment_uses(compose, tmp_path):
    """`python -m transfer.calibrate objective=prediction ...` (the short form) with a tiny budget: the domain it writes
    composes with lightbump_transfer (found through hydra.searchpath) and its session variation, and builds."""
    import math

    from sim.arena import layout
    from transfer.config import adviser_plan
    from transfer.sim2real import vary_session

    logs = [_synthetic_log(tmp_path / f"{n}.csv", 5.0, {"arena.walls.0.distance": w}) for n, w in
            (("near", 0.2), ("far", 0.3))]
    out = tmp_path / "conf" / "sim" / "domain" / "cal_pred.yaml"
    args = ["objective=prediction", "real=shipped", "real.format=csv", f"real.path={logs[0]},{logs[1]}", "budget=2",
            "calibrate.popsize=2", "calibrate.scene_search.grid=2", "calibrate.scene_search.refine=0",
            "calibrate.objective.session_s=4", "n_jobs=1", "progress=false", "tracking=none", "plot=null",
            f"out={out}", f"hydra.run.dir={tmp_path}/hydra", f"checkpoint_dir={tmp_path}/ckpt"]
    r = subprocess.run([sys.executable, "-m", "transfer.calibrate", *args], capture_output=True, text=True, cwd=ROOT,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "objective (prediction):" in r.stdout and "nrmse_8" in r.stdout
    text = out.read_text()
    assert "objective `prediction`" in text and "command: python -m transfer.calibrate objective=prediction" in text
    dom = yaml.safe_load(text)
    assert dom["name"] == "cal_pred" and dom["scene"] == {}
    assert set(dom["scene_fit"]["walls.0.distance"]["per_log"]) == {"near.csv", "far.csv"}
    cfg = compose("experiment=lightbump_transfer", "adviser=frozen", "sim/domain=cal_pred", f"paths.root={tmp_path}",
                  f"hydra.searchpath=[file://{tmp_path / 'conf'}]")
    plan = adviser_plan(cfg)  # the conflict check passes: the wall is not in the domain's scene
    assert plan.sim["domain"]["light_bump"] == dom["light_bump"]
    session = vary_session(plan.sim, plan.variation, 5)
    c = load(session)
    wall = layout(c.arena, c.domain).obstacles[0]
    drawn = np.random.default_rng([5, 0x5E55]).uniform(size=2)[1] * (0.24 - 0.16) + 0.16
    assert math.hypot(*wall.center[:2]) - wall.half_extents[0] == pytest.approx(drawn, abs=1e-9)
