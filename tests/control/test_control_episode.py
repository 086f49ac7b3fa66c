"""The closed loop in simulation, with a hand-made prediction (a frozen GVF fitted to "a centre light bump reads high")
so that the tests take seconds and do not depend on learning:

* the reflex fires before the bump that the same episode without it has (same seed), and that bump does not happen;
* the counterfactual at the firing (save, drive forward, restore) bumps exactly when the episode without the reflex
  bumped -- both drive forward from the same state;
* the restore is exact: an episode with counterfactuals equals the same episode without them, packet for packet,
  also when the detours start in contact with a wall;
* the loop's offline replay of the episode's log gives the same predictions and firing decisions, and a tampered
  log is caught;
* the mu logged in the rows of the reflex's actions is the reflex's."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from gvf.topology import FeaturesDef, FeatureSignal, LayerDef, LearnerDef, Topology
from irobot.actions import BACKWARD, FORWARD
from sim.config import load
from sim.simulation import Simulation
from transfer.control.arm import learning_columns
from transfer.control.episode import READING_COLUMNS, forward_counterfactual, run_episode
from transfer.control.loop import BY_REFLEX, ControlLoop, ReplayMismatch
from transfer.control.metrics import firing_table, onsets
from transfer.control.reflex import Reflex, ReflexDef
from transfer.sim2real.questions import Question, question_groups

CONF = Path(__file__).resolve().parents[2] / "conf"
CENTRE = ["light_bump_center_left_signal", "light_bump_center_right_signal"]
FEATURES = FeaturesDef([FeatureSignal(n, low=0, high=3000, tiles=12) for n in CENTRE], tilings=2)
QUESTIONS = [Question("bump_fwd", "bump", [33], threshold=0.5, onset=True, policy="forward")]
RDEF = ReflexDef(name="bump", predictions=["bump_fwd_33"], threshold=0.5)


def sim_cfg(seed=3, duration=9.0, **behaviour):
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="record", overrides=[
            "sim/robot=create2", "sim/arena=box_room", "sim/behaviour=wander", "sim/domain=nominal",
            f"duration_s={duration}", f"seed={seed}", "sim.behaviour.p_turn=0"]  # straight ahead: the wall at 1.25 m
            + [f"sim.behaviour.{k}={v}" for k, v in behaviour.items()])
    return load(cfg.sim)


def handmade(level=1200.0):
    """A frozen GVF over the two centre light bumps, least-squares fitted to 1 where either reads above ``level``."""
    columns, ranges = learning_columns(QUESTIONS, FEATURES)
    topo = Topology([LayerDef("real", FEATURES, question_groups(QUESTIONS), alpha=0.0, lam=0.0)], recorded=columns,
                    signal_ranges=ranges, learner=LearnerDef())
    grid = np.linspace(0, 3000, 61)
    cl, cr = (g.ravel() for g in np.meshgrid(grid, grid))
    active = topo.specs[0].encode_table({CENTRE[0]: cl, CENTRE[1]: cr})
    X = np.zeros((len(cl), topo.specs[0].n_features))
    np.put_along_axis(X, active, 1.0, axis=1)
    w, *_ = np.linalg.lstsq(X, (np.maximum(cl, cr) > level).astype(float), rcond=None)
    hordes = topo.build_hordes()
    hordes[0].weights = w[None, :]
    return topo, hordes


def episode(cfg, reflex=True, counterfactual=True, n=None, keep_rows=False, seed=0):
    topo, hordes = handmade()
    with Simulation(cfg) as sim:
        r = Reflex(RDEF, sim.period, np.random.default_rng(seed)) if reflex else None
        loop = ControlLoop(topo, hordes, QUESTIONS, FEATURES, sim.behaviour, r, RDEF.watched() if reflex else ())
        return run_episode(sim, loop, n or int(round(cfg.duration / sim.period)), counterfactual=counterfactual,
                           horizon=33, keep_rows=keep_rows)


@pytest.fixture(scope="module")
def runs():
    cfg = sim_cfg()
    return {"none": episode(cfg, reflex=False), "reflex": episode(cfg, keep_rows=True),
            "reflex_nocf": episode(cfg, counterfactual=False)}


def test_the_reflex_fires_before_the_bump_that_happens_without_it(runs):
    base, ep = runs["none"], runs["reflex"]
    on = onsets(base.bump)
    assert len(on), "the episode without a reflex must bump into the wall ahead"
    first_bump = int(on[0])
    fired = np.flatnonzero(ep.record["fired"])
    assert len(fired) and fired[0] < first_bump
    k = int(fired[0])
    assert not ep.bump[:first_bump + 33].any(), "the reflex backed off: no bump where the episode without it bumped"
    # up to the firing both episodes are the same packets (same seed, the same forward commands)
    np.testing.assert_array_equal(base.record["Y"][:k + 1], ep.record["Y"][:k + 1])
    # the counterfactual at the firing drives forward from the same state: it bumps when the episode without it did
    assert ep.firings[0]["k"] == k and ep.firings[0]["cf_first"] == first_bump - k
    f = firing_table(ep.firings, ep.bump, ep.record["value"], RDEF.threshold, 33, ep.period_s)
    assert bool(f["prevented"].iloc[0]) and not bool(f["false_alarm"].iloc[0])


def test_the_counterfactual_restores_the_exact_state(runs):
    a, b = runs["reflex"], runs["reflex_nocf"]
    assert len(a.firings) >= 1 and all(f["cf_first"] is not None for f in a.firings)
    for c in a.columns:
        np.testing.assert_array_equal(a.columns[c], b.columns[c], err_msg=c)
    for c in a.record:
        np.testing.assert_array_equal(a.record[c], b.record[c], err_msg=c)


def test_restore_is_exact_in_contact_with_a_wall():
    """Detours from packets where the robot pushes against the wall (and from others) leave the run as it was."""
    cfg = sim_cfg(seed=4, duration=8.0, backup_s=3.0)  # long back-offs: the contact and the wheels' lag last
    with Simulation(cfg) as sim:
        ref, row = [], {}
        for k in range(500):
            a, mu = sim.behaviour.act(k, row)
            row = sim.step(*sim.behaviour.wheels(a), action=a, mu=mu)
            ref.append(row)
    contact = [k for k, r in enumerate(ref) if r["bump_left"] or r["bump_right"]]
    assert contact, "the robot must reach the wall"
    at = set(contact[:3] + [contact[0] - 5, contact[-1] + 2, 40])
    with Simulation(cfg) as sim:
        rows, row = [], {}
        for k in range(500):
            if k in at:
                forward_counterfactual(sim, sim.behaviour.wheels(FORWARD), 25)
            a, mu = sim.behaviour.act(k, row)
            row = sim.step(*sim.behaviour.wheels(a), action=a, mu=mu)
            rows.append(row)
    pd.testing.assert_frame_equal(pd.DataFrame(rows), pd.DataFrame(ref))
    assert any(r["action"] == BACKWARD for r in rows[contact[0]:contact[0] + 5])


def test_the_offline_replay_gives_the_same_predictions_and_firing_decisions(runs):
    ep = runs["reflex"]
    topo, hordes = handmade()
    r = Reflex(RDEF, ep.period_s, np.random.default_rng(99))  # its coin is not used: the log says who acted
    loop = ControlLoop(topo, hordes, QUESTIONS, FEATURES, None, r, RDEF.watched())
    Y = loop.replay(ep.rows, ep.record["by"], ep.record["fired"])
    np.testing.assert_array_equal(Y, ep.record["Y"])
    tampered = ep.record["fired"].copy()
    k = int(np.flatnonzero(tampered)[0])
    tampered[k] = False
    loop = ControlLoop(topo, handmade()[1], QUESTIONS, FEATURES, None, r, RDEF.watched())
    with pytest.raises(ReplayMismatch, match=f"packet {k}: the log says the reflex did not fire"):
        loop.replay(ep.rows, ep.record["by"], tampered)


def test_rows_log_the_mu_of_who_acted(runs):
    ep = runs["reflex"]
    rec, cols = ep.record, ep.columns
    # the decision made on packet k is the action and mu logged in packet k + 1
    np.testing.assert_array_equal(cols["action"][1:], rec["action"][:-1])
    np.testing.assert_array_equal(cols["mu"][1:], rec["mu"][:-1])
    by_reflex = rec["by"][:-1] == BY_REFLEX
    assert by_reflex.any() and set(np.unique(cols["mu"][1:][by_reflex])) <= {0.5, 1.0}
    coins = int(np.sum(cols["mu"][1:][by_reflex] == 0.5))  # one coin per response (its first turn packet) ...
    assert len(ep.firings) - 1 <= coins <= len(ep.firings)  # ... unless the episode ends before the last one turns
    assert cols["action"][0] == 4 and cols["mu"][0] == 1.0  # packet 0: the robot was told nothing: stop


def test_the_episode_keeps_what_the_robot_read_and_was_told(runs):
    """The drive command and the light bumps of every packet, equal to the full rows (keep_rows) read one by one, as
    the integers of the Open Interface; the drive command of a packet is the wheels of the action logged in it (one
    pair per action: the command in effect, not a later one)."""
    ep = runs["reflex"]
    assert set(READING_COLUMNS) <= set(ep.columns)
    for c in READING_COLUMNS:
        plain = np.array([int(row[c]) for row in ep.rows])
        assert ep.columns[c].dtype == np.int64
        np.testing.assert_array_equal(ep.columns[c], plain, err_msg=c)
    pairs = {}
    for a, left, right in zip(ep.columns["action"][1:], ep.columns["requested_left_velocity"][1:],
                              ep.columns["requested_right_velocity"][1:]):
        pairs.setdefault(int(a), set()).add((int(left), int(right)))
    assert len(pairs) >= 2 and all(len(v) == 1 for v in pairs.values()), pairs
