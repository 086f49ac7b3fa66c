"""Off-policy GVFs wired in: a question names its target policy, the learning table carries rho = pi / mu, the topology
passes rho per GVF to GTD(lambda), and what cannot be right is refused (a TD learner on an off-policy question, an
off-policy question on a log without mu, a mixture of off-policy GVFs).  References are written differently: the
plain dense GTD(lambda) loop of gvf.learners.reference fed rho computed by hand from the action codes."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from gvf.features import FeatureSpec, SignalRange
from gvf.learners.reference import PlainGTDHorde
from gvf.policies import PolicyError
from gvf.topology import FeaturesDef, FeatureSignal, GroupDef, LayerDef, LearnerDef, MixtureDef, Topology, TopologyError
from irobot.actions import BACKWARD, FORWARD, TURN_LEFT
from irobot.logs.schema import LogFormatError
from transfer.sim2real.questions import Question, QuestionRow, question_groups, question_table, rho_column

GTD = LearnerDef(algorithm="gtd", lam=0.8, alpha=0.2, beta=0.05, form="instantaneous")


def _log(T=600, seed=0, with_mu=True):
    """A small log of a stochastic behaviour: a signal, a bump bit that tends to follow high signal, actions, mu."""
    rng = np.random.default_rng(seed)
    s = np.clip(np.cumsum(rng.normal(0, 40, T)) % 1000, 0, 999)
    bump = (s > 700) & (rng.random(T) < 0.7)
    action = rng.choice([FORWARD, BACKWARD, TURN_LEFT], size=T, p=[0.6, 0.2, 0.2])
    mu = np.where(action == FORWARD, 0.6, 0.2)
    df = pd.DataFrame({"t": np.arange(T) * 0.015, "light_bump_center_left_signal": s, "bump_left": bump})
    if with_mu:
        df["action"], df["mu"] = action.astype(np.uint8), mu
    return df


FEATURES = FeaturesDef([FeatureSignal("light_bump_center_left_signal", low=0, high=1000, tiles=6)], tilings=3)
QUESTIONS = [Question("bump_fwd", "bump_left", [8], threshold=0.5, policy="forward"),
             Question("bump", "bump_left", [8], threshold=0.5)]


def test_question_table_adds_rho_of_the_target_policy_computed_by_hand():
    df = _log()
    table, _ = question_table(df, QUESTIONS, FEATURES, "test log")
    assert rho_column(QUESTIONS[0]) == "rho/forward" and rho_column(QUESTIONS[1]) is None
    want = np.where(df["action"].to_numpy() == FORWARD, 1.0 / 0.6, 0.0)
    np.testing.assert_allclose(table["rho/forward"], want, rtol=0, atol=1e-15)
    assert [g.rho for g in question_groups(QUESTIONS)] == ["rho/forward", None]


def test_off_policy_question_on_a_log_without_mu_is_refused_naming_question_policy_and_log():
    with pytest.raises(LogFormatError) as e:
        question_table(_log(with_mu=False), QUESTIONS, FEATURES, "runs/real/spin.parquet")
    msg = str(e.value)
    assert "runs/real/spin.parquet" in msg and "'bump_fwd'" in msg and "'forward'" in msg and "mu" in msg
    # on-policy questions alone still work on such a log
    question_table(_log(with_mu=False), QUESTIONS[1:], FEATURES, "runs/real/spin.parquet")


def test_unknown_policy_is_refused_naming_the_question():
    with pytest.raises(PolicyError, match="'bump_x'.*unknown policy 'sideways'"):
        question_groups([Question("bump_x", "bump_left", [8], threshold=0.5, policy="sideways")])


def test_question_row_equals_the_question_table_bit_for_bit():
    df = _log(T=300, seed=3)
    table, _ = question_table(df, QUESTIONS, FEATURES, "log")
    row = QuestionRow(QUESTIONS, FEATURES)
    for k, packet in enumerate(df.to_dict("records")):
        got = row(packet)
        for name, col in table.items():
            assert got[name] == col[k], (name, k)


@pytest.mark.parametrize("action", [0.7, 1.5, -0.2, float("nan"), float("inf"), 5, -1, True])
def test_question_row_refuses_an_action_that_the_offline_check_refuses(action):
    """A non-integer action (0.7 used to be truncated to 0: forward, rho = 1 / mu) or one outside the codes: the
    packet-by-packet row refuses what question_table (irobot.actions.check_actions) refuses."""
    df = _log(T=3, seed=1)
    df["action"] = df["action"].astype(float if not isinstance(action, bool) else object)
    df.loc[1, "action"] = action
    with pytest.raises((PolicyError, LogFormatError, ValueError)):
        question_table(df, QUESTIONS, FEATURES, "log")
    row = QuestionRow(QUESTIONS, FEATURES)
    row(df.iloc[0].to_dict())
    with pytest.raises(PolicyError, match="action"):
        row(df.iloc[1].to_dict())


@pytest.mark.parametrize("action", [0, 1.0, np.int64(2), np.float64(1.0), np.uint8(0)])
def test_question_row_takes_integer_codes_of_any_type_as_the_offline_check_does(action):
    df = _log(T=2, seed=1)
    df["action"] = df["action"].astype(type(action) if not isinstance(action, int) else np.int64)
    df.loc[1, "action"] = action
    table, _ = question_table(df, QUESTIONS, FEATURES, "log")
    got = QuestionRow(QUESTIONS, FEATURES)
    got(df.iloc[0].to_dict())
    packet = {**df.iloc[1].to_dict(), "action": action}
    assert got(packet)["rho/forward"] == table["rho/forward"][1] == (1.0 / df["mu"][1] if int(action) == FORWARD
                                                                        else 0.0)


def _topology(table, ranges, learner=GTD, prior=None, layers=None):
    recorded = list(table)
    return Topology(layers or [LayerDef("real", FEATURES, question_groups(QUESTIONS), prior=prior or [])],
                    recorded=recorded, signal_ranges=ranges, learner=learner)


def test_td_learner_given_an_off_policy_question_is_refused():
    table, ranges = question_table(_log(), QUESTIONS, FEATURES, "log")
    with pytest.raises(TopologyError, match="group 'bump_fwd' asks an off-policy question .*rho/forward.*"
                                            "learner.algorithm='td'.*learner=gtd"):
        _topology(table, ranges, learner=LearnerDef(algorithm="td"))
    # a frozen TD layer (an adviser that only predicts) may answer it
    _topology(table, ranges, layers=[LayerDef("adv", FEATURES, question_groups(QUESTIONS), alpha=0.0)],
              learner=LearnerDef(algorithm="td"))


@pytest.mark.parametrize("cv", [None, "member"])
def test_off_policy_mixture_layer_weighs_its_losses_by_rho_of_each_row(cv):
    """A mixture of two members' off-policy GVFs (bump_fwd, about `forward`) and on-policy ones (bump): the layer's
    output is Hedge driven by hand with the members' outputs, the cumulants and, per GVF, rho_t computed by hand
    from row t's action and mu (1 / mu on forward, else 0; 1 for the on-policy GVF)."""
    from gvf.mixture import Hedge

    df = _log(T=800, seed=4)
    table, ranges = question_table(df, QUESTIONS, FEATURES, "log")
    members = [["a_bump_fwd_8", "a_bump_8"], ["b_bump_fwd_8", "b_bump_8"]]
    layers = [LayerDef("a", FEATURES, question_groups(QUESTIONS, "a_")),
              LayerDef("b", FEATURES, question_groups(QUESTIONS, "b_"), alpha=0.6),
              LayerDef("mix", groups=question_groups(QUESTIONS, "m_"),
                       mixture=MixtureDef(members=members, pool="gvf", eta=4.0, control_variate=cv))]
    topo = _topology(table, ranges, layers=layers)
    assert "rho/forward" in topo.used_signals()
    res = topo.run(table)
    col = {n: i for i, n in enumerate(topo.names)}
    rho = np.where(df["action"].to_numpy() == FORWARD, 1.0 / df["mu"].to_numpy(), 0.0)
    C = np.stack([table["q/bump_fwd"], table["q/bump"]], axis=1)
    width = np.array([np.subtract(*topo.ranges[n][::-1]) for n in ("m_bump_fwd_8", "m_bump_8")])

    def by_hand(R):
        hd = Hedge(2, [1 - 1 / 8] * 2, form=GTD.form, pools=[0, 1], eta=4.0, scale=width ** 2, control_variate=cv)
        return np.array([hd.step(res.predictions[t][[[col[n] for n in m] for m in members]],
                                 C[t] if t else None, R[t] if t and R is not None else None) for t in range(len(df))])

    got = res.predictions[:, [col["m_bump_fwd_8"], col["m_bump_8"]]]
    np.testing.assert_allclose(got, by_hand(np.stack([rho, np.ones(len(df))], axis=1)), rtol=0, atol=1e-12)
    assert np.abs(got[:, 0] - by_hand(None)[:, 0]).max() > 1e-6  # and rho mattered
    run = topo.online()  # one sample at a time: the same
    Y2 = np.array([run.step({k: v[t] for k, v in table.items()}) for t in range(len(df))])
    np.testing.assert_allclose(Y2, res.predictions, rtol=0, atol=1e-10)


