"""The random reflex (``reflex=random``: the control for firing itself) and the avoided-collision metric, against
references written differently:

* a random reflex driven by a plain loop over many idle packets fires ``rate_per_min`` times a minute, within a
  tolerance derived from its coins (the firings minus q times the throws is a martingale with binomial variance);
* on a short simulated episode the mu the loop logs is q at a firing out of contact and (1 - q) mu_b for a behaviour
  action (mu_b: what the behaviour itself returned, recorded by a wrapper), and the learning row's rho uses it;
* matching reads the same-seed run of the reference cell from a real MLflow sqlite store (``Tracker``), and says
  what is missing when there is none;
* the control report's collisions avoided equal a plain loop over seeds with scipy's t quantile.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from control_helpers import t_interval_by_hand

from gvf.topology import FeaturesDef, FeatureSignal, LayerDef, LearnerDef, Topology
from irobot.actions import BACKWARD, FORWARD
from sim.config import load
from sim.simulation import Simulation
from transfer.control.arm import learning_columns
from transfer.control.episode import run_episode
from transfer.control.loop import BY_BEHAVIOUR, ControlLoop
from transfer.control.matching import matched_rate
from transfer.control.reflex import RandomReflex, Reflex, ReflexDef, ReflexError, make_reflex
from transfer.control.report import build_control_report, control_runs, episodes_table
from transfer.experiments.reflex_control import reflex_tags, resolve_rate
from transfer.infra.tracking import Tracker, sweep_tag
from transfer.sim2real.questions import Question, QuestionRow, question_groups

DT = 0.015
CONF = Path(__file__).resolve().parents[2] / "conf"
# reflex=bump's response (back off 0.3 s, turn 0.45 s: 20 + 30 packets), fired by a coin
RANDOM = ReflexDef(name="random", kind="random", predictions=["bump_fwd_33"], rate_per_min=20.0)


# ---------------------------------------------------------------------------------------------------- (a) the rate
@pytest.mark.parametrize("rate,minutes", [(6.0, 100), (60.0, 200)])
def test_a_random_reflex_fires_at_its_rate(rate, minutes):
    r"""F firings in M minutes of n packets, T coin throws (idle packets).  The coins are independent Bernoulli(q),
    so F - q T is a martingale with variance E[T] q (1 - q).  Each firing takes L packets of which the first is a
    throw, so n = T + (L - 1) F - e with 0 <= e <= L - 1 (a response cut by the end), and with q chosen so that the
    rate is r, q N = r (1 + q (L - 1)) (N packets a minute):

        F - r M = ((F - q T) - q e) / (1 + q (L - 1)),

    within 4 standard deviations of the martingale plus the end effect."""
    reflex = make_reflex(ReflexDef(**{**RANDOM.__dict__, "rate_per_min": rate}), DT, np.random.default_rng(11))
    assert isinstance(reflex, RandomReflex) and reflex.length == 50
    n = int(round(minutes * 60 / DT))
    fired = throws = 0
    for _ in range(n):
        if reflex.idle:
            throws += 1
        out = reflex.step(0.0)  # the prediction is not read: a constant 0 must fire as often as anything
        if out is not None and out[2]:
            fired += 1
    q, L = reflex.q, reflex.length
    # the coins: binomial given the throws
    assert abs(fired - q * throws) <= 4 * math.sqrt(throws * q * (1 - q))
    # the rate
    sd = math.sqrt(throws * q * (1 - q)) / (1 + q * (L - 1))
    assert abs(fired - rate * minutes) <= 4 * sd + 1, (fired, rate * minutes, sd)


def test_rate_settings_are_checked():
    with pytest.raises(ReflexError, match="rate_per_min: a random reflex needs its firing rate"):
        make_reflex(ReflexDef(**{**RANDOM.__dict__, "rate_per_min": None}), DT, np.random.default_rng(0))
    with pytest.raises(ReflexError, match="holds at most 80.0 firings"):  # 4000 packets a minute, 50 a response
        make_reflex(ReflexDef(**{**RANDOM.__dict__, "rate_per_min": 81.0}), DT, np.random.default_rng(0))
    with pytest.raises(ReflexError, match="make the reflex with transfer.control.reflex.make_reflex"):
        Reflex(RANDOM, DT, np.random.default_rng(0))  # a threshold state machine would ignore the coin
    assert make_reflex(ReflexDef(**{**RANDOM.__dict__, "rate_per_min": 0.0}), DT, np.random.default_rng(0)).q == 0


# -------------------------------------------------------------------------------------- (b) mu on a short episode
CENTRE = ["light_bump_center_left_signal", "light_bump_center_right_signal"]
FEATURES = FeaturesDef([FeatureSignal(n, low=0, high=3000, tiles=4) for n in CENTRE], tilings=2)
QUESTIONS = [Question("bump_fwd", "bump", [33], threshold=0.5, onset=True, policy="forward")]


class Recording:
    """A behaviour that remembers the (action, mu) it returned for each packet's decision (its own, not the loop's)."""

    def __init__(self, behaviour):
        self.behaviour, self.returned = behaviour, {}

    def act(self, k, obs):
        a, mu = self.behaviour.act(k, obs)
        self.returned[k - 1] = (int(a), float(mu))  # the loop asks for the action of packet k - 1 -> k
        return a, mu

    def wheels(self, action):
        return self.behaviour.wheels(action)

    def interrupt(self):
        self.behaviour.interrupt()


def test_the_mu_the_loop_logs_for_a_random_firing_and_a_behaviour_action():
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="record", overrides=[
            "sim/robot=create2", "sim/arena=box_room", "sim/behaviour=wander", "sim/domain=nominal", "duration_s=15",
            "seed=5", "sim.behaviour.p_turn=0.05", "sim.behaviour.p_end_turn=0.1"])
    columns, ranges = learning_columns(QUESTIONS, FEATURES)
    topo = Topology([LayerDef("real", FEATURES, question_groups(QUESTIONS), alpha=0.0, lam=0.0)], recorded=columns,
                    signal_ranges=ranges, learner=LearnerDef(algorithm="gtd", alpha=0.0, beta=0.0))
    rate = 30.0
    with Simulation(load(cfg.sim)) as sim:
        reflex = make_reflex(ReflexDef(**{**RANDOM.__dict__, "rate_per_min": rate}), sim.period,
                             np.random.default_rng(3))
        behaviour = Recording(sim.behaviour)
        loop = ControlLoop(topo, topo.build_hordes(), QUESTIONS, FEATURES, behaviour, reflex, ["bump_fwd_33"])
        ep = run_episode(sim, loop, 1000, counterfactual=False, keep_rows=True, horizon=33)
    q = rate / (60 / DT - rate * (reflex.length - 1))  # the rate's coin probability, written out
    assert reflex.q == pytest.approx(q, rel=1e-12)
    rec, bump = ep.record, ep.bump
    fired = np.flatnonzero(rec["fired"])
    assert len(fired) >= 3, "the coin must fire a few times in 15 s at 30 a minute"
    # the behaviour's own decisions: mu = (1 - q) mu_b, plus q when it is the reflex's first action (backward)
    beh = np.flatnonzero(rec["by"] == BY_BEHAVIOUR)
    assert len(beh) > 200 and set(behaviour.returned) >= set(beh.tolist())
    for k in beh:
        a, mu_b = behaviour.returned[k]
        assert rec["action"][k] == a
        assert rec["mu"][k] == pytest.approx((1 - q) * mu_b + (q if a == BACKWARD else 0.0), rel=1e-12), k
    assert any(behaviour.returned[k][1] < 1 for k in beh)  # turns and forward drawn at random, not only forced
    # a firing out of contact, with the behaviour driving (no back-off of its own in the packets before): mu = q;
    # a firing when the behaviour would back off too: mu = q + (1 - q) 1 = 1
    backing = [k for k in beh if behaviour.returned[k][0] == BACKWARD]
    free = [k for k in fired if not bump[k] and not any(k - 25 <= j < k for j in backing)]
    assert free, "some firing must be made while the behaviour drives freely"
    for k in free:
        assert rec["action"][k] == BACKWARD and rec["mu"][k] == pytest.approx(q, rel=1e-12), k
    assert all(rec["mu"][k] == pytest.approx(q) or rec["mu"][k] == 1.0 for k in fired)
    # the row of packet k + 1 logs the decision of packet k, and the learning row's rho is pi / that mu
    np.testing.assert_array_equal(ep.columns["mu"][1:], rec["mu"][:-1])
    row = QuestionRow(QUESTIONS, FEATURES)
    for k in range(len(ep.rows) - 1):
        got = row(ep.rows[k + 1])["rho/forward"]
        want = (1.0 if rec["action"][k] == FORWARD else 0.0) / rec["mu"][k]
        assert got == pytest.approx(want, rel=1e-12), k


# ------------------------------------------------------------------------------------- (c) matching from the store
SWEEP = "ref-sweep"


def _control_run(tracker, *, seed, firings, duration=600.0, arm="frozen", reflex=None, sweep=SWEEP, status=None,
                 extra_metrics=None):
    """A stage=control run tagged as transfer.experiments.reflex_control tags its episodes."""
    reflex = reflex or ReflexDef(name="bump", predictions=["bump_fwd_33"], threshold=0.6, source="adviser")
    tags = {"stage": "control", "arm": arm, "seed": str(seed), "sweep": sweep, sweep_tag(sweep): "1",
            "git_commit": "test", **reflex_tags(reflex)}
    with tracker.run(f"{arm}-{reflex.name}-seed{seed}", tags) as run:
        run.log_metrics({"control/firings": firings, "control/duration_s": duration, **(extra_metrics or {})})
        if status == "FAILED":
            raise RuntimeError("a failed episode")
    return run.run_id


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("match")
    tracker = Tracker(f"sqlite:///{tmp}/mlflow.db", "reflex_control")
    ids = {}
    _control_run(tracker, seed=1, firings=10)  # an earlier run of the same cell and seed: the latest counts
    ids[1] = _control_run(tracker, seed=1, firings=90)  # 90 firings in 10 minutes: 9 a minute
    ids[2] = _control_run(tracker, seed=2, firings=30, duration=300.0)  # 6 a minute
    # decoys for seed 1: another sweep, another source, a random reflex, no reflex, another arm
    _control_run(tracker, seed=1, firings=500, sweep="other-sweep")
    _control_run(tracker, seed=1, firings=200, reflex=ReflexDef(name="bump", predictions=["x"], source="real"))
    _control_run(tracker, seed=1, firings=999, reflex=ReflexDef(name="random", predictions=["x"], kind="random",
                                                                 source="adviser", rate_per_min=1.0))
    _control_run(tracker, seed=1, firings=0, reflex=ReflexDef(name="none", source="adviser"))
    _control_run(tracker, seed=1, firings=300, arm="prior")
    with pytest.raises(RuntimeError):
        _control_run(tracker, seed=3, firings=40, status="FAILED")  # seed 3: only a failed run
    _control_run(tracker, seed=5, firings=60)  # seed 5: two thresholds
    _control_run(tracker, seed=5, firings=120, reflex=ReflexDef(name="bump", predictions=["x"], threshold=0.5,
                                                                 source="adviser"))
    return tracker, ids


def _matching(**kw):
    return ReflexDef(**{**RANDOM.__dict__, "rate_per_min": None, "match_sweep": SWEEP, "match_arm": "frozen",
                        "match_source": "adviser", **kw})


def test_matching_reads_the_same_seed_run_of_the_reference_cell(store):
    tracker, ids = store
    m1, m2 = matched_rate(tracker, _matching(), 1), matched_rate(tracker, _matching(), 2)
    assert (m1.rate_per_min, m1.run_id, m1.threshold) == (90 / 10.0, ids[1], 0.6)
    assert (m2.rate_per_min, m2.run_id) == (30 / 5.0, ids[2])
    assert matched_rate(tracker, _matching(match_threshold=0.5), 5).rate_per_min == 120 / 10.0
    assert matched_rate(tracker, _matching(match_threshold=0.6), 5).rate_per_min == 60 / 10.0
    # what the experiment does with it: the reflex at that rate, and tags saying where it came from
    rdef, tags = resolve_rate(_matching(), tracker, 1)
    assert rdef.rate_per_min == 9.0 and tags["reflex_rate_source"] == "matched"
    assert tags["reflex_match_run"] == ids[1] and float(tags["reflex_rate_per_min"]) == 9.0
    assert make_reflex(rdef, DT, np.random.default_rng(0)).q == pytest.approx(9.0 / (4000 - 9.0 * 49))
    given, tags = resolve_rate(_matching(rate_per_min=4.0), tracker, 1)  # a given rate is used as it is
    assert given.rate_per_min == 4.0 and tags["reflex_rate_source"] == "given"


def test_matching_errors_name_the_sweep_the_cell_and_the_seed(store):
    tracker, _ = store
    with pytest.raises(ReflexError) as e:
        matched_rate(tracker, _matching(), 4)
    msg = str(e.value)
    assert "reflex.match_sweep=ref-sweep" in msg and "arm=frozen" in msg and "seed=4" in msg
    assert "reflex_source=adviser" in msg and "rate_per_min" in msg
    with pytest.raises(ReflexError, match=r"seed=3.*\(FAILED\)"):
        matched_rate(tracker, _matching(), 3)
    with pytest.raises(ReflexError, match=r"seed=5\).*2 thresholds.*reflex.match_threshold"):
        matched_rate(tracker, _matching(), 5)
    with pytest.raises(ReflexError, match="seed=1.*no finished"):
        matched_rate(tracker, _matching(match_arm="warm_start"), 1)
    with pytest.raises(ReflexError, match="tracking is disabled"):
        matched_rate(Tracker("", "x", enabled=False), _matching(), 1)


# ---------------------------------------------------------------------------------- (d) the avoided collisions
def test_the_reports_collisions_avoided_equal_a_hand_computation(tmp_path):
    tracker = Tracker(f"sqlite:///{tmp_path}/mlflow.db", "reflex_control")
    sweep = "avoid-sweep"
    rng = np.random.default_rng(4)
    adviser = ReflexDef(name="bump", predictions=["bump_fwd_33"], threshold=0.6, source="adviser")
    none = ReflexDef(name="none")
    data = {}  # (cell key, seed) -> metrics
    for seed in range(5):
        for key, rdef, arm in (("none", none, "none"), ("frozen", adviser, "frozen")):
            if key == "frozen" and seed == 4:
                continue  # not paired: left out of the paired difference
            m1, m2 = (float(v) for v in rng.integers(3, 20, 2))
            m = {"control/collisions_first_min": m1, "control/collisions_per_min/1": m1,
                 "control/collisions_per_min/2": m2, "control/collisions": m1 + m2,
                 "control/collisions_per_min": (m1 + m2) / 2.0, "control/firings": float(rng.integers(0, 30)),
                 "control/duration_s": 120.0}
            data[key, seed] = m
            _control_run(tracker, seed=seed, firings=m["control/firings"], duration=120.0, arm=arm, reflex=rdef,
                         sweep=sweep, extra_metrics=m)
    rand = ReflexDef(name="random", predictions=["bump_fwd_33"], kind="random", rate_per_min=None,
                     match_sweep=sweep, match_arm="frozen", match_source="adviser")
    for seed in range(3):  # the random reflex on seeds 0-2, its rate matched to frozen (on the adviser)'s
        r, tags = resolve_rate(rand, tracker, seed)
        m1, m2 = (float(v) for v in rng.integers(3, 20, 2))
        m = {"control/collisions_first_min": m1, "control/collisions_per_min/1": m1,
             "control/collisions_per_min/2": m2, "control/collisions": m1 + m2,
             "control/collisions_per_min": (m1 + m2) / 2.0, "control/firings": 1.0, "control/duration_s": 120.0}
        data["random", seed] = m
        t = {"stage": "control", "arm": "none", "seed": str(seed), sweep_tag(sweep): "1", "git_commit": "test",
             **reflex_tags(r), **tags}
        with tracker.run(f"random-seed{seed}", t) as run:
            run.log_metrics(m)
    table, doc = build_control_report(episodes_table(control_runs(tracker.uri, sweep)))
    rows = table.set_index("cell")
    rcell = "random (matched to frozen (on the adviser))"
    assert set(rows.index) == {"no reflex", "frozen (on the adviser)", rcell}

    for cell, key, seeds in ((("frozen (on the adviser)"), "frozen", range(4)), (rcell, "random", range(3))):
        r = rows.loc[cell]
        for col, metric in (("avoided", "control/collisions"), ("avoided_first_min", "control/collisions_first_min"),
                            ("avoided_per_min", "control/collisions_per_min")):
            d = [data["none", s][metric] - data[key, s][metric] for s in seeds]
            want = t_interval_by_hand(d)
            got = (r[col], r[col + "_ci_low"], r[col + "_ci_high"])
            np.testing.assert_allclose(got, want, rtol=1e-12, err_msg=f"{cell} {col}")
        d2 = [data["none", s]["control/collisions_per_min/2"] - data[key, s]["control/collisions_per_min/2"]
              for s in seeds]
        c = doc["cells"][cell]["avoided_per_min"][2]
        np.testing.assert_allclose((c["mean"], c["low"], c["high"]), t_interval_by_hand(d2), rtol=1e-12)
    # the reference cell's collisions avoided beyond the random reflex, per seed: random - reference
    r = rows.loc[rcell]
    d = [data["random", s]["control/collisions"] - data["frozen", s]["control/collisions"] for s in range(3)]
    np.testing.assert_allclose((r["reference_minus_random"], r["reference_minus_random_ci_low"],
                                r["reference_minus_random_ci_high"]), t_interval_by_hand(d), rtol=1e-12)
    assert r["reference_cell"] == "frozen (on the adviser)"
    firings = [data["frozen", s]["control/firings"] / 2.0 for s in range(3)]  # the matched rates, per minute
    assert r["reflex_rate_per_min"] == pytest.approx(np.mean(firings))
    assert math.isnan(rows.loc["no reflex"].get("avoided", float("nan")))


def test_the_report_counts_a_random_run_once_per_seed(tmp_path):
    """Two runs of the same random cell and seed: the latest is counted (as for every cell)."""
    tracker = Tracker(f"sqlite:///{tmp_path}/mlflow.db", "reflex_control")
    rdef = ReflexDef(name="random", predictions=["x"], kind="random", rate_per_min=12.0)
    for c in (5.0, 7.0):
        t = {"stage": "control", "arm": "none", "seed": "0", sweep_tag("s"): "1", "git_commit": "t",
             **reflex_tags(rdef), "reflex_rate_source": "given", "reflex_rate_per_min": "12.0"}
        with tracker.run("r", t) as run:
            run.log_metrics({"control/collisions": c, "control/collisions_first_min": c})
    ep = episodes_table(control_runs(tracker.uri, "s"))
    assert ep["cell"].tolist() == ["random (12/min)"] and ep["control/collisions"].tolist() == [7.0]
