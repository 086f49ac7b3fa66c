import numpy as np
import pytest

from transfer.features import FeatureSpec, SignalRange
from transfer.learners import Horde, gamma_from_steps
from transfer.topology import FeatureSignal, FeaturesDef, GroupDef, LayerDef, Topology, TopologyError


def _pulses(T=600):
    t = np.arange(T)
    return {"s1": (t % 20 < 6).astype(float), "s2": ((t - 3) % 20 < 6).astype(float),
            "s3": ((t - 6) % 20 < 6).astype(float)}


RANGES = {"s1": (0, 1), "s2": (0, 1), "s3": (0, 1)}


def _layers(strong_inputs=("p1_2", "p1_4", "p2_2")):
    return [
        LayerDef("p1", FeaturesDef([FeatureSignal("s1", tiles=1)], tilings=1), [GroupDef("p1", "s1", [2, 4])]),
        LayerDef("p2", FeaturesDef([FeatureSignal("s2", tiles=1)], tilings=1), [GroupDef("p2", "s2", [2])]),
        LayerDef("top", FeaturesDef([FeatureSignal(n) for n in strong_inputs], all_pairs=True, tilings=2, tiles=4),
                 [GroupDef("top", "s3", [4])]),
    ]


def test_names_ranges_and_layers():
    topo = Topology(_layers(), recorded=list(RANGES), signal_ranges=RANGES)
    assert topo.names == ["p1_2", "p1_4", "p2_2", "top_4"]
    assert topo.ranges["p1_4"] == (0.0, 4.0)  # cumulative: target range x 1 / (1 - gamma)
    assert topo.specs[2].n_active == 1 + (3 + 3) * 2


def test_run_equals_hand_composed_hordes():
    """The topology's online loop against two layers of Hordes wired by hand."""
    table = _pulses()
    T = len(table["s1"])
    topo = Topology(_layers(("p1_2", "p1_4")), recorded=list(RANGES), signal_ranges=RANGES)
    res = topo.run(table)
    spec1 = FeatureSpec([SignalRange("s1", 0, 1, 1)], tilings=1)
    spec_top = FeatureSpec([SignalRange("p1_2", 0, 2, 4), SignalRange("p1_4", 0, 4, 4)], pairs="all", tilings=2)
    h1 = Horde(spec1.n_features, gamma_from_steps([2, 4]), 0.9, 0.1)
    h_top = Horde(spec_top.n_features, gamma_from_steps([4]), 0.9, 0.1)
    x1 = spec1.encode_table(table)
    y1 = np.zeros((T, 2))
    y_top = np.zeros(T)
    for t in range(T - 1):
        h1.update(x1[t], x1[t + 1], [table["s1"][t + 1]] * 2)
        y1[t + 1] = h1.predict(x1[t + 1])
        xt, xn = (spec_top.stepper().step(y1[k]) for k in (t, t + 1))
        h_top.update(xt, xn, [table["s3"][t + 1]])
        y_top[t + 1] = h_top.predict(xn)[0]
    np.testing.assert_allclose(res.predictions[:, :2], y1, atol=1e-12)
    np.testing.assert_allclose(res.predictions[:, 3], y_top, atol=1e-12)


@pytest.mark.parametrize("mutate,message", [
    (lambda L: L[2].features.signals.append(FeatureSignal("nope")), "layer 'top': unknown signal 'nope'"),
    (lambda L: L[0].features.signals.append(FeatureSignal("top_4")),
     "layer 'p1' uses 'top_4', an output of layer 'top', which is a later layer"),
    (lambda L: L[2].features.signals.append(FeatureSignal("top_4")),
     "layer 'top' uses 'top_4', an output of layer 'top', which is this layer"),
    (lambda L: L[1].groups.append(GroupDef("empty", "s2", [])), "layer 'p2' group 'empty' is empty"),
    (lambda L: L[1].groups.append(GroupDef("fast", "s2", [0.5])), "timescale 0.5 steps is < 1 step"),
    (lambda L: L[1].groups.append(GroupDef("x", "s9", [2])), "unknown target signal 's9'"),
    (lambda L: L[1].groups.clear(), "layer 'p2' has no groups"),
    (lambda L: L[1].groups.append(GroupDef("p2", "s2", [2])), "GVF name 'p2_2' is used twice"),
])
def test_validation_messages(mutate, message):
    layers = _layers()
    mutate(layers)
    with pytest.raises(TopologyError, match=message):
        Topology(layers, recorded=list(RANGES), signal_ranges=RANGES)


def test_nan_in_target_is_reported_before_learning():
    table = _pulses()
    table["s3"][17] = np.nan
    topo = Topology(_layers(), recorded=list(RANGES), signal_ranges=RANGES)
    with pytest.raises(ValueError, match=r"signal 's3' is not finite \(NaN or inf\) at index 17"):
        topo.run(table)


def test_gammas_instead_of_steps():
    layers = [LayerDef("p", FeaturesDef([FeatureSignal("s1", tiles=1)], tilings=1),
                       [GroupDef("p", "s1", timescales=[], gammas=[0.75])])]
    assert Topology(layers, recorded=["s1"], signal_ranges=RANGES).names == ["p_4"]


@pytest.mark.parametrize("history,chunk", [(0, 7), (1, 10), (6, 7), (9, 4096)])
def test_offline_rows_in_chunks_equal_the_whole_table(history, chunk):
    from transfer.topology import _OfflineRows
    rng = np.random.default_rng(history)

    def spec():
        return FeatureSpec([SignalRange("a", 0, 1, 4), SignalRange("b", 0, 1, 3)], pairs="all", tilings=3,
                           history=history)
    table = {"a": rng.uniform(-0.2, 1.2, 500), "b": rng.uniform(0, 1, 500)}
    whole, chunked = spec(), spec()
    expect = whole.encode_table(table)
    rows = _OfflineRows(chunked, table, chunk=chunk)
    np.testing.assert_array_equal(np.stack([rows[t] for t in range(500)]), expect)
    assert chunked.clip_counts == whole.clip_counts  # each input counted once


def test_log_shorter_than_the_history():
    layers = [LayerDef("p", FeaturesDef([FeatureSignal("s1", tiles=1)], tilings=1, history=6),
                       [GroupDef("p", "s1", [2])])]
    res = Topology(layers, recorded=["s1"], signal_ranges=RANGES).run({"s1": np.array([0.0, 1.0, 1.0])})
    assert res.predictions.shape == (3, 1)
