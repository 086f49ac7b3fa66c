"""transfer.sim2real.calibration.objectives: the registry by name, and the shape the search uses (prepare once, score per log).

Fast: short simulated sessions and tiny tables stand in for real logs.  References: a log scored against itself has
zero discrepancy in every term; the total is the weighted sum of the terms; a fixed correlation length is kept.  The
prediction objective: against TD(0) and the NRMSE written out by hand on a tiny table, and against the transfer
experiment's own path (a frozen adviser layer in the arm's topology, ``transfer.experiments.common.evaluate``'s ideal,
mask and scale) on a simulated session.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from omegaconf import OmegaConf

from sim.config import compose
from sim.record import record
from transfer.config import objective_node
from transfer.sim2real import calibration as cal
from transfer.sim2real.calibration import objectives


def _node(duration_s: float | None, seed: int = 0, wall: float | None = None) -> dict:
    over = ["sim/robot=create2", "sim/arena=wall", "sim/behaviour=spin_constant"]
    node = OmegaConf.to_container(compose(over, config_name="record").sim, resolve=True)
    node["duration_s"], node["seed"] = duration_s, seed
    if wall is not None:
        node = cal.apply_params(node, cal.parse_params({"arena.walls.0.distance": [0.1, 1.0]}), [wall])
    return node


def test_the_registry_picks_an_objective_by_name_and_the_name_is_not_hashed():
    assert objectives.OBJECTIVES == {"statistics": cal.Objective, "prediction": cal.Prediction}
    node = {"start_s": 2.0, "weights": {"acf": 0.5}}
    a = objectives.from_node(node)
    b = objectives.from_node(dict(node, name="statistics"))
    assert type(a) is cal.Objective and a == b == cal.Objective.from_node(node)
    assert a.start_s == 2.0 and a.weights["acf"] == 0.5 and a.weights["wheels"] == 4.0
    assert node == {"start_s": 2.0, "weights": {"acf": 0.5}}  # the caller's node is not modified
    # the name is a class attribute, not a field: today's calibration keys (dataclasses.asdict) do not change
    assert "name" not in dataclasses.asdict(a)
    with pytest.raises(ValueError, match=r"calibrate\.objective\.name: unknown objective 'nrmse' "
                                         r"\(known: \['prediction', 'statistics'\]\)"):
        objectives.from_node({"name": "nrmse"})
    for name, cls in objectives.OBJECTIVES.items():
        assert cls.name == name
        assert all(callable(getattr(cls, m, None)) for m in ("from_node", "prepare", "score"))


def test_statistics_prepare_and_score():
    near = record(_node(10.0, seed=7, wall=0.22))
    far = record(_node(10.0, seed=7, wall=0.35))
    logs = [{"name": "near", "table": near}, {"name": "far", "table": far}]
    obj = cal.Objective()
    node = _node(None)
    target = obj.prepare(logs, node)
    assert len(target.per_log) == 2
    assert list(target.settings) == ["max_lag_steps", "spin_period_s"]
    last = max(float(np.asarray(t["t"])[-1]) for t in (near, far))
    assert last <= target.duration_s <= last + 2 * node["physics"]["stream_period_s"]
    # one dict per log, in the order of the logs; a log against itself: zero in every term
    d_near, d_far = obj.score(near, target)
    assert {k: d_near[k] for k in ("quantile", "acf", "xcorr", "wheels")} == dict.fromkeys(
        ("quantile", "acf", "xcorr", "wheels"), 0.0)
    assert d_near["total"] == 0.0 and d_far["quantile"] > 0 and d_far["total"] > 0
    assert obj.score(far, target)[1]["total"] == 0.0 and obj.score(far, target)[0]["total"] > 0
    w = obj.weights
    assert d_far["total"] == pytest.approx(w["quantile"] * d_far["quantile"] + w["acf"] * d_far["acf"]
                                           + w["xcorr"] * d_far["xcorr"] + w["wheels"] * d_far["wheels"])
    # a fixed correlation length (an earlier calibration's settings) is used as given
    fixed = obj.prepare(logs, node, {"max_lag_steps": 7})
    assert fixed.settings["max_lag_steps"] == 7 and fixed.per_log[0]["acf"].shape[1] == 8
    assert fixed.settings["spin_period_s"] == target.settings["spin_period_s"]


# ------------------------------------------------------------------------------------------------ prediction
LB = "light_bump_left_signal"


def _tiny_objective(**kw) -> cal.Prediction:
    """One question (the left light bump / 4095, one step ahead: gamma 0), one signal in 2 tiles, 1 tiling, TD(0)."""
    node = {"questions": [{"name": "lb", "target": LB, "timescales": [1], "scale": 4095}],
            "features": {"signals": [{"name": LB, "tiles": 2}], "tilings": 1, "history": 0},
            "learner": {"form": "instantaneous", "lam": 0.0, "alpha": 0.5}, "session_s": 1.0, "eps_tail": 0.01}
    node.update(kw)
    return objectives.from_node(dict(node, name="prediction"))


def test_prediction_against_td0_and_the_nrmse_by_hand():
    import pandas as pd

    rng = np.random.default_rng(0)
    sim = pd.DataFrame({LB: rng.choice([100.0, 3900.0], size=40), "t": np.arange(40) * 0.015})
    real = pd.DataFrame({LB: rng.choice([100.0, 3900.0], size=30), "t": np.arange(30) * 0.015})
    obj = _tiny_objective()
    target = obj.prepare([{"name": "real", "table": real}], node={})
    assert target.duration_s == 1.0 and target.settings["gvfs"] == ["adv_lb_1"]
    (d,) = obj.score(sim, target)
    # by hand: active features {bias, the tile of the value}; TD(0) with gamma 0 in the instantaneous form:
    # delta = c_{t+1} - theta^T phi_t, theta += alpha / |phi_t| delta phi_t (Sherstan & Pilarski Eqs. 1-3)
    from transfer.sim2real import question_table

    inputs, plan = obj.typed()
    spec = obj._topology(inputs, plan, *question_table(sim, inputs.questions, inputs.features, "sim")).specs[0]
    act_s, act_r = spec.encode_table({LB: sim[LB].to_numpy()}), spec.encode_table({LB: real[LB].to_numpy()})
    assert act_s.shape[1] == 2
    theta = np.zeros(spec.n_features)
    c = sim[LB].to_numpy() / 4095
    for t in range(len(c) - 1):
        delta = c[t + 1] - theta[act_s[t]].sum()
        theta[act_s[t]] += 0.5 / 2 * delta
    y = np.array([theta[a].sum() for a in act_r])
    cr = real[LB].to_numpy() / 4095
    ideal = cr[1:]  # (1 - gamma) sum_k gamma^k c_{t+k+1} with gamma = 0; the last step has nothing to predict
    err = np.sqrt(np.mean((y[:-1] - ideal) ** 2)) / np.std(ideal)
    assert d["total"] == pytest.approx(err, rel=1e-12) and d["nrmse_1"] == d["total"]
    # a learner that does not learn predicts 0: the NRMSE is RMS(ideal) / std(ideal)
    (d0,) = _tiny_objective(learner={"form": "instantaneous", "lam": 0.0, "alpha": 0.0}).score(sim, target)
    assert d0["total"] == pytest.approx(np.sqrt(np.mean(ideal ** 2)) / np.std(ideal), rel=1e-12)
    # bad settings are named
    with pytest.raises(ValueError, match="calibrate.objective.questions: the prediction objective needs"):
        _tiny_objective(questions=[])
    with pytest.raises(ValueError, match=r"calibrate.objective \(prediction\): unknown key\(s\) \['signals'\]"):
        _tiny_objective(signals=[LB])
    with pytest.raises(ValueError, match=r"calibrate.objective.learner: "):
        _tiny_objective(learner={"alpha": "fast"})


@pytest.fixture
def transfer_cfg():
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    import transfer.config  # noqa: F401  (registers the schema)
    from sim.config import CONF_DIR

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return hydra_compose(config_name="config", overrides=["experiment=lightbump_transfer", "adviser=frozen",
                                                              "progress=false"])


def test_prediction_is_the_experiments_zero_shot_nrmse(transfer_cfg, tmp_path):
    """On simulated sessions standing in for the real logs: the objective's score equals the NRMSE (over all valid
    steps, the learning curve's scale) of the frozen adviser in the frozen arm's topology, evaluated by the
    experiment's own evaluate (transfer.experiments.common)."""
    from gvf.evaluation import nrmse
    from transfer.config import adviser_plan, transfer_inputs
    from transfer.experiments.common import evaluate
    from transfer.infra.tracking import Tracker
    from transfer.sim2real import arm_topology, question_table, train_adviser

    cfg = transfer_cfg
    plan = adviser_plan(cfg)
    inputs = transfer_inputs(cfg)
    obj = objectives.from_node(objective_node("prediction", **{**plan.calibration.prediction, "session_s": 6.0}))
    sim = record(_node(6.0, seed=3, wall=0.22))
    reals = [{"name": f"r{k}", "table": record(_node(5.0, seed=10 + k, wall=w))} for k, w in enumerate((0.2, 0.3))]
    target = obj.prepare(reals, _node(None))
    scores = obj.score(sim, target)
    # the experiment's path: train_adviser on the session, the frozen arm's topology on each log, evaluate
    plan.cache_dir, plan.register_name = tmp_path, None
    adv = train_adviser(inputs, plan, [(sim, "s")], 0, Tracker(f"sqlite:///{tmp_path}/x.db", "t", enabled=False), "t")
    for r, d in zip(reals, scores):
        table, ranges = question_table(r["table"], inputs.questions, inputs.features, r["name"])
        topo, hordes, names = arm_topology(inputs, list(table), ranges, [adv])
        Y = topo.run(table, hordes=hordes).predictions
        _, details = evaluate(topo, table, Y, 100, {}, cfg.evaluation.eps_tail,
                              only=[f"adv0_{n}" for n in names])
        ref = [nrmse(Y[:, topo.names.index(g)], v["ideal"], v["mask"], scale=v["curve"].scale)
               for g, v in details.items()]
        assert len(ref) == 12
        assert d["total"] == pytest.approx(np.mean(ref), rel=1e-9)
        assert d["nrmse_8"] == pytest.approx(np.mean(ref[0::2]), rel=1e-9)
    assert scores[0]["total"] != scores[1]["total"]