def _reference(table, ranges, cumulants_of=None):
    """The plain dense GTD(lambda) loop over the same features; rho_t from row t's action, by hand."""
    spec = FeatureSpec([SignalRange("light_bump_center_left_signal", 0, 1000, 6)], tilings=3)
    active = spec.encode_table(table)
    T = len(active)
    gamma = 1 - 1 / 8
    ref = PlainGTDHorde(spec.n_features, np.array([gamma, gamma]), GTD.lam, GTD.alpha, GTD.beta, form=GTD.form)
    fwd = table["action_code"] == FORWARD
    rho_fwd = np.where(fwd, 1.0 / table["mu_raw"], 0.0)
    Y = np.zeros((T, 2))
    Y[0] = ref.predict(active[0])
    for t in range(1, T):
        c = np.array([table["q/bump_fwd"][t], table["q/bump"][t]]) if cumulants_of is None else cumulants_of(t)
        ref.update(active[t - 1], active[t], c, np.array([rho_fwd[t], 1.0]))
        Y[t] = ref.predict(active[t])
    return Y, ref


def test_topology_passes_rho_per_gvf_to_gtd_like_the_plain_loop():
    df = _log(T=800, seed=1)
    table, ranges = question_table(df, QUESTIONS, FEATURES, "log")
    topo = _topology(table, ranges)
    res = topo.run(table)
    ref_table = dict(table, action_code=df["action"].to_numpy(), mu_raw=df["mu"].to_numpy())
    Y, _ = _reference(ref_table, ranges)
    np.testing.assert_allclose(res.predictions, Y, rtol=0, atol=1e-10)
    # the online loop (values one sample at a time) is the same
    run = topo.online()
    Y2 = np.array([run.step({k: v[t] for k, v in table.items()}) for t in range(len(df))])
    np.testing.assert_allclose(Y2, Y, rtol=0, atol=1e-10)
    # and rho mattered: shifting the ratios by one row (the wrong transition) changes the predictions
    shifted = dict(table, **{"rho/forward": np.roll(table["rho/forward"], -1)})
    assert np.abs(_topology(shifted, ranges).run(shifted).predictions[:, 0] - Y[:, 0]).max() > 1e-3


