"""The oracle reflex (``reflex.source=oracle``): the control that bounds every arm from above, reading the true return
of its question (the simulator drives forward and comes back) instead of a learned prediction.  Checked against the
episode's own counterfactual at each firing (a separate save / drive / restore, ``forward_counterfactual``) and the
math of the discount: it fires at an idle packet iff the first onset under forward is d packets ahead with
gamma^(d - 1) > tau; and it is refused where there is no simulator."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from gvf.topology import FeaturesDef, FeatureSignal, LayerDef, LearnerDef, Topology
from sim.config import load
from sim.simulation import Simulation
from transfer.control.arm import learning_columns
from transfer.control.episode import run_episode
from transfer.control.loop import BY_REFLEX, ControlLoop
from transfer.control.reflex import ReflexDef, make_reflex
from transfer.control.report import cell_of
from transfer.sim2real.questions import Question, question_groups

CONF = Path(__file__).resolve().parents[2] / "conf"
CENTRE = ["light_bump_center_left_signal", "light_bump_center_right_signal"]
FEATURES = FeaturesDef([FeatureSignal(n, low=0, high=3000, tiles=4) for n in CENTRE], tilings=2)
QUESTIONS = [Question("bump_fwd", "bump", [33], threshold=0.5, onset=True, policy="forward")]
TAU = 0.5


def _episode(n=900, seed=5):
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="record", overrides=[
            "sim/robot=create2", "sim/arena=box_room", "sim/behaviour=wander", "sim/domain=nominal", "duration_s=30",
            f"seed={seed}", "sim.behaviour.p_end_turn=0.05"])
    columns, ranges = learning_columns(QUESTIONS, FEATURES)
    topo = Topology([LayerDef("real", FEATURES, question_groups(QUESTIONS), alpha=0.0, lam=0.0)], recorded=columns,
                    signal_ranges=ranges, learner=LearnerDef(algorithm="gtd", alpha=0.0, beta=0.0))
    rdef = ReflexDef(name="bump", predictions=["bump_fwd_33"], threshold=TAU, source="oracle")
    with Simulation(load(cfg.sim)) as sim:
        reflex = make_reflex(rdef, sim.period, np.random.default_rng(3))
        loop = ControlLoop(topo, topo.build_hordes(), QUESTIONS, FEATURES, sim.behaviour, reflex, rdef.watched())
        ep = run_episode(sim, loop, n, counterfactual=True, horizon=66)
    return ep, loop


def test_the_oracle_fires_iff_the_first_onset_ahead_is_close_enough():
    ep, loop = _episode()
    gamma = 1.0 - 1.0 / 33
    d_max = 1 + math.floor(math.log(TAU) / math.log(gamma) - 1e-12)  # gamma^(d - 1) > tau  <=>  d <= d_max (23)
    assert loop.oracle_gamma == pytest.approx(gamma) and d_max == 23
    rec = ep.record
    firings = {f["k"]: f["cf_first"] for f in ep.firings}
    assert len(firings) >= 2, "13 s in the box room must bring approaches"
    for k, d in firings.items():  # the episode's own counterfactual, 66 packets of forward from the firing's state
        assert 1 <= d <= d_max, (k, d)
        assert rec["value"][k] == pytest.approx(gamma ** (d - 1), rel=1e-12), k
    # an idle packet that did not fire: the value read is at most tau, and exactly gamma^(d - 1) or 0
    idle = np.isfinite(rec["value"]) & ~rec["fired"]
    assert idle.sum() > 300 and np.all(rec["value"][idle] <= TAU)
    v = rec["value"][idle & (rec["value"] > 0)]
    d = 1 + np.log(v) / np.log(gamma)
    np.testing.assert_allclose(d, np.round(d), atol=1e-9)  # a whole number of packets to the onset
    # while it responds nothing is read, and every packet where nothing was read is the reflex's
    responding = (rec["by"] == BY_REFLEX) & ~rec["fired"]
    assert responding.sum() > 20 and np.all(np.isnan(rec["value"][responding]))
    assert np.all(rec["by"][~idle] == BY_REFLEX)


def test_the_oracle_needs_a_simulator():
    ep, loop = _episode(n=5)
    with pytest.raises(ValueError, match="oracle.*simulator"):
        loop.step({}, None)
    assert make_reflex(ReflexDef(name="bump", predictions=["x"], source="oracle"), 0.015,
                       np.random.default_rng(0)).replayable is False
    assert cell_of("none", "bump", "oracle") == "from scratch (on the true return)"


def test_the_oracle_refuses_a_question_a_forward_rollout_does_not_answer():
    q = Question("bl_fwd", "bump_left", [33], threshold=0.5, onset=True, policy="forward")
    columns, ranges = learning_columns([q], FEATURES)
    topo = Topology([LayerDef("real", FEATURES, question_groups([q]), alpha=0.0, lam=0.0)], recorded=columns,
                    signal_ranges=ranges, learner=LearnerDef(algorithm="gtd", alpha=0.0, beta=0.0))
    rdef = ReflexDef(name="bump", predictions=["bl_fwd_33"], source="oracle")
    with pytest.raises(ValueError, match="reflex.source=oracle.*'bl_fwd'.*target bump"):
        ControlLoop(topo, topo.build_hordes(), [q], FEATURES, None, make_reflex(rdef, 0.015, np.random.default_rng(0)),
                    rdef.watched())
