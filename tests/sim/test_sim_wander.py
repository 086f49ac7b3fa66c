"""`wander`: a stochastic closed-loop behaviour whose logged mu is the probability the action was drawn with.

References written differently from the code: Monte Carlo re-draws from a frozen state (the frequency of each
action is its mu), binomial intervals for per-step probabilities, a hand-written wheel table, and the closed loop of
``Simulation.run`` against the same behaviour driven step by step from outside."""
import copy
import math

import numpy as np
import pandas as pd
import pytest

from irobot.actions import ACTIONS, BACKWARD, FORWARD, STOP, TURN_LEFT, TURN_RIGHT
from irobot.logs.schema import FIELDS, LogFormatError, conform, read_parquet
from sim.behaviour import Wander, make_behaviour
from sim.config import ConfigError, WanderConfig, from_overrides
from sim.record import record, write_log
from sim.simulation import Simulation

PERIOD = 0.015
# (left, right) mm/s of each action at the defaults of conf/sim/behaviour/wander.yaml, written out by hand
HAND_WHEELS = {"forward": (200, 200), "backward": (-100, -100), "turn_left": (-150, 150), "turn_right": (150, -150),
               "stop": (0, 0)}


def wander(seed=0, **over) -> Wander:
    return Wander(WanderConfig(**over), np.random.default_rng(seed), PERIOD, 500.0)


def within_binomial(count: int, n: int, p: float, z: float = 5.0) -> bool:
    return abs(count - n * p) <= z * math.sqrt(n * p * (1 - p)) + 1


def redraw(beh: Wander, obs: dict, m: int = 4000) -> dict[int, tuple[int, set]]:
    """Draw the next action m times from copies of ``beh`` in its current state, each with a fresh rng:
    action -> (count, the mus reported for it)."""
    out: dict[int, tuple[int, set]] = {}
    for i in range(m):
        b = copy.copy(beh)  # the mode is held in immutable attributes: a shallow copy freezes it
        b.rng = np.random.default_rng(10_000 + i)
        a, mu = b.act(0, obs)
        c, mus = out.get(a, (0, set()))
        out[a] = (c + 1, mus | {mu})
    return out


def _states():
    """(label, behaviour in some state, obs of the next packet) along the modes of the policy."""
    b = wander(p_turn=0.1, p_end_turn=0.2, turn_away_s=0.06)
    yield "forward", copy.deepcopy(b), {}
    yield "forward, bumped", copy.deepcopy(b), {"bump_left": True}
    assert b.act(0, {"bump_left": True, "bump_right": True}) == (BACKWARD, 1.0)
    yield "backing off", copy.deepcopy(b), {}
    for _ in range(b.backup_packets - 1):
        assert b.act(0, {}) == (BACKWARD, 1.0)
    yield "turn away after both bumpers", copy.deepcopy(b), {}
    b.act(0, {})
    yield "turning away (forced)", copy.deepcopy(b), {}
    for _ in range(b.away_packets - 1):
        assert b.act(0, {})[1] == 1.0
    yield "turning (free)", copy.deepcopy(b), {"bump_right": True}  # hits are not acted on while turning


@pytest.mark.parametrize("label, beh, obs", list(_states()), ids=lambda x: x if isinstance(x, str) else "")
def test_mu_is_the_frequency_the_action_is_drawn_with(label, beh, obs):
    m = 4000
    drawn = redraw(beh, obs, m)
    for a, (count, mus) in drawn.items():
        assert len(mus) == 1, (label, ACTIONS[a], mus)  # one state, one probability per action
        mu = mus.pop()
        assert within_binomial(count, m, mu), (label, ACTIONS[a], count / m, mu)


def test_turn_starts_and_ends_at_the_configured_rates():
    """Long run without hits: of the packets in mode forward (the previous action was forward), a share p_turn
    start a turn, half of them left; of the free turning packets a share p_end_turn end the turn."""
    p_turn, p_end = 0.02, 0.05
    b = wander(seed=1, p_turn=p_turn, p_end_turn=p_end, turn_away_s=0.0)
    acts = np.array([b.act(k, {})[0] for k in range(200_000)])
    prev, cur = acts[:-1], acts[1:]
    fwd = prev == FORWARD
    starts = fwd & (cur != FORWARD)
    assert within_binomial(int(starts.sum()), int(fwd.sum()), p_turn)
    assert within_binomial(int((starts & (cur == TURN_LEFT)).sum()), int(starts.sum()), 0.5)
    turning = prev != FORWARD
    assert within_binomial(int((turning & (cur == FORWARD)).sum()), int(turning.sum()), p_end)
    assert not (turning & (cur != FORWARD) & (cur != prev)).any()  # a turn keeps its direction
    assert set(np.unique(acts)) == {FORWARD, TURN_LEFT, TURN_RIGHT}


