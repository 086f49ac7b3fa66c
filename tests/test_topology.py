import numpy as np
import pytest

from gvf.features import FeatureSpec, SignalRange
from gvf.learners import Horde, gamma_from_steps
from gvf.topology import FeaturesDef, FeatureSignal, GroupDef, LayerDef, LearnerDef, Topology, TopologyError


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


@pytest.mark.parametrize("pretrained", [False, True])
def test_run_equals_hand_composed_hordes(pretrained):
    """The topology's online loop against two layers of Hordes wired by hand, every step from t = 0.  With pre-trained
    weights (a frozen adviser, warm start) y_0 = theta_0^T phi_0 is not 0, and the top layer's phi_0 reads it."""
    table = _pulses()
    T = len(table["s1"])
    topo = Topology(_layers(("p1_2", "p1_4")), recorded=list(RANGES), signal_ranges=RANGES)
    spec1 = FeatureSpec([SignalRange("s1", 0, 1, 1)], tilings=1)
    spec_top = FeatureSpec([SignalRange("p1_2", 0, 2, 4), SignalRange("p1_4", 0, 4, 4)], pairs="all", tilings=2)
    h1 = Horde(spec1.n_features, gamma_from_steps([2, 4]), 0.9, 0.1)
    h_top = Horde(spec_top.n_features, gamma_from_steps([4]), 0.9, 0.1)
    hordes = topo.build_hordes()
    if pretrained:
        rng = np.random.default_rng(1)
        w1, w_top = rng.uniform(0, 1, (2, spec1.n_features)), rng.uniform(0, 0.5, (1, spec_top.n_features))
        h1.weights, hordes[0].weights = w1, w1
        h_top.weights, hordes[2].weights = w_top, w_top
    res = topo.run(table, hordes=hordes)
    x1 = spec1.encode_table(table)
    y1 = np.zeros((T, 2))
    y_top = np.zeros(T)
    # step 0, computed on its own: theta_0^T phi_0 as a sum of the weights of the active features
    y1[0] = [h1.weights[i, x1[0]].sum() for i in range(2)]
    y_top[0] = h_top.weights[0, spec_top.stepper().step(y1[0])].sum()
    for t in range(T - 1):
        h1.update(x1[t], x1[t + 1], [table["s1"][t + 1]] * 2)
        y1[t + 1] = h1.predict(x1[t + 1])
        xt, xn = (spec_top.stepper().step(y1[k]) for k in (t, t + 1))
        h_top.update(xt, xn, [table["s3"][t + 1]])
        y_top[t + 1] = h_top.predict(xn)[0]
    if pretrained:
        assert np.all(y1[0] > 0) and y_top[0] > 0
    np.testing.assert_allclose(res.predictions[:, :2], y1, atol=1e-12)
    np.testing.assert_allclose(res.predictions[:, 3], y_top, atol=1e-12)


def test_online_steps_equal_the_offline_run():
    """Feeding the table sample by sample to Topology.online gives Topology.run's predictions (live == replay)."""
    table = _pulses(300)
    rng = np.random.default_rng(2)
    table["s3"] = table["s3"] + rng.normal(0, 0.1, 300)
    layers = _layers()
    layers[0].features.history = 3
    topo = Topology(layers, recorded=list(RANGES), signal_ranges=RANGES)
    offline = topo.run(table).predictions
    on = Topology(layers, recorded=list(RANGES), signal_ranges=RANGES).online()
    live = np.stack([on.step({k: float(v[t]) for k, v in table.items()}) for t in range(300)])
    np.testing.assert_allclose(live, offline, rtol=0, atol=1e-12)
    with pytest.raises(TopologyError, match="the sample lacks signal 's1'"):
        on.step({"s2": 0.0, "s3": 0.0})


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
    from gvf.topology import _OfflineRows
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