def test_the_prediction_objective_ranks_robot_candidates_by_their_distance_to_the_truth(transfer_cfg):
    """A known case: the "real" log (20 s, more than a turn) is the simulator with light-bump gain 8000; robot
    candidates ever further from it (log scale) score ever worse (Spearman 1 with the distance), each with its scene
    profiled out.  One question (the front-left light bump, 8 steps) keeps it fast."""
    from transfer.calibrate.study import spearman
    from transfer.config import adviser_plan
    from transfer.sim2real.calibration.search import _evaluate

    sig = "light_bump_front_left_signal"
    inputs = dict(adviser_plan(transfer_cfg).calibration.prediction, session_s=40.0,
                  questions=[{"name": "fl", "target": sig, "timescales": [8], "scale": 4095}],
                  features={"signals": [{"name": sig}], "tilings": 4, "tiles": 8, "history": 0})
    gain = cal.Param("domain.light_bump.gain", 1500.0, 12000.0, log=True)
    wall = cal.Param("arena.walls.0.distance", 0.18, 0.26)
    real = cal.apply_params(_node(20.0, seed=4, wall=0.22), [gain], [8000.0])
    logs = [{"name": "real", "table": record(real)}]
    obj = objectives.from_node(objective_node("prediction", **inputs))
    base = _node(obj.session_s, seed=0)
    target = obj.prepare(logs, base)
    scores = [_evaluate(base, [gain], np.array([gain.to_unit(g)]), [wall], cal.SceneSearch(grid=3, refine=0), target,
                        obj) for g in (8000.0, 5000.0, 3000.0, 1800.0)]
    assert spearman([r["f"] for r in scores], [0, 1, 2, 3]) == pytest.approx(1.0), [r["f"] for r in scores]
    assert all(r["sims"] == 3 for r in scores)