def test_a_bump_forces_a_back_off_then_a_turn_away():
    b = wander()
    n_b, n_a = b.backup_packets, b.away_packets
    assert (n_b, n_a) == (40, 40)  # 0.6 s each at 15 ms
    seq = [b.act(0, {"bump_left": True})] + [b.act(k, {"bump_left": k % 2 == 0}) for k in range(1, n_b + n_a)]
    assert seq[:n_b] == [(BACKWARD, 1.0)] * n_b
    assert seq[n_b:] == [(TURN_RIGHT, 1.0)] * n_a  # away from the left bumper: clockwise
    b = wander()
    seq = [b.act(0, {"bump_right": True})] + [b.act(k, {}) for k in range(1, n_b + 1)]
    assert seq[-1] == (TURN_LEFT, 1.0)
    for react, expect in ((True, BACKWARD), (False, None)):
        b = wander(react_to_cliff=react)
        a, mu = b.act(0, {"cliff_front_left": True})
        assert (a == BACKWARD and mu == 1.0) if expect is not None else a != BACKWARD
    b = wander()
    b.act(0, {"bump_left": True})
    b.interrupt()  # a reflex took over: the behaviour starts again from forward
    a, mu = b.act(1, {})
    assert mu in (1 - b.cfg.p_turn, b.cfg.p_turn / 2) and a in (FORWARD, TURN_LEFT, TURN_RIGHT)


@pytest.mark.parametrize("key, value", [("p_turn", 1.5), ("p_end_turn", 0.0), ("backup_mm_s", 100.0),
                                        ("forward_mm_s", -5.0), ("turn_mm_s", 600.0), ("backup_s", 0.0)])
def test_bad_wander_settings_name_the_key(key, value):
    with pytest.raises(ConfigError, match=rf"^behaviour\.{key}: "):
        make_behaviour(WanderConfig(**{key: value}), np.random.default_rng(0), PERIOD, 500.0)


@pytest.fixture(scope="module")
def box_room_log():
    cfg = from_overrides("arena=box_room", "behaviour=wander", "duration_s=30", "seed=0")
    return cfg, record(cfg)


def test_logged_action_reproduces_the_wheel_commands(box_room_log):
    _, df = box_room_log
    assert df["action"].dtype == np.uint8 and df["mu"].dtype == np.float64
    hand = np.array([HAND_WHEELS[a] for a in ACTIONS])
    wheels = hand[df["action"].to_numpy()]
    np.testing.assert_array_equal(df["requested_left_velocity"].to_numpy(), wheels[:, 0])
    np.testing.assert_array_equal(df["requested_right_velocity"].to_numpy(), wheels[:, 1])
    assert STOP not in set(df["action"])  # wander never stops


def test_box_room_produces_bumps_and_back_offs(box_room_log):
    cfg, df = box_room_log
    c = cfg.behaviour
    bumped = (df["bump_left"] | df["bump_right"]).to_numpy()
    onsets = np.flatnonzero(bumped[1:] & ~bumped[:-1]) + 1
    a, mu = df["action"].to_numpy(), df["mu"].to_numpy()
    backoffs = np.flatnonzero((a[1:] == BACKWARD) & (a[:-1] != BACKWARD)) + 1
    assert len(onsets) >= 3 and len(backoffs) >= 3, (len(onsets), len(backoffs))
    for k in backoffs:  # a back-off follows a hit seen in the previous packet, forced for backup_s
        assert bumped[k - 1]
        assert (a[k:k + 40] == BACKWARD).all() and (mu[k:k + 40] == 1.0).all()
    # every logged probability is one the policy can state
    allowed = {FORWARD: {1 - c.p_turn, c.p_end_turn}, BACKWARD: {1.0},
               TURN_LEFT: {c.p_turn / 2, 1 - c.p_end_turn, 1.0, 0.5}, TURN_RIGHT: {c.p_turn / 2, 1 - c.p_end_turn, 1.0, 0.5}}
    for code, mus in allowed.items():
        assert set(np.unique(mu[a == code])) <= mus, ACTIONS[code]


