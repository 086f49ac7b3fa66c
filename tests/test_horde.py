"""The Horde against the equations: hand-derived steps, a plain-loop reference, the online lambda-return."""
import numpy as np
import pytest

from gvf.learners import DivergenceError, Horde, gamma_from_steps
from gvf.learners.reference import PlainHorde

TRACES = ["accumulating", "replacing", "true_online"]
FORMS = ["cumulative", "instantaneous"]

# Two steps by hand: 4 features, phi_0 = {0,1}, phi_1 = {1,2}, phi_2 = {2,3}; gamma 0.5, lambda 0.8, alpha 0.2
# (alpha_t = 0.1 with two active features); cumulants c_1 = 1, c_2 = 2.
#   step 1: theta_0 = 0 so delta_1 = c_1 = 1; e_0 = 0.1 on {0,1}; theta_1 = 0.1 on {0,1} (every trace type).
#   step 2: V(phi_1) = 0.1, V(phi_2) = 0, delta_2 = 2 - 0.1 = 1.9.
#     accumulating: e_1 = 0.4 e_0 + 0.1 phi_1 = [0.04, 0.14, 0.1, 0]; theta_2 = theta_1 + 1.9 e_1
#     replacing:    e_1 = [0.04, 0.1, 0.1, 0];                         theta_2 = theta_1 + 1.9 e_1
#     true online:  e_1 = 0.4 e_0 + 0.1 phi_1 - 0.1*0.4*(e_0.phi_1) phi_1 = [0.04, 0.136, 0.096, 0];
#                   theta_2 = theta_1 + (1.9 + 0.1 - 0) e_1 - 0.1 (0.1 - 0) phi_1
#   instantaneous (beta = 0.5): cumulants 0.5, 1; accumulating: theta_1 = 0.05 on {0,1};
#     delta_2 = 1 - 0.05 = 0.95; theta_2 = theta_1 + 0.95 e_1 (the trace carries alpha, not beta)
HAND = {
    ("accumulating", "cumulative"): ([0.1, 0.1, 0, 0], [1.0, 1.9], [0.176, 0.366, 0.19, 0.0]),
    ("replacing", "cumulative"): ([0.1, 0.1, 0, 0], [1.0, 1.9], [0.176, 0.29, 0.19, 0.0]),
    ("true_online", "cumulative"): ([0.1, 0.1, 0, 0], [1.0, 1.9], [0.18, 0.362, 0.182, 0.0]),
    ("accumulating", "instantaneous"): ([0.05, 0.05, 0, 0], [0.5, 0.95], [0.088, 0.183, 0.095, 0.0]),
}


@pytest.mark.parametrize("trace,form", list(HAND))
def test_hand_derived_two_steps(trace, form):
    theta1, deltas, theta2 = HAND[(trace, form)]
    h = Horde(4, np.array([0.5]), lam=0.8, alpha=0.2, trace=trace, form=form)
    phi = [np.array([0, 1]), np.array([1, 2]), np.array([2, 3])]
    d1 = h.update(phi[0], phi[1], [1.0])
    assert d1[0] == pytest.approx(deltas[0])
    assert np.allclose(h.weights[0], theta1)
    d2 = h.update(phi[1], phi[2], [2.0])
    assert d2[0] == pytest.approx(deltas[1])
    assert np.allclose(h.weights[0], theta2, atol=1e-12)


def _stream(rng, n_features, T, n_active=(3, 9)):
    return [rng.choice(n_features, size=rng.integers(*n_active), replace=False) for _ in range(T + 1)]


