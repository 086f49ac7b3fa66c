"""The log-rate signal ``<column>_dlog<k>`` (transfer.sim2real.questions.log_rate) and the log signal
``<column>_log``: against a plain loop of math.log, the theorems they are for (a gain on the reading cancels in the
rate, shifts the log by a constant), their place in the learning table, and the packet-by-packet QuestionRow equal to
the table bit for bit."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from gvf.topology import FeaturesDef, FeatureSignal
from transfer.sim2real.questions import (LOG_RATE_FLOOR, Question, QuestionRow, log_rate, log_reading, log_signal,
                                         question_table, rate_signal, signal_sources)


def _plain(x, k, c):
    out = []
    for t in range(len(x)):
        past = x[t - k] if t >= k else x[0]
        out.append(math.log(x[t] + c) - math.log(past + c))
    return np.array(out)


@pytest.mark.parametrize("k", [1, 3, 5, 40])
def test_log_rate_equals_a_plain_loop(k):
    x = np.random.default_rng(k).uniform(0, 3000, 30)
    np.testing.assert_allclose(log_rate(x, k), _plain(x, k, LOG_RATE_FLOOR), rtol=0, atol=1e-12)


def test_a_gain_on_the_reading_cancels_without_a_floor():
    """x = g (d0 / (d + d0))^p: the rate does not depend on g; and driving at v it is p ln((d_{t-k} + d0) / (d_t +
    d0)), the geometry alone."""
    d0, p, v, dt, k = 0.035, 2.2, 0.2, 0.015, 5
    d = 0.3 - v * dt * np.arange(60)
    for g in (1000.0, 4300.0):
        x = g * (d0 / (d + d0)) ** p
        r = log_rate(x, k, floor=0.0)
        np.testing.assert_allclose(r[k:], p * np.log((d[:-k] + d0) / (d[k:] + d0)), rtol=1e-12)
        np.testing.assert_allclose(r[:k], p * np.log((d[0] + d0) / (d[:k] + d0)), rtol=1e-12, atol=1e-15)


def test_log_reading_is_the_log_and_a_gain_shifts_it_by_a_constant():
    x = np.random.default_rng(1).uniform(0, 4095, 50)
    np.testing.assert_allclose(log_reading(x), [math.log(v + LOG_RATE_FLOOR) for v in x], rtol=0, atol=1e-12)
    d0, p = 0.035, 2.2
    d = np.linspace(0.0, 0.3, 40)
    x = (d0 / (d + d0)) ** p
    shift = log_reading(4300.0 * x, floor=0.0) - log_reading(3010.0 * x, floor=0.0)
    np.testing.assert_allclose(shift, math.log(4300.0 / 3010.0), rtol=1e-12)


def test_names_and_sources():
    assert log_signal("light_bump_right_signal_log") == "light_bump_right_signal" and log_signal("bump") is None
    assert signal_sources("light_bump_right_signal_log") == ("light_bump_right_signal",)
    assert rate_signal("light_bump_center_left_signal_dlog5") == ("light_bump_center_left_signal", 5)
    assert rate_signal("light_bump_center_left_signal") is None and rate_signal("x_dlog0") is None
    assert signal_sources("light_bump_right_signal_dlog3") == ("light_bump_right_signal",)
    assert signal_sources("bump_dlog2") == ("bump_left", "bump_right")


def _log(T=200, seed=0):
    rng = np.random.default_rng(seed)
    s = np.clip(np.cumsum(rng.normal(0, 60, T)), 0, 3000)
    return pd.DataFrame({"t": np.arange(T) * 0.015, "light_bump_center_left_signal": s,
                         "bump_left": s > 2000, "bump_right": np.zeros(T, bool)})


FEATURES = FeaturesDef([FeatureSignal("light_bump_center_left_signal", low=0, high=1000),
                        FeatureSignal("light_bump_center_left_signal_dlog5"),
                        FeatureSignal("bump_dlog1", low=-2, high=2),
                        FeatureSignal("light_bump_center_left_signal_log")], tilings=2, tiles=4)
QUESTIONS = [Question("bump", "bump", [8], threshold=0.5, onset=True)]


def test_the_learning_table_holds_the_rate_with_its_default_range():
    df = _log()
    table, ranges = question_table(df, QUESTIONS, FEATURES, "log")
    s = df["light_bump_center_left_signal"].to_numpy()
    np.testing.assert_allclose(table["light_bump_center_left_signal_dlog5"], _plain(s, 5, LOG_RATE_FLOOR), atol=1e-12)
    assert ranges["light_bump_center_left_signal_dlog5"] == (-1.0, 1.0) and ranges["bump_dlog1"] == (-2.0, 2.0)
    # the log of the schema's range of a light bump, 0-4095 counts
    assert ranges["light_bump_center_left_signal_log"] == pytest.approx((math.log(20.0), math.log(4115.0)))
    np.testing.assert_allclose(table["light_bump_center_left_signal_log"], np.log(s + 20.0), rtol=0, atol=1e-12)
    bump = (df["bump_left"] | df["bump_right"]).to_numpy(float)
    np.testing.assert_allclose(table["bump_dlog1"], _plain(bump, 1, LOG_RATE_FLOOR), atol=1e-12)


def test_a_log_without_the_source_column_is_refused_naming_it():
    with pytest.raises(Exception, match="light_bump_center_left_signal_dlog5 \\(derived from "
                                        "light_bump_center_left_signal\\)"):
        question_table(_log().drop(columns="light_bump_center_left_signal"), QUESTIONS,
                       FeaturesDef([FeatureSignal("light_bump_center_left_signal_dlog5")]), "runs/x.parquet")


@pytest.mark.parametrize("features,questions", [
    (FEATURES, QUESTIONS),
    # derived columns named only inside other derived signals (not a feature or a target themselves)
    (FeaturesDef([FeatureSignal("bump_dlog2", low=-2, high=2),
                  FeatureSignal("light_bump_center_left_signal_log_dlog3")], tilings=2, tiles=4),
     [Question("c", "light_bump_center_left_signal", [8], threshold=900, onset=True)]),
])
def test_question_row_equals_the_table_bit_for_bit(features, questions):
    df = _log(T=300, seed=4)
    table, _ = question_table(df, questions, features, "log")
    row = QuestionRow(questions, features)
    for k, packet in enumerate(df.to_dict("records")):
        got = row(packet)
        for name, col in table.items():
            assert got[name] == col[k], (name, k)
