import numpy as np
import pytest

from transfer.features import FeatureSpec, SignalRange, TileCoder


def _table(T=60, seed=0):
    rng = np.random.default_rng(seed)
    return {"a": rng.uniform(0, 1, T), "b": rng.uniform(-2, 2, T), "c": rng.uniform(0, 10, T)}


def _spec(history=0):
    return FeatureSpec([SignalRange("a", 0, 1, 4), SignalRange("b", -2, 2, 3), SignalRange("c", 0, 10, 5, single=False)],
                       pairs=[["a", "c"], ["b", "c"]], tilings=3, history=history)


def test_layout_bias_transform_history():
    spec = _spec(history=2)
    rows = spec.encode_table(_table())
    # bias + (2 singles + 2 pairs) x 3 tilings x (1 + 2 history)
    assert spec.n_active == 1 + 4 * 3 * 3 == rows.shape[1]
    assert spec.n_features == 1 + spec.n_transform * 3
    assert np.all(rows[:, 0] == 0)
    assert rows.min() >= 0 and rows.max() < spec.n_features
    assert all(len(set(r)) == len(r) for r in rows)  # binary: no index twice


def test_blocks_equal_independent_tile_coders():
    t = _table()
    spec = _spec()
    rows = spec.encode_table(t)
    coders = [TileCoder(0, 1, 4, 3), TileCoder(-2, 2, 3, 3), TileCoder([0, 0], [1, 10], [4, 5], 3),
              TileCoder([-2, 0], [2, 10], [3, 5], 3)]
    inputs = [t["a"][:, None], t["b"][:, None], np.stack([t["a"], t["c"]], 1), np.stack([t["b"], t["c"]], 1)]
    base = 1
    expect = [np.zeros((60, 1), int)]
    for tc, x in zip(coders, inputs):
        expect.append(tc.encode(x) + base)
        base += tc.n_features
    assert np.array_equal(rows, np.concatenate(expect, axis=1))
    assert spec.n_features == base


def test_history_is_the_past_transform_shifted_by_block():
    spec = _spec(history=2)
    rows = spec.encode_table(_table())
    k = spec.n_transform_active
    now = rows[:, 1:1 + k]
    h1 = rows[:, 1 + k:1 + 2 * k] - spec.n_transform
    h2 = rows[:, 1 + 2 * k:] - 2 * spec.n_transform
    assert np.array_equal(h1[1:], now[:-1]) and np.array_equal(h2[2:], now[:-2])
    assert np.array_equal(h1[0], now[0]) and np.array_equal(h2[1], now[0])  # padded with the first step


def test_stepper_equals_batch():
    t = _table()
    spec = _spec(history=3)
    st = spec.stepper()
    online = np.stack([st.step(np.array([t[n][i] for n in spec.inputs])) for i in range(60)])
    assert np.array_equal(online, spec.encode_table(t))


def test_all_pairs_and_errors():
    spec = FeatureSpec([SignalRange(n, 0, 1, 2) for n in "xyz"], pairs="all", tilings=2)
    assert spec.pairs == [("x", "y"), ("x", "z"), ("y", "z")]
    with pytest.raises(ValueError, match="not among the signals"):
        FeatureSpec([SignalRange("x", 0, 1, 2)], pairs=[["x", "q"]])
    with pytest.raises(KeyError, match=r"\['b'\] not in the signal table"):
        FeatureSpec([SignalRange("a", 0, 1, 2), SignalRange("b", 0, 1, 2)]).encode_table({"a": np.zeros(3)})
    bad = {"a": np.array([0.1, np.nan, 0.3])}
    with pytest.raises(ValueError, match="signal 'a' is not finite at index 1"):
        FeatureSpec([SignalRange("a", 0, 1, 2)]).encode_table(bad)


def test_clip_counts_per_signal():
    spec = FeatureSpec([SignalRange("a", 0, 1, 2), SignalRange("b", 0, 1, 2)], pairs="all")
    spec.encode_table({"a": np.array([-1, 0.5, 2.0]), "b": np.array([0.5, 0.5, 0.5])})
    assert spec.clip_counts == {"a": 2, "b": 0}