def test_action_and_mu_round_trip_through_parquet(box_room_log, tmp_path):
    cfg, df = box_room_log
    path = write_log(df, tmp_path / "w.parquet", cfg)
    back, meta = read_parquet(path)
    pd.testing.assert_frame_equal(back, df)
    assert meta["actions"] == list(ACTIONS) and meta["behaviour"] == "wander"
    assert meta["action_wheels_mm_s"] == {a: list(map(float, w)) for a, w in HAND_WHEELS.items()}
    assert FIELDS["action"].derived and FIELDS["mu"].derived and FIELDS["action"].high == len(ACTIONS) - 1


def test_logs_without_actions_stay_valid_and_bad_codes_are_named():
    df = record(from_overrides("arena=flat", "behaviour=spin_constant", "duration_s=0.3"))
    assert "action" not in df and "mu" not in df  # open-loop behaviours log no action
    t = pd.DataFrame({"t": [0.0, 0.015, 0.03], "action": [0, 5, 1], "mu": [1.0, 0.5, 0.5]})
    with pytest.raises(LogFormatError, match=r"row 1, column 'action': expected an integer 0\.\.4"):
        conform(t)
    with pytest.raises(LogFormatError, match=r"row 2, column 'mu'"):
        conform(t.assign(action=[0, 1, 1], mu=[1.0, 0.5, 1.5]))


def test_same_seed_same_actions_another_seed_others():
    over = ("arena=box_room", "behaviour=wander", "duration_s=3", "sim.behaviour.p_turn=0.05")
    a = record(from_overrides(*over, "seed=2"))
    pd.testing.assert_frame_equal(a, record(from_overrides(*over, "seed=2")))
    b = record(from_overrides(*over, "seed=3"))
    assert not np.array_equal(a["action"], b["action"])


def test_driven_step_by_step_it_is_the_closed_loop_of_run():
    """The live-loop path (act, wheels, Simulation.step) reproduces Simulation.run packet for packet."""
    cfg = from_overrides("arena=box_room", "behaviour=wander", "duration_s=8", "seed=5",
                         "sim.behaviour.p_turn=0")  # straight into the wall 1.25 m ahead: bumps within the 8 s
    ref = record(cfg)
    assert (ref["action"] == BACKWARD).any()
    rows, row = [], {}
    with Simulation(cfg) as sim:
        for k in range(len(ref)):
            a, mu = sim.behaviour.act(k, row)
            row = sim.step(*sim.behaviour.wheels(a), action=a, mu=mu)
            rows.append(row)
    pd.testing.assert_frame_equal(conform(pd.DataFrame(rows), robot=cfg.robot.name), ref)


def test_a_reflex_overrides_the_behaviour_and_logs_its_own_mu():
    cfg = from_overrides("arena=box_room", "behaviour=wander", "duration_s=3", "seed=1")
    rows, row = [], {}
    with Simulation(cfg) as sim:
        beh = sim.behaviour
        for k in range(150):
            if 60 <= k < 80:
                a, mu = STOP, 1.0  # the reflex: stop ...
            elif 80 <= k < 90:
                a, mu = TURN_LEFT, 0.25  # ... and turn, drawn with its own (here made-up) probability
            else:
                a, mu = None, None
            if a is None:
                a, mu = beh.act(k, row)
            else:
                beh.interrupt()
            row = sim.step(*beh.wheels(a), action=a, mu=mu)
            rows.append(row)
        with pytest.raises(ValueError, match="both action and mu"):
            sim.step(0.0, 0.0, action=STOP)
        with pytest.raises(ValueError, match=r"step: mu: row 0: expected the probability"):
            sim.step(0.0, 0.0, action=STOP, mu=0.0)
    df = conform(pd.DataFrame(rows), robot=cfg.robot.name)
    assert (df["action"][60:80] == STOP).all() and (df["mu"][60:80] == 1.0).all()
    assert (df["requested_velocity"][60:80] == 0).all()
    assert (df["action"][80:90] == TURN_LEFT).all() and (df["mu"][80:90] == 0.25).all()
    first = df.iloc[90]  # the behaviour again, from mode forward
    assert first["mu"] in (1 - cfg.behaviour.p_turn, cfg.behaviour.p_turn / 2)
