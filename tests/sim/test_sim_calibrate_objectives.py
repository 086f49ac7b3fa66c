"""sim.calibrate.objectives: the registry by name, and the shape the search uses (prepare once, score per log).

Fast: two short simulated sessions stand in for real logs.  References: a log scored against itself has zero
discrepancy in every term; the total is the weighted sum of the terms; a fixed correlation length is kept.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from omegaconf import OmegaConf

from sim import calibrate as cal
from sim.calibrate import objectives
from sim.config import compose
from sim.record import record


def _node(duration_s: float | None, seed: int = 0, wall: float | None = None) -> dict:
    over = ["sim/robot=create2", "sim/arena=wall", "sim/behaviour=spin_constant"]
    node = OmegaConf.to_container(compose(over, config_name="record").sim, resolve=True)
    node["duration_s"], node["seed"] = duration_s, seed
    if wall is not None:
        node = cal.apply_params(node, cal.parse_params({"arena.walls.0.distance": [0.1, 1.0]}), [wall])
    return node


def test_the_registry_picks_an_objective_by_name_and_the_name_is_not_hashed():
    assert objectives.OBJECTIVES == {"statistics": cal.Objective}
    node = {"start_s": 2.0, "weights": {"acf": 0.5}}
    a = objectives.from_node(node)
    b = objectives.from_node(dict(node, name="statistics"))
    assert type(a) is cal.Objective and a == b == cal.Objective.from_node(node)
    assert a.start_s == 2.0 and a.weights["acf"] == 0.5 and a.weights["wheels"] == 4.0
    assert node == {"start_s": 2.0, "weights": {"acf": 0.5}}  # the caller's node is not modified
    # the name is a class attribute, not a field: today's calibration keys (dataclasses.asdict) do not change
    assert "name" not in dataclasses.asdict(a)
    with pytest.raises(ValueError, match=r"calibrate\.objective\.name: unknown objective 'nrmse' "
                                         r"\(known: \['statistics'\]\)"):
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