def test_prior_on_an_off_policy_gvf_holds_its_weight_and_learns_the_residual_by_gtd():
    """y = w a + theta^T phi with w fixed at prior_weight: theta is GTD(lambda) on the cumulant of the residual,
    b c' = b c_t + gamma w a_t - w a_{t-1} (instantaneous: b = 1 - gamma); the on-policy GVF's weight learns."""
    df = _log(T=700, seed=2)
    df["prior_signal"] = np.sin(np.arange(len(df)) / 17.0) * 0.3 + 0.4  # a "prediction" of an earlier layer
    table, ranges = question_table(df, QUESTIONS, FEATURES, "log")
    table["p"] = df["prior_signal"].to_numpy()
    ranges["p"] = (0.0, 1.0)
    feats_p = FeaturesDef([FeatureSignal("p", tiles=4)], tilings=1)
    layers = [LayerDef("src", feats_p, [GroupDef("pa", "p", [8]), GroupDef("pb", "p", [8])], alpha=0.0),
              LayerDef("real", FEATURES, question_groups(QUESTIONS), prior=["pa_8", "pb_8"], prior_weight=0.7)]
    topo = Topology(layers, recorded=list(table), signal_ranges=ranges, learner=GTD)
    # the frozen source layer's weights make its output a real prior that varies with p
    hordes = topo.build_hordes()
    hordes[0].weights = np.tile(np.linspace(0.0, 0.6, topo.specs[0].n_features), (2, 1))
    loop = topo.online(hordes)
    Yt = np.array([loop.step({k: v[t] for k, v in table.items()}) for t in range(len(df))])
    a = Yt[:, topo.names.index("pa_8")]
    assert np.ptp(a) > 0.1
    gamma = 1 - 1 / 8
    b = 1 - gamma
    w = 0.7

    def residual(t):
        return np.array([table["q/bump_fwd"][t] + (gamma * w * a[t] - w * a[t - 1]) / b, table["q/bump"][t]])

    ref_table = dict(table, action_code=df["action"].to_numpy(), mu_raw=df["mu"].to_numpy())
    Y, _ = _reference(ref_table, ranges, cumulants_of=residual)
    j = topo.names.index("bump_fwd_8")
    np.testing.assert_allclose(Yt[:, j], Y[:, 0] + w * a, rtol=0, atol=1e-10)
    weights = loop._prior[1]["w"]
    assert weights[0] == 0.7  # off-policy: held
    assert abs(weights[1] - 0.7) > 1e-6  # on-policy: learned by TD(lambda), as before


def test_describe_names_the_rho_columns_only_for_off_policy_layers():
    table, ranges = question_table(_log(), QUESTIONS, FEATURES, "log")
    assert _topology(table, ranges).describe()[0]["rho"] == ["rho/forward", None]
    on = Topology([LayerDef("real", FEATURES, question_groups(QUESTIONS[1:]))], recorded=list(table),
                  signal_ranges=ranges, learner=GTD)
    assert "rho" not in on.describe()[0]
