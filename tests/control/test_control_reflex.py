"""The reflex's state machine: its fixed response, and mu = the probability of each action given the history, checked
against the empirical frequencies of many responses (a binomial bound), and its settings' errors."""
from __future__ import annotations

import numpy as np
import pytest

from irobot.actions import BACKWARD, STOP, TURN_LEFT, TURN_RIGHT
from transfer.control.reflex import Reflex, ReflexDef, ReflexError

DT = 0.015
RDEF = ReflexDef(name="bump", predictions=["bump_fwd_33"], threshold=0.5, stop_s=0.03, backup_s=0.3, turn_s=0.45)


def _response(reflex, high=0.9, low=0.1):
    """One whole response: fire on `high`, then feed `low` until the reflex is idle again."""
    out = [reflex.step(high)]
    while not reflex.idle:
        out.append(reflex.step(low))
    return out


def test_response_is_stop_backup_turn_then_idle():
    r = Reflex(RDEF, DT, np.random.default_rng(0))
    assert r.step(0.4) is None and r.idle  # below the threshold: the behaviour acts
    seq = _response(r)
    n_stop, n_back, n_turn = 2, 20, 30
    assert len(seq) == n_stop + n_back + n_turn == r.length
    assert seq[0][2] is True and not any(f for _, _, f in seq[1:])  # fired once, at the first packet
    assert [a for a, _, _ in seq[:n_stop]] == [STOP] * n_stop
    assert [a for a, _, _ in seq[n_stop:n_stop + n_back]] == [BACKWARD] * n_back
    turn = seq[n_stop + n_back][0]
    assert turn in (TURN_LEFT, TURN_RIGHT) and all(a == turn for a, _, _ in seq[n_stop + n_back:])
    assert [m for _, m, _ in seq] == [1.0] * (n_stop + n_back) + [0.5] + [1.0] * (n_turn - 1)
    assert r.step(0.4) is None  # idle again: below the threshold the behaviour acts
    # while it acts the prediction does not matter: a high value in mid-response fires nothing new
    seq2 = [r.step(0.9)] + [r.step(0.9) for _ in range(5)]
    assert [f for _, _, f in seq2] == [True] + [False] * 5


def test_mu_is_the_frequency_of_each_action_given_the_history():
    """Over many responses, at each packet of the response (its history: the packets since the firing and, in the
    turn, the direction already taken) the action taken is distributed as the logged mu says."""
    r = Reflex(RDEF, DT, np.random.default_rng(1))
    n = 4000
    seqs = [_response(r) for _ in range(n)]
    L = len(seqs[0])
    first_turn = 2 + 20
    for k in range(L):
        actions = np.array([s[k][0] for s in seqs])
        mus = np.array([s[k][1] for s in seqs])
        if k == first_turn:  # a fair coin: P(left) = mu = 1/2, within 4 standard errors
            assert np.all(mus == 0.5)
            p = np.mean(actions == TURN_LEFT)
            assert abs(p - 0.5) < 4 * np.sqrt(0.25 / n), p
        elif k < first_turn:  # forced: always the same action, mu = 1
            assert np.all(mus == 1.0) and len(set(actions)) == 1
        else:  # forced given the history: the direction of the first turn packet
            assert np.all(mus == 1.0)
            first = np.array([s[first_turn][0] for s in seqs])
            assert np.array_equal(actions, first)


@pytest.mark.parametrize("key,value,match", [
    ("predictions", [], "predictions: expected the names"),
    ("source", "elsewhere", "source: expected one of"),
    ("turn_s", 0.0, "turn_s: expected >= one packet"),
    ("backup_mm_s", 10.0, r"backup_mm_s: expected in \[-500.0, 0\)"),
    ("threshold", float("nan"), "threshold: expected a finite number"),
    ("horizon_s", 0.001, "horizon_s: expected >= one packet"),
])
def test_bad_settings_name_the_key(key, value, match):
    rdef = ReflexDef(**{**RDEF.__dict__, key: value})
    with pytest.raises(ReflexError, match=r"reflex \(bump\): " + match):
        Reflex(rdef, DT, np.random.default_rng(0))


def test_watched_names_follow_the_source():
    assert RDEF.watched() == ["bump_fwd_33"]
    assert ReflexDef(**{**RDEF.__dict__, "source": "adviser"}).watched() == ["adv0_bump_fwd_33"]
    assert not ReflexDef().enabled


def test_the_reflex_reads_the_bank_combination_by_source_bank():
    from transfer.control.reflex import ReflexDef

    assert ReflexDef(predictions=["bump_fwd_33"], source="bank").watched() == ["bank_bump_fwd_33"]
    assert ReflexDef(predictions=["bump_fwd_33"], source="adviser").watched() == ["adv0_bump_fwd_33"]
    assert ReflexDef(predictions=["bump_fwd_33"]).watched() == ["bump_fwd_33"]
