import numpy as np
import pytest
from test_tiles import brute_force_tiles  # the tile coder's formula in plain Python, exact arithmetic

from gvf.features import FeatureSpec, MissingSignalError, SignalRange, TileCoder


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
    """The transform is a block per coder after the bias unit: a, b alone; (a, c) and (b, c) jointly (c has
    single=False).  The reference is the brute-force formula (nothing shared with transfer.features), with each
    block's size ``tilings * prod(tiles + 1)`` counted by hand."""
    t = _table()
    spec = _spec()
    rows = spec.encode_table(t)
    blocks = [(["a"], [0], [1], [4]), (["b"], [-2], [2], [3]), (["a", "c"], [0, 0], [1, 10], [4, 5]),
              (["b", "c"], [-2, 0], [2, 10], [3, 5])]
    expect = []
    for step in range(60):
        row, base = [0], 1  # the bias unit
        for names, low, high, tiles in blocks:
            x = [float(t[n][step]) for n in names]
            row += [base + i for i in brute_force_tiles(x, low, high, tiles, 3)]
            base += 3 * int(np.prod([k + 1 for k in tiles]))
        expect.append(row)
    assert base == 1 + 3 * 5 + 3 * 4 + 3 * 5 * 6 + 3 * 4 * 6 == spec.n_features
    assert np.array_equal(rows, np.array(expect))
    # and the public TileCoder agrees block by block
    coders = [TileCoder(lo, hi, ti, 3) for _, lo, hi, ti in blocks]
    inputs = [np.stack([t[n] for n in names], 1) for names, *_ in blocks]
    starts = np.cumsum([1] + [tc.n_features for tc in coders])
    assert np.array_equal(rows[:, 1:], np.concatenate([tc.encode(x) + b for tc, x, b in zip(coders, inputs, starts)],
                                                      axis=1))


def test_out_of_range_values_use_the_edge_tiles_of_the_formula():
    spec = _spec()
    t = {"a": np.array([-0.5, 1.5, 0.0, 1.0]), "b": np.array([3.0, -9.0, 2.0, -2.0]),
         "c": np.array([11.0, -1.0, 10.0, 0.0])}
    rows = spec.encode_table(t)
    for step in range(4):
        a, b, c = (float(t[n][step]) for n in "abc")
        expect = ([0] + [1 + i for i in brute_force_tiles([a], [0], [1], [4], 3)]
                  + [16 + i for i in brute_force_tiles([b], [-2], [2], [3], 3)]
                  + [28 + i for i in brute_force_tiles([a, c], [0, 0], [1, 10], [4, 5], 3)]
                  + [118 + i for i in brute_force_tiles([b, c], [-2, 0], [2, 10], [3, 5], 3)])
        assert rows[step].tolist() == expect, step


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
    with pytest.raises(MissingSignalError) as info:
        FeatureSpec([SignalRange("a", 0, 1, 2), SignalRange("b", 0, 1, 2)]).encode_table({"a": np.zeros(3)})
    # a ValueError naming the signal, printed as the message (a bare KeyError would show its repr); still a KeyError
    assert str(info.value) == "feature spec: signal(s) ['b'] not in the signal table (has ['a'])"
    assert isinstance(info.value, ValueError) and isinstance(info.value, KeyError) and info.value.missing == ["b"]
    bad = {"a": np.array([0.1, np.nan, 0.3])}
    with pytest.raises(ValueError, match="signal 'a' is not finite at index 1"):
        FeatureSpec([SignalRange("a", 0, 1, 2)]).encode_table(bad)


def test_clip_counts_per_signal():
    spec = FeatureSpec([SignalRange("a", 0, 1, 2), SignalRange("b", 0, 1, 2)], pairs="all")
    spec.encode_table({"a": np.array([-1, 0.5, 2.0]), "b": np.array([0.5, 0.5, 0.5])})
    assert spec.clip_counts == {"a": 2, "b": 0}