@pytest.mark.parametrize("form", ["cumulative", "instantaneous"])
def test_prior_equals_linear_td_lambda_on_the_features_and_the_prior(form):
    """A layer with a prior: y = w a + theta^T phi, w starting at 1, is linear TD(lambda) (accumulating traces) over
    the features [phi, a] -- written here as a plain dense loop."""
    table = _pulses(400)
    rng = np.random.default_rng(3)
    table["s3"] = table["s3"] + rng.normal(0, 0.2, 400)
    layers = [LayerDef("p1", FeaturesDef([FeatureSignal("s1", tiles=1)], tilings=1), [GroupDef("p1", "s1", [4])],
                       alpha=0.0, lam=0.0),
              LayerDef("top", FeaturesDef([FeatureSignal("s2", tiles=4), FeatureSignal("s3", low=-1, high=2)],
                                          tilings=2), [GroupDef("top", "s3", [4])], prior=["p1_4"])]
    learner = LearnerDef(lam=0.8, alpha=0.3, form=form)
    topo = Topology(layers, recorded=list(RANGES), signal_ranges=RANGES, learner=learner)
    hordes = topo.build_hordes()
    w1 = rng.uniform(0, 1, (1, topo.specs[0].n_features))
    hordes[0].weights = w1
    Y = topo.run(table, hordes=hordes).predictions
    # the plain loop
    x1 = topo.specs[0].encode_table(table)
    spec = FeatureSpec([SignalRange("s2", 0, 1, 4), SignalRange("s3", -1, 2, 8)], tilings=2)
    xa = spec.encode_table(table)
    n_f = spec.n_features
    a = np.array([w1[0, x1[t]].sum() for t in range(400)])
    gamma, lam, alpha = 0.75, 0.8, 0.3
    beta = 1.0 if form == "cumulative" else 1 - gamma

    def psi(t):
        v = np.zeros(n_f + 1)
        v[xa[t]] = 1.0
        v[n_f] = a[t]
        return v

    theta = np.zeros(n_f + 1)
    theta[n_f] = 1.0  # the prior's weight starts at 1: the GVF begins by copying the prior
    e = np.zeros(n_f + 1)
    ref = np.zeros(400)
    ref[0] = theta @ psi(0)
    for t in range(399):
        p_t, p_n = psi(t), psi(t + 1)
        step = alpha / len(xa[t])
        e = gamma * lam * e + step * p_t
        delta = beta * table["s3"][t + 1] + gamma * theta @ p_n - theta @ p_t
        theta = theta + delta * e
        ref[t + 1] = theta @ p_n
    assert ref[0] == pytest.approx(a[0]) and a[0] > 0
    np.testing.assert_allclose(Y[:, topo.names.index("top_4")], ref, atol=1e-10)
    np.testing.assert_allclose(Y[:, topo.names.index("p1_4")], a, atol=1e-12)


def test_prior_must_name_one_earlier_output_per_gvf():
    layers = [LayerDef("p1", FeaturesDef([FeatureSignal("s1", tiles=1)], tilings=1), [GroupDef("p1", "s1", [4])]),
              LayerDef("top", FeaturesDef([FeatureSignal("s2")]), [GroupDef("top", "s3", [4, 8])], prior=["p1_4"])]
    with pytest.raises(TopologyError, match="layer 'top' prior: 1 signals for 2 GVFs"):
        Topology(layers, recorded=list(RANGES), signal_ranges=RANGES)
    layers[1].prior = ["p1_4", "top_4"]
    with pytest.raises(TopologyError, match="'top_4' is not an output of an earlier layer"):
        Topology(layers, recorded=list(RANGES), signal_ranges=RANGES)