@pytest.mark.parametrize("trace", TRACES)
@pytest.mark.parametrize("form", FORMS)
def test_equals_plain_loop_on_random_streams(trace, form):
    rng = np.random.default_rng(TRACES.index(trace) * 10 + FORMS.index(form))
    nf, T = 40, 2500
    # groups: rho = 0 (gamma 0; lambda 0), shared rho with different alphas, long-memory rho = 0.99
    gamma = np.array([0.0, 0.5, 0.5, 0.5, 0.9, 0.99, 0.8, 0.3])
    lam = np.array([0.9, 0.9, 0.9, 0.9, 0.0, 1.0, 0.95, 0.6])
    alpha = rng.uniform(0.02, 0.15, size=gamma.size)
    if trace == "true_online":
        alpha[2] = alpha[1]  # two GVFs sharing a dutch trace
    h = Horde(nf, gamma, lam, alpha, trace=trace, form=form)
    ref = PlainHorde(nf, gamma, lam, alpha, trace=trace, form=form)
    phis = _stream(rng, nf, T)
    for t in range(T):
        if t == 1200:  # a stream whose consecutive calls do not chain (cache miss path)
            phis[t] = rng.choice(nf, size=5, replace=False)
        c = rng.normal(size=gamma.size)
        np.testing.assert_allclose(h.update(phis[t], phis[t + 1], c), ref.update(phis[t], phis[t + 1], c),
                                   rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(h.weights, ref.weights, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(h.predict(phis[-1]), ref.predict(phis[-1]), rtol=1e-9, atol=1e-10)


def online_lambda_return(phis, c, gamma, lam, alpha):
    """The online lambda-return algorithm (van Seijen & Sutton 2014, Sec. 3), by brute force in O(T^3).

    For every horizon h, theta^h_{k+1} = theta^h_k + alpha_k (G^{lambda|h}_k - theta^h_k . phi_k) phi_k from
    theta^h_0 = 0, with the interim lambda-return G^{lambda|h}_k = (1 - lambda) sum_{n=1}^{h-k-1} lambda^{n-1} G^(n)_k
    + lambda^{h-k-1} G^(h-k)_k and n-step returns bootstrapping on theta_{k+n-1} = theta^{k+n-1}_{k+n-1}.
    Returns theta_t = theta^t_t for t = 0..T.
    """
    T = len(phis) - 1
    thetas = [np.zeros(phis.shape[1])]
    for h in range(1, T + 1):
        th = np.zeros(phis.shape[1])
        for k in range(h):
            G = 0.0
            for n in range(1, h - k + 1):
                ret = sum(gamma ** (i - 1) * c[k + i] for i in range(1, n + 1))
                ret += gamma ** n * thetas[k + n - 1] @ phis[k + n]
                w = (1 - lam) * lam ** (n - 1) if n < h - k else lam ** (h - k - 1)
                G += w * ret
            a_k = alpha / max(1, np.count_nonzero(phis[k]))
            th = th + a_k * (G - th @ phis[k]) * phis[k]
        thetas.append(th)
    return thetas


@pytest.mark.parametrize("lam", [0.0, 0.5, 0.9, 1.0])
def test_true_online_equals_online_lambda_return(lam):
    rng = np.random.default_rng(7)
    nf, T, gamma, alpha = 6, 24, 0.8, 0.6
    act = _stream(rng, nf, T, n_active=(1, 4))  # varying ||phi||_0, so alpha_t varies
    phis = np.zeros((T + 1, nf))
    for t, a in enumerate(act):
        phis[t, a] = 1.0
    c = rng.normal(size=T + 1)
    expect = online_lambda_return(phis, c, gamma, lam, alpha)
    h = Horde(nf, np.array([gamma]), lam=lam, alpha=alpha, trace="true_online")
    for t in range(T):
        h.update(act[t], act[t + 1], [c[t + 1]])
        np.testing.assert_allclose(h.weights[0], expect[t + 1], atol=1e-10, rtol=0)


def test_lambda_zero_all_traces_are_td0():
    rng = np.random.default_rng(3)
    nf, T = 12, 300
    act = _stream(rng, nf, T)
    c = rng.normal(size=T + 1)
    theta = np.zeros(nf)  # TD(0) by hand: theta += alpha_t delta phi_t
    for t in range(T):
        delta = c[t + 1] + 0.7 * theta[act[t + 1]].sum() - theta[act[t]].sum()
        theta[act[t]] += 0.3 / len(act[t]) * delta
    for trace in TRACES:
        h = Horde(nf, np.array([0.7]), lam=0.0, alpha=0.3, trace=trace)
        for t in range(T):
            h.update(act[t], act[t + 1], [c[t + 1]])
        np.testing.assert_allclose(h.weights[0], theta, atol=1e-12)


def test_lambda_one_accumulating_sums_to_monte_carlo_with_small_steps():
    # With lambda = 1 and a tiny step size the weights barely move within the stream, and the total TD(1) update
    # tends to the Monte-Carlo update sum_t alpha_t (G_t - 0) phi_t from theta = 0 (Sutton & Barto 2018, Sec. 12.3).
    rng = np.random.default_rng(5)
    nf, T, gamma, alpha = 10, 200, 0.9, 1e-7
    act = _stream(rng, nf, T)
    c = rng.uniform(0, 1, size=T + 1)
    G = np.zeros(T + 1)
    for t in range(T - 1, -1, -1):
        G[t] = c[t + 1] + gamma * G[t + 1]
    mc = np.zeros(nf)
    for t in range(T):
        mc[act[t]] += alpha / len(act[t]) * G[t]
    h = Horde(nf, np.array([gamma]), lam=1.0, alpha=alpha)
    for t in range(T):
        h.update(act[t], act[t + 1], [c[t + 1]])
    np.testing.assert_allclose(h.weights[0], mc, rtol=1e-4)


def test_float32_tracks_float64():
    rng = np.random.default_rng(11)
    nf, T = 30, 2000
    act = _stream(rng, nf, T)
    g = gamma_from_steps([1, 4, 30])
    h64, h32 = (Horde(nf, g, 0.9, 0.1, dtype=d) for d in (np.float64, np.float32))
    for t in range(T):
        c = rng.uniform(0, 1, 3)
        h64.update(act[t], act[t + 1], c)
        h32.update(act[t], act[t + 1], c)
    assert h32.weights.dtype == np.float32
    np.testing.assert_allclose(h32.weights, h64.weights, atol=2e-4 * np.abs(h64.weights).max())


def test_divergence_names_gvf_and_step():
    h = Horde(3, np.array([0.5, 0.9]), lam=0.9, alpha=50.0, names=["calm", "wild"])
    act = [np.array([0, 1]), np.array([1, 2])]
    with pytest.raises(DivergenceError, match=r"GVF '(calm|wild)' diverged at step \d+"):
        for t in range(10000):
            h.update(act[t % 2], act[(t + 1) % 2], [1e30, 1e300])


def test_gamma_from_steps_and_bad_hyperparameters():
    assert gamma_from_steps(4) == 0.75 and gamma_from_steps(1) == 0.0
    with pytest.raises(ValueError, match=">= 1 step"):
        gamma_from_steps(0.5)
    with pytest.raises(ValueError, match=r"gamma must lie in \[0, 1\)"):
        Horde(3, np.array([1.0]))
    with pytest.raises(ValueError, match="trace must be one of"):
        Horde(3, np.array([0.5]), trace="dutch")
    with pytest.raises(ValueError, match=r"lam must be a scalar or have shape \(2,\)"):
        Horde(3, np.array([0.5, 0.6]), lam=np.array([0.1, 0.2, 0.3]))
    h = Horde(3, np.array([0.5]))
    with pytest.raises(IndexError, match="outside"):
        h.update(np.array([0, 3]), np.array([1]), [0.0])


def test_save_load_roundtrip_and_no_pickle(tmp_path):
    rng = np.random.default_rng(2)
    h = Horde(20, gamma_from_steps([2, 8]), lam=np.array([0.9, 0.5]), alpha=0.2, trace="replacing",
              form="instantaneous", names=["a_2", "a_8"])
    act = _stream(rng, 20, 100)
    for t in range(100):
        h.update(act[t], act[t + 1], rng.normal(size=2))
    h.save(tmp_path / "horde")
    h2 = Horde.load(tmp_path / "horde")
    np.testing.assert_array_equal(h2.weights, h.weights)
    assert (h2.trace, h2.form, h2.names) == ("replacing", "instantaneous", ["a_2", "a_8"])
    np.testing.assert_array_equal(h2.lam, h.lam)
    # an object array in the npz would need pickle: refused
    np.savez(tmp_path / "evil.npz", weights=np.array([object()], dtype=object))
    (tmp_path / "evil.json").write_text((tmp_path / "horde.json").read_text())
    with pytest.raises(ValueError, match="cannot read weights"):
        Horde.load(tmp_path / "evil")
    np.savez(tmp_path / "bad.npz", weights=np.zeros((2, 5)))
    (tmp_path / "bad.json").write_text((tmp_path / "horde.json").read_text())
    with pytest.raises(ValueError, match=r"weights of shape \(2, 5\), expected \(2, 20\)"):
        Horde.load(tmp_path / "bad")


def test_weights_setter_keeps_learning_consistent():
    rng = np.random.default_rng(4)
    nf, T = 15, 400
    act = _stream(rng, nf, T)
    g = np.array([0.6, 0.95])
    h, ref = Horde(nf, g, 0.9, 0.1), PlainHorde(nf, g, 0.9, 0.1)
    w0 = rng.normal(size=(2, nf))
    h.weights = w0
    for gvf, w in zip(ref.gvfs, w0):
        gvf.theta = w.copy()
    for t in range(T):
        c = rng.normal(size=2)
        h.update(act[t], act[t + 1], c)
        ref.update(act[t], act[t + 1], c)
    np.testing.assert_allclose(h.weights, ref.weights, atol=1e-10)


@pytest.mark.parametrize("trace", TRACES)
def test_reset_traces_starts_a_new_stream(trace):
    """After ``reset_traces`` a Horde learns a new stream exactly as a fresh Horde given the same weights does (zero
    traces, zero dutch V_old), and not as the same Horde would without the reset (its old traces would carry over)."""
    import copy

    rng = np.random.default_rng(40 + TRACES.index(trace))
    nf, T1, T2 = 30, 400, 150
    # a direct group (rho = 0), a shared trace, a long-memory trace
    gamma = np.array([0.0, 0.8, 0.8, 0.95])
    lam = np.array([0.9, 0.9, 0.9, 0.95])
    alpha = np.array([0.1, 0.05, 0.08, 0.03])
    h = Horde(nf, gamma, lam, alpha, trace=trace)
    first, second = _stream(rng, nf, T1), _stream(rng, nf, T2)
    c1, c2 = rng.normal(1.0, 1.0, (T1, gamma.size)), rng.normal(-1.0, 1.0, (T2, gamma.size))
    for t in range(T1):
        h.update(first[t], first[t + 1], c1[t])
    no_reset = copy.deepcopy(h)
    h.reset_traces()
    fresh = Horde(nf, gamma, lam, alpha, trace=trace)
    fresh.weights = h.weights
    np.testing.assert_array_equal(fresh.weights, h.weights)
    np.testing.assert_array_equal(h.weights, no_reset.weights)  # the reset keeps the weights
    d_reset, d_fresh, d_no = [], [], []
    for t in range(T2):
        d_reset.append(h.update(second[t], second[t + 1], c2[t]))
        d_fresh.append(fresh.update(second[t], second[t + 1], c2[t]))
        d_no.append(no_reset.update(second[t], second[t + 1], c2[t]))
    np.testing.assert_allclose(np.array(d_reset), np.array(d_fresh), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(h.weights, fresh.weights, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(h.predict(second[-1]), fresh.predict(second[-1]), rtol=1e-9, atol=1e-12)
    # without the reset the first steps of the new stream still carry the old traces: different updates
    gap = np.abs(np.array(d_no) - np.array(d_fresh))
    assert gap[:, 1:].max() > 1e-3, gap[:, 1:].max()  # the GVFs with traces (rho > 0)
    assert np.abs(no_reset.weights - fresh.weights)[1:].max() > 1e-3


# ------------------------------------------------------------------------- many steps at once (Horde.learn_stream)
@pytest.mark.parametrize("trace", TRACES)
@pytest.mark.parametrize("form", FORMS)
def test_learn_stream_equals_the_plain_loop_in_chunks(trace, form):
    """learn_stream over a stream cut into chunks (each continuing from the last row of the one before) against
    PlainHorde (dense traces, one GVF at a time) stepped in a loop: every prediction and the final weights.
    The groups cover rho = 0, a shared trace and a long memory that moves the epoch (rho = 0.2 crosses 1e-4)."""
    rng = np.random.default_rng(7 + TRACES.index(trace) * 3 + FORMS.index(form))
    nf, T, k = 50, 1800, 6
    gamma = np.array([0.0, 0.5, 0.5, 0.9, 0.99, 0.2])
    lam = np.array([0.9, 0.9, 0.9, 0.0, 1.0, 1.0])
    alpha = rng.uniform(0.02, 0.15, size=gamma.size)
    alpha[2] = alpha[1]
    rows = np.stack([np.sort(rng.choice(nf, size=k, replace=False)) for _ in range(T)])
    C = rng.normal(size=(T, gamma.size))
    h = Horde(nf, gamma, lam, alpha, trace=trace, form=form)
    ref = PlainHorde(nf, gamma, lam, alpha, trace=trace, form=form)
    expect = np.empty((T, gamma.size))
    expect[0] = ref.predict(rows[0])
    for t in range(1, T):
        ref.update(rows[t - 1], rows[t], C[t])
        expect[t] = ref.predict(rows[t])
    cuts = [0, 1, 700, 701, 1500, T]
    got = [h.learn_stream(rows[a:b], C[a:b], prev=None if a == 0 else rows[a - 1]) for a, b in zip(cuts, cuts[1:])]
    np.testing.assert_allclose(np.concatenate(got), expect, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(h.weights, ref.weights, rtol=1e-9, atol=1e-10)
    assert h.t == T - 1
    np.testing.assert_allclose(h.predict_rows(rows[-50:]), np.stack([ref.predict(r) for r in rows[-50:]]),
                               rtol=1e-9, atol=1e-10)


def test_learn_stream_float32_and_divergence_as_the_loop():
    rng = np.random.default_rng(3)
    rows = np.stack([rng.choice(30, size=4, replace=False) for _ in range(400)])
    C = rng.normal(size=(400, 2))
    a, b = (Horde(30, np.array([0.5, 0.9]), 0.8, 0.1, dtype=np.float32) for _ in range(2))
    Y = a.learn_stream(rows, C)
    loop = np.stack([b.predict(rows[0])] + [(b.update(rows[t - 1], rows[t], C[t]), b.predict(rows[t]))[1]
                                             for t in range(1, 400)])
    np.testing.assert_allclose(Y, loop, rtol=1e-5, atol=1e-6)
    h = Horde(3, np.array([0.5, 0.9]), lam=0.9, alpha=50.0, names=["calm", "wild"])
    act = np.array([[0, 1], [1, 2]] * 5000)
    with pytest.raises(DivergenceError, match=r"GVF '(calm|wild)' diverged at step \d+"):
        h.learn_stream(act, np.tile([1e30, 1e300], (len(act), 1)))
    with pytest.raises(ValueError, match=r"rows\[1\] repeats active feature index 2"):
        Horde(5, np.array([0.5])).learn_stream(np.array([[0, 1], [2, 2]]), np.zeros((2, 1)))
    with pytest.raises(IndexError, match=r"outside \[0, 5\)"):
        Horde(5, np.array([0.5])).learn_stream(np.array([[0, 5]]), np.zeros((1, 1)))