@pytest.mark.parametrize("trace", ["accumulating", "replacing"])
def test_a_layer_learned_a_chunk_at_a_time_equals_the_step_by_step_loop(trace):
    """Topology.run learns the layers fed by recorded signals a chunk at a time (Horde.learn_stream) and predicts a
    frozen one the same way; with a callback it steps them one by one.  Over 9,000 steps (three 4,096-step chunks,
    features with history), a frozen pre-trained layer, a learning one, and a layer on their outputs: the same
    predictions and weights."""
    rng = np.random.default_rng(5)
    table = _pulses(9000)
    table["s3"] = table["s3"] + rng.normal(0, 0.1, 9000)
    layers = _layers()
    layers[0].features.history = 2
    learner = LearnerDef(trace=trace, lam=0.8, alpha=0.1)
    runs = []
    for callback in (None, lambda t: None):
        topo = Topology(layers, recorded=list(RANGES), signal_ranges=RANGES, learner=learner)
        hordes = topo.build_hordes()
        frozen = Horde(hordes[1].n_features, hordes[1].gamma, 0.8, 0.0, trace=trace)
        frozen.weights = np.random.default_rng(1).uniform(0, 1, (1, hordes[1].n_features))
        hordes[1] = frozen
        runs.append(topo.run(table, hordes=hordes, callback=callback, every=1000))
    fast, loop = runs
    assert np.ptp(fast.predictions[:, 1]) > 0.5  # the layer does learn
    np.testing.assert_allclose(fast.predictions, loop.predictions, rtol=1e-10, atol=1e-12)
    for a, b in zip(fast.hordes, loop.hordes):
        np.testing.assert_allclose(a.weights, b.weights, rtol=1e-10, atol=1e-12)
        assert a.t == b.t


def test_a_mixture_member_that_joins_late_is_wired_as_hedge_with_its_awake_steps():
    """MixtureDef.awake_from: member b takes part from step 150 on; the layer's output is Hedge driven by hand with
    the members' outputs, the cumulants and the awake mask t >= awake_from; the description names it; a bad list is
    refused naming the layer and the key."""
    from gvf.mixture import Hedge
    from gvf.topology import MixtureDef

    table = _pulses(400)
    lay = [LayerDef("a", FeaturesDef([FeatureSignal("s1", tiles=1)], tilings=1), [GroupDef("a", "s3", [4])]),
           LayerDef("b", FeaturesDef([FeatureSignal("s2", tiles=1)], tilings=1), [GroupDef("b", "s3", [4])])]
    mix = LayerDef("m", groups=[GroupDef("m", "s3", [4])],
                   mixture=MixtureDef(members=[["a_4"], ["b_4"]], eta=3.0, awake_from=[0, 150]))
    topo = Topology(lay + [mix], recorded=list(RANGES), signal_ranges=RANGES)
    res = topo.run(table)
    col = {n: i for i, n in enumerate(topo.names)}
    hd = Hedge(2, [1 - 1 / 4], eta=3.0, scale=np.array([(topo.ranges["m_4"][1] - topo.ranges["m_4"][0]) ** 2]))
    ref = [hd.step(res.predictions[t][[[col["a_4"]], [col["b_4"]]]], [table["s3"][t]] if t else None,
                   awake_t=np.array([True, t >= 150]))[0] for t in range(400)]
    np.testing.assert_allclose(res.predictions[:, col["m_4"]], ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.predictions[:150, col["m_4"]], res.predictions[:150, col["a_4"]], atol=1e-12)
    assert topo.describe()[-1]["mixture"]["awake_from"] == [0, 150]
    with pytest.raises(TopologyError, match="mixture layer 'm': awake_from"):
        Topology(lay + [LayerDef("m", groups=[GroupDef("m", "s3", [4])],
                                 mixture=MixtureDef(members=[["a_4"], ["b_4"]], awake_from=[5, 150]))],
                 recorded=list(RANGES), signal_ranges=RANGES)


def test_members_woken_and_layers_started_while_the_stream_plays_equal_a_topology_built_with_those_steps():
    """OnlineRun.wake / start / set_weights (a live bank that grows): a frozen member whose weights are set at step
    149 and woken at 150, and a layer started at 150, while the run plays step by step, give exactly what
    ``Topology.run`` gives (its chunked path) for the topology built with awake_from [0, 150], start_step 150 and the
    weights from the start; a change of a step already run is refused, naming the layer."""
    from gvf.topology import MixtureDef

    NEVER = 2 ** 62
    table = _pulses(400)
    f1 = FeaturesDef([FeatureSignal("s1", tiles=1)], tilings=1)

    def layers(wake, start):
        return [LayerDef("a", f1, [GroupDef("a", "s3", [4])]),
                LayerDef("f", FeaturesDef([FeatureSignal("s2", tiles=2)], tilings=1), [GroupDef("f", "s3", [4])],
                         alpha=0.0, lam=0.0),
                LayerDef("m", groups=[GroupDef("m", "s3", [4])],
                         mixture=MixtureDef(members=[["a_4"], ["f_4"]], eta=3.0, awake_from=[0, wake])),
                LayerDef("c", f1, [GroupDef("c", "s3", [4])], prior=["m_4"], start_step=start)]

    built = Topology(layers(150, 150), recorded=list(RANGES), signal_ranges=RANGES)
    hb = built.build_hordes()
    W = np.arange(1.0, 1.0 + hb[1].n_features)[None, :] / 10.0
    hb[1].weights = W.copy()
    ref = built.run(table, hordes=hb).predictions

    live = Topology(layers(NEVER, NEVER), recorded=list(RANGES), signal_ranges=RANGES)
    run = live.online(live.build_hordes())
    Y = []
    for t in range(400):
        if t == 150:  # after step 149 ran: from the next step on
            run.set_weights("f", [0], W)
            run.wake("m", 1, 150)
            run.start("c", 150)
        Y.append(run.step({k: v[t] for k, v in table.items()}))
    Y = np.asarray(Y)
    col = {n: i for i, n in enumerate(live.names)}
    others = [j for n, j in col.items() if n != "f_4"]
    np.testing.assert_allclose(Y[:, others], ref[:, others], rtol=0, atol=1e-12)
    np.testing.assert_allclose(Y[150:, col["f_4"]], ref[150:, col["f_4"]], rtol=0, atol=1e-12)
    assert np.abs(Y[150:, col["m_4"]] - Y[150:, col["a_4"]]).max() > 1e-3  # the woken member counts
    with pytest.raises(TopologyError, match="layer 'm' member 1 is awake since step 150"):
        run.wake("m", 1, 500)
    late = Topology(layers(NEVER, NEVER), recorded=list(RANGES), signal_ranges=RANGES)
    run2 = late.online(late.build_hordes())
    for t in range(10):
        run2.step({k: v[t] for k, v in table.items()})
    with pytest.raises(TopologyError, match="steps up to 9 have run"):
        run2.wake("m", 1, 9)
    with pytest.raises(TopologyError, match="layer 'c' learns since step 150"):
        run.start("c", 500)
    with pytest.raises(TopologyError, match="layer 'a' learns"):
        run.set_weights("a", [0], W[:, :run.hordes[0].n_features])
    with pytest.raises(TopologyError, match="no layer 'x'"):
        run.wake("x", 0, 500)


def test_a_layer_that_starts_late_learns_from_its_start_step_as_a_fresh_learner_would():
    """LayerDef.start_step = 120: before it the layer predicts with its initial weights (0) and does not learn; from
    it on, it is exactly a fresh learner run on the stream from step 120 (the same features and cumulants)."""
    table = _pulses(400)
    feats = FeaturesDef([FeatureSignal("s1", tiles=1)], tilings=1)
    late = Topology([LayerDef("a", feats, [GroupDef("a", "s3", [4])], start_step=120)], recorded=list(RANGES),
                    signal_ranges=RANGES)
    fresh = Topology([LayerDef("a", feats, [GroupDef("a", "s3", [4])])], recorded=list(RANGES), signal_ranges=RANGES)
    Y = late.run(table).predictions
    Y0 = fresh.run({k: v[120:] for k, v in table.items()}).predictions
    np.testing.assert_array_equal(Y[:121], 0.0)
    np.testing.assert_allclose(Y[120:], Y0, rtol=0, atol=1e-12)
    assert late.describe()[0]["start_step"] == 120 and "start_step" not in fresh.describe()[0]
    with pytest.raises(TopologyError, match="layer 'a': start_step"):
        Topology([LayerDef("a", feats, [GroupDef("a", "s3", [4])], start_step=-1)], recorded=list(RANGES),
                 signal_ranges=RANGES)
