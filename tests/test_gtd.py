"""GTDHorde (off-policy GTD(lambda) with importance sampling) against references written differently: the Horde's
TD(lambda) (rho = 1, w = 0), a plain dense per-GVF loop of the equations, the TDC equations of Sutton et al. (2009),
and the solutions of small MDPs computed from their matrices (an off-policy counterexample on which TD diverges, and
a tabular chain with known v_pi)."""
import copy

import numpy as np
import pytest

from gvf.learners import DivergenceError, GTDHorde, Horde, load_learner, make_learner
from gvf.learners.reference import PlainGTDHorde

FORMS = ["cumulative", "instantaneous"]


def _stream(rng, n_features, T, n_active=(2, 8)):
    return [rng.choice(n_features, size=rng.integers(*n_active), replace=False) for _ in range(T + 1)]


# ----------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("form", FORMS)
def test_rho_one_and_beta_zero_is_the_horde(form):
    """rho = 1 with w held at 0 (beta = 0): Eqs. (2)-(3) are the Horde's accumulating TD(lambda), with the step size
    inside the trace, so they agree even though ||phi_t||_0 varies (2..8 active features)."""
    rng = np.random.default_rng(FORMS.index(form))
    nf, T = 40, 2500
    # rho = 0 groups (gamma 0; lambda 0), a shared trace, one gamma*lambda = 0.4 reached two ways, long memory
    gamma = np.array([0.0, 0.5, 0.5, 0.5, 0.9, 0.99, 0.8, 0.8, 0.5])
    lam = np.array([0.9, 0.9, 0.9, 0.9, 0.0, 1.0, 0.95, 0.5, 0.8])
    alpha = rng.uniform(0.02, 0.15, size=gamma.size)
    g = GTDHorde(nf, gamma, lam, alpha, beta=0.0, form=form)
    h = Horde(nf, gamma, lam, alpha, trace="accumulating", form=form)
    phis = _stream(rng, nf, T)
    scale = 1.0
    for t in range(T):
        c = rng.normal(size=gamma.size)
        rho = (None, 1.0, np.ones(gamma.size))[t % 3]  # None = on-policy; a scalar 1; one 1 per GVF
        dh = h.update(phis[t], phis[t + 1], c)
        scale = max(scale, np.abs(h.predict(phis[t + 1])).max())
        # |delta| is a difference of predictions of size `scale`: both learners reorder the same sums
        np.testing.assert_allclose(g.update(phis[t], phis[t + 1], c, rho), dh, rtol=1e-10, atol=1e-10 * scale)
    np.testing.assert_allclose(g.weights, h.weights, rtol=1e-10, atol=1e-10 * scale)
    np.testing.assert_allclose(g.predict(phis[-1]), h.predict(phis[-1]), rtol=1e-10, atol=1e-10 * scale)
    assert np.all(g.secondary_weights == 0.0)


def _rho_stream(rng, T, burst_at):
    """Two target policies' ratios per step: p is 0 (a reset) 20% of the time and often above 1; q is never 0.
    From ``burst_at`` p is 2.5 for 15 steps: the trace grows by 2.5 gamma lambda > 1 per step, which forces an epoch
    upwards.  E[rho^2] (gamma lambda)^2 < 1 for every GVF below, so the traces have finite variance."""
    p = rng.choice([0.0, 0.5, 1.0, 1.5, 2.0], size=T, p=[0.2, 0.2, 0.3, 0.2, 0.1])
    q = rng.choice([0.8, 1.25], size=T)
    p[burst_at:burst_at + 15] = 2.5
    return p, q


def _epochs_forced(rho, gl, limit=1e4):
    """(upwards, downwards): how often, independently of the learner, the running product of rho_k gamma lambda
    since the last rho = 0 spans more than ``limit`` (its max / min, 1 included).  Each time, the learner's scaled
    trace (S = that product since the epoch began) must have started a new epoch."""
    up = down = 0
    hi = lo = S = 1.0
    for r in rho:
        if r == 0.0:
            hi = lo = S = 1.0
            continue
        S *= r * gl
        if max(hi, S) > limit * min(lo, S):
            up, down = up + (S > hi), down + (S < lo)
            S = r * gl
            hi, lo = max(1.0, S), min(1.0, S)
        else:
            hi, lo = max(hi, S), min(lo, S)
    return up, down


@pytest.mark.parametrize("form", FORMS)
def test_equals_plain_dense_loop_with_random_rho(form):
    rng = np.random.default_rng(10 + FORMS.index(form))
    nf, T = 30, 4000
    # trace groups (gamma*lambda, policy): direct ones (gamma 0; lambda 0: TDC), a shared trace (GVFs 2, 3), one
    # gamma*lambda reached two ways (4, 5), long memory on q (6, 7)
    gamma = np.array([0.0, 0.5, 0.9, 0.9, 0.8, 0.9, 0.99, 0.95])
    lam = np.array([0.9, 0.0, 0.9, 0.9, 0.5, 0.4444444444444444, 0.9, 0.95])
    pol = ["p", "p", "p", "p", "q", "q", "q", "q"]
    alpha = rng.uniform(0.01, 0.05, size=gamma.size)
    beta = rng.uniform(0.0, 0.05, size=gamma.size)
    h = GTDHorde(nf, gamma, lam, alpha, beta, form=form, policies=pol)
    ref = PlainGTDHorde(nf, gamma, lam, alpha, beta, form=form)
    phis = _stream(rng, nf, T, n_active=(1, 7))
    rp, rq = _rho_stream(rng, T, burst_at=T // 2)
    isp = np.array([x == "p" for x in pol])
    for t in range(T):
        if t == 1500:  # an unrelated transition in the middle
            phis[t] = rng.choice(nf, size=4, replace=False)
        rho = np.where(isp, rp[t], rq[t])
        c = rng.normal(size=gamma.size)
        np.testing.assert_allclose(h.update(phis[t], phis[t + 1], c, rho), ref.update(phis[t], phis[t + 1], c, rho),
                                   rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(h.weights, ref.weights, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(h.secondary_weights, ref.secondary_weights, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(h.predict(phis[-1]), ref.predict(phis[-1]), rtol=1e-9, atol=1e-9)
    # the stream exercised what it is meant to: w learned, rho = 0 resets, epochs forced both ways
    assert np.abs(ref.secondary_weights).max() > 1e-2
    assert np.sum(rp == 0.0) > 500
    assert _epochs_forced(rp, 0.81)[0] >= 1  # the burst: 2.5 * 0.81 > 1 for 15 steps
    assert _epochs_forced(rq, 0.99 * 0.9)[1] >= 2  # q never resets: long epochs, downwards


def test_tdc_is_gtd_at_lambda_zero():
    """TDC (Sutton, Maei, Precup, Bhatnagar, Silver, Szepesvari & Wiewiora 2009, with importance sampling; Maei 2011):
        theta += alpha_t rho_t [delta phi - gamma phi' (phi^T w)],   w += beta_t [rho_t delta - phi^T w] phi,
    alpha_t = alpha / ||phi||_0, beta_t = beta / ||phi||_0, written here with dense vectors."""
    rng = np.random.default_rng(3)
    nf, T = 12, 3000
    gamma, alpha, beta = np.array([0.9, 0.6, 0.95]), np.array([0.1, 0.05, 0.08]), np.array([0.05, 0.2, 0.01])
    h = GTDHorde(nf, gamma, 0.0, alpha, beta, policies=["a", "b", "c"])
    theta, w = np.zeros((3, nf)), np.zeros((3, nf))
    phis = _stream(rng, nf, T, n_active=(1, 5))
    for t in range(T):
        phi, phi2 = np.zeros(nf), np.zeros(nf)
        phi[phis[t]], phi2[phis[t + 1]] = 1.0, 1.0
        rho = rng.choice([0.0, 0.5, 1.0, 2.0], size=3)
        c = rng.normal(size=3)
        for i in range(3):
            a_t, b_t = alpha[i] / phi.sum(), beta[i] / phi.sum()
            delta = c[i] + gamma[i] * theta[i] @ phi2 - theta[i] @ phi
            theta_new = theta[i] + a_t * rho[i] * (delta * phi - gamma[i] * phi2 * (phi @ w[i]))
            w[i] = w[i] + b_t * (rho[i] * delta - phi @ w[i]) * phi
            theta[i] = theta_new
        h.update(phis[t], phis[t + 1], c, rho)
    np.testing.assert_allclose(h.weights, theta, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(h.secondary_weights, w, rtol=1e-10, atol=1e-12)
    assert np.abs(w).max() > 1e-2


# ----------------------------------------------------------------------------------------------------------------
def _mdp(feats, nxt, mu0, n_features):
    """Two actions; action a in state s goes to nxt[s, a]; the target policy always takes action 0, the behaviour
    takes it with probability mu0[s].  Returns Phi, P_pi, P_mu and d_mu (the stationary distribution of P_mu)."""
    n = len(feats)
    Phi = np.zeros((n, n_features))
    P_pi, P_mu = np.zeros((n, n)), np.zeros((n, n))
    for s in range(n):
        Phi[s, feats[s]] = 1.0
        P_pi[s, nxt[s][0]] = 1.0
        P_mu[s, nxt[s][0]] += mu0[s]
        P_mu[s, nxt[s][1]] += 1.0 - mu0[s]
    w, v = np.linalg.eig(P_mu.T)
    d = np.real(v[:, np.argmin(np.abs(w - 1.0))])
    return Phi, P_pi, P_mu, d / d.sum()


def _behaviour_stream(nxt, mu0, T, seed):
    """States S_0..S_T and rho_0..rho_{T-1} = pi(A_t|S_t) / mu(A_t|S_t) from the behaviour policy."""
    rng = np.random.default_rng(seed)
    u = rng.random(T)
    S, rho = np.zeros(T + 1, dtype=int), np.zeros(T)
    for t in range(T):
        a = 0 if u[t] < mu0[S[t]] else 1
        rho[t] = 1.0 / mu0[S[t]] if a == 0 else 0.0
        S[t + 1] = nxt[S[t]][a]
    return S, rho


# A binary off-policy counterexample, found for this test by a small hill-climbing search over MDPs with 2-7 states,
# 2-6 binary features, two actions and behaviour probabilities in {1/4, 1/2, 3/4}.  With the same number of active
# features in every state, the instances where TD diverged were ill-conditioned for GTD (the smallest eigenvalue of
# A^T C^-1 A was at most 0.0025; on one of them GTD was still 5-40% off after 60,000 steps), so this one lets
# ||phi(s)||_0 vary (the smallest eigenvalue is 0.024 here).
# Three states, two binary features, the feature 0 shared by B and X and the feature 1 by B and Y:
#     B = {0, 1},  X = {0},  Y = {1}
# Action "go" (the target policy always takes it): B -> B, X -> Y, Y -> B.  Action "reset": every state -> X.
# The behaviour tosses a fair coin in every state, so rho_t = 2 for "go" and 0 for "reset".  Cumulant: 1 on
# entering Y.  gamma = 0.9.  As in the "w -> 2w" example (Sutton & Barto 2018, Sec. 11.2), B's value is the sum of
# the weights that X and Y also use; under pi the process stays in B, while the behaviour spends half its time in X.
CX_FEATS = [[0, 1], [0], [1]]
CX_NEXT = [[0, 1], [2, 1], [0, 1]]  # [go, reset]
CX_MU0 = [0.5, 0.5, 0.5]  # mu(go | s)
CX_R = np.array([0.0, 0.0, 1.0])  # cumulant on entering s'
CX_GAMMA = 0.9


def _cx_matrices(lam):
    """The expected update of off-policy TD(lambda) with this module's step sizes, theta += alpha (A theta + b):
    A = Phi^T D_mu N^-1 (I - gamma lambda P_pi)^-1 (gamma P_pi - I) Phi,  b = Phi^T D_mu N^-1 (I - gamma lambda
    P_pi)^-1 r_pi, with N = diag(||phi(s)||_0) (the 1/n_t of Eqs. 2 and 4: an interest 1/||phi(s)||_0 per state,
    see gtd.py; without it, Phi^T D_mu (gamma P_pi - I) Phi is unstable too), r_pi = P_pi r, and
    C = Phi^T D_mu N^-1 Phi.  The minimum-MSPBE solution (the TD fixed point) is theta* = -A^-1 b."""
    Phi, P_pi, _, d = _mdp(CX_FEATS, CX_NEXT, CX_MU0, 2)
    DN = np.diag(d / Phi.sum(axis=1))
    M = np.linalg.inv(np.eye(3) - CX_GAMMA * lam * P_pi)
    A = Phi.T @ DN @ M @ (CX_GAMMA * P_pi - np.eye(3)) @ Phi
    b = Phi.T @ DN @ M @ P_pi @ CX_R
    return A, b, Phi.T @ DN @ Phi, Phi, P_pi, d


def test_off_policy_td_diverges_and_gtd_converges_on_a_binary_counterexample():
    lams = np.array([0.0, 0.3])
    thetas = []
    for lam in lams:
        A, b = _cx_matrices(lam)[:2]
        # the divergence condition: an eigenvalue of A with positive real part (expected TD diverges for any alpha > 0)
        assert np.linalg.eigvals(A).real.max() > 0.1, np.linalg.eigvals(A)
        thetas.append(-np.linalg.solve(A, b))
    Phi, P_pi, _, d = _mdp(CX_FEATS, CX_NEXT, CX_MU0, 2)
    assert np.linalg.eigvals(Phi.T @ np.diag(d) @ (CX_GAMMA * P_pi - np.eye(3)) @ Phi).real.max() > 0.05  # unnormalised
    theta_star = np.stack(thetas)  # [[-0.254, -1.441], [-0.416, -1.609]]
    T = 20_000
    S, rho = _behaviour_stream(CX_NEXT, CX_MU0, T, seed=0)
    feats = [np.array(f) for f in CX_FEATS]
    # off-policy TD(lambda) (beta = 0: w stays 0) leaves every bound; beta = 0.01 (beta / alpha = 0.1) too
    for beta, within in ((0.0, 3000), (0.01, 10_000)):
        td = GTDHorde(2, np.full(2, CX_GAMMA), lams, alpha=0.1, beta=beta)
        with pytest.raises((AssertionError, DivergenceError)):
            for t in range(within):
                td.update(feats[S[t]], feats[S[t + 1]], np.full(2, CX_R[S[t + 1]]), rho[t])
                assert t % 50 or np.abs(td.weights).max() < 1e6
    # GTD(lambda) with the default beta / alpha = 1/2 converges to theta*: the mean of theta over the second half
    # within 5% of max |theta*| (measured over seeds 0-2: 0.1% to 1.6%), the last theta within 15% (1.8% to 9.9%)
    h = GTDHorde(2, np.full(2, CX_GAMMA), lams, alpha=0.1, beta=0.05)
    total, count = np.zeros((2, 2)), 0
    for t in range(T):
        h.update(feats[S[t]], feats[S[t + 1]], np.full(2, CX_R[S[t + 1]]), rho[t])
        if t >= T // 2 and t % 5 == 0:
            total += h.weights
            count += 1
    scale = np.abs(theta_star).max(axis=1)
    err_mean = np.abs(total / count - theta_star).max(axis=1) / scale
    err_last = np.abs(h.weights - theta_star).max(axis=1) / scale
    assert np.all(err_mean < 0.05), (err_mean, total / count, theta_star)
    assert np.all(err_last < 0.15), (err_last, h.weights, theta_star)


def test_expected_gtd_update_is_stable_for_the_default_beta():
    """The expected TDC update of (theta, w) on the counterexample, d/dt (theta, w) = alpha [[A, -B], [eta A, -eta C]]
    (theta, w) + const with B = gamma Phi^T P_pi^T D_mu N^-1 Phi and eta = beta / alpha (Sutton et al. 2009; Maei
    2011): unstable for eta = 0.1 (beta = 0.01 at alpha = 0.1), stable from eta = 1/4, fastest near eta = 1/2: the
    reason for DEFAULT_BETA = 0.05 (at the default alpha 0.1)."""
    from gvf.learners.gtd import DEFAULT_BETA

    A, _, C, Phi, P_pi, d = _cx_matrices(0.0)
    B = CX_GAMMA * Phi.T @ P_pi.T @ np.diag(d / Phi.sum(axis=1)) @ Phi
    rate = {eta: np.linalg.eigvals(np.block([[A, -B], [eta * A, -eta * C]])).real.max()
            for eta in (0.1, 0.25, 0.5, 1.0, 2.0)}
    assert rate[0.1] > 0 and all(rate[e] < 0 for e in (0.25, 0.5, 1.0, 2.0)), rate
    assert rate[0.5] == min(rate.values()), rate
    assert DEFAULT_BETA == 0.05


TABULAR_NEXT = [[1, 4], [2, 4], [3, 3], [4, 1], [5, 0], [0, 2]]  # action 0: around the ring; action 1: elsewhere
TABULAR_PI0 = np.array([1.0, 0.9, 0.2, 1.0, 0.5, 0.0])  # pi(action 0 | s): deterministic in states 0, 3 and 5
TABULAR_R = np.array([-0.55, -0.78, 0.75, 1.63, 0.27, -1.23])  # cumulant on entering s'


@pytest.mark.parametrize("form", FORMS)
def test_tabular_off_policy_values_converge_to_v_pi(form):
    """A 6-state ring MDP, one-hot features, behaviour uniform over two actions, a target policy that differs from it
    (and takes the behaviour's action with probability 0 in three states, so rho_t = 0 happens): GTD(lambda)
    converges to v_pi = (I - gamma P_pi)^-1 P_pi r (times 1 - gamma in the instantaneous form), for lambda = 0 and
    0.5.  Tolerance: the mean of theta over the second half of 40,000 steps within 5% of max |v_pi| (measured: 0.5%
    to 1.7%); the last theta within 10% (measured: 2.0% to 2.2%)."""
    n, gamma = 6, 0.9
    P_pi = np.zeros((n, n))
    for s in range(n):
        P_pi[s, TABULAR_NEXT[s][0]] += TABULAR_PI0[s]
        P_pi[s, TABULAR_NEXT[s][1]] += 1.0 - TABULAR_PI0[s]
    v_pi = np.linalg.solve(np.eye(n) - gamma * P_pi, P_pi @ TABULAR_R)
    if form == "instantaneous":
        v_pi = (1.0 - gamma) * v_pi
    assert np.abs(v_pi - (1 - gamma if form == "instantaneous" else 1) * TABULAR_R.mean() / (1 - gamma)).max() > 0.1
    T = 40_000
    rng = np.random.default_rng(5)
    u = rng.random(T)
    lam = np.array([0.0, 0.5])
    h = GTDHorde(n, np.full(2, gamma), lam, alpha=0.1, beta=0.05, form=form)
    s, total, count = 0, np.zeros((2, n)), 0
    for t in range(T):
        a = 0 if u[t] < 0.5 else 1  # mu(a|s) = 1/2
        rho = (TABULAR_PI0[s] if a == 0 else 1.0 - TABULAR_PI0[s]) / 0.5
        s2 = TABULAR_NEXT[s][a]
        h.update(np.array([s]), np.array([s2]), np.full(2, TABULAR_R[s2]), rho)
        s = s2
        if t >= T // 2 and t % 10 == 0:
            total += h.weights
            count += 1
    scale = np.abs(v_pi).max()
    err_mean = np.abs(total / count - v_pi).max(axis=1) / scale
    err_last = np.abs(h.weights - v_pi).max(axis=1) / scale
    assert np.all(err_mean < 0.05), err_mean
    assert np.all(err_last < 0.10), err_last


# ----------------------------------------------------------------------------------------------------------------
def test_save_load_roundtrip_and_no_pickle(tmp_path):
    rng = np.random.default_rng(2)
    h = GTDHorde(20, np.array([0.75, 0.875, 0.5]), lam=np.array([0.9, 0.5, 0.0]), alpha=0.2, beta=[0.05, 0.1, 0.0],
                 form="instantaneous", names=["a_4", "a_8", "b_2"], policies=["fwd", "fwd", "turn"])
    act = _stream(rng, 20, 300)
    cs, rho = rng.normal(size=(300, 3)), rng.choice([0.0, 0.5, 2.0], size=(300, 2))
    for t in range(150):
        h.update(act[t], act[t + 1], cs[t], rho[t][[0, 0, 1]])
    h.save(tmp_path / "gtd")
    for b in (GTDHorde.load(tmp_path / "gtd"), load_learner(tmp_path / "gtd.json")):
        assert type(b) is GTDHorde
        np.testing.assert_array_equal(b.weights, h.weights)
        np.testing.assert_array_equal(b.secondary_weights, h.secondary_weights)
        assert (b.form, b.names, b.policies, b.t) == ("instantaneous", h.names, ["fwd", "fwd", "turn"], 150)
        np.testing.assert_array_equal(b.beta, h.beta)
    h.reset_traces()  # a loaded learner starts a new stream: so must the original, to continue identically
    for t in range(150, 300):
        r = rho[t][[0, 0, 1]]
        np.testing.assert_array_equal(h.update(act[t], act[t + 1], cs[t], r), b.update(act[t], act[t + 1], cs[t], r))
    np.savez(tmp_path / "evil.npz", weights=np.array([object()], dtype=object), secondary_weights=np.zeros((3, 20)))
    (tmp_path / "evil.json").write_text((tmp_path / "gtd.json").read_text())
    with pytest.raises(ValueError, match="cannot read weights"):
        GTDHorde.load(tmp_path / "evil")
    np.savez(tmp_path / "short.npz", weights=np.zeros((3, 20)))
    (tmp_path / "short.json").write_text((tmp_path / "gtd.json").read_text())
    with pytest.raises(ValueError, match="holds no 'secondary_weights'"):
        GTDHorde.load(tmp_path / "short")
    np.savez(tmp_path / "bad.npz", weights=np.zeros((3, 5)), secondary_weights=np.zeros((3, 5)))
    (tmp_path / "bad.json").write_text((tmp_path / "gtd.json").read_text())
    with pytest.raises(ValueError, match=r"weights of shape \(3, 5\), expected \(3, 20\)"):
        GTDHorde.load(tmp_path / "bad")


def test_reset_traces_starts_a_new_stream():
    """After ``reset_traces`` the learner continues exactly as a fresh one given the same theta and w (zero traces),
    and not as it would without the reset."""
    rng = np.random.default_rng(40)
    nf, T1, T2 = 25, 400, 150
    gamma, lam = np.array([0.0, 0.8, 0.8, 0.95]), np.array([0.9, 0.9, 0.9, 0.95])
    h = GTDHorde(nf, gamma, lam, alpha=[0.1, 0.05, 0.08, 0.03], beta=0.05)
    first, second = _stream(rng, nf, T1), _stream(rng, nf, T2)
    for t in range(T1):
        h.update(first[t], first[t + 1], rng.normal(1.0, 1.0, 4), rng.choice([0.5, 1.0, 1.5]))
    no_reset = copy.deepcopy(h)
    h.reset_traces()
    np.testing.assert_array_equal(h.weights, no_reset.weights)  # the reset keeps theta and w
    np.testing.assert_array_equal(h.secondary_weights, no_reset.secondary_weights)
    fresh = GTDHorde(nf, gamma, lam, alpha=[0.1, 0.05, 0.08, 0.03], beta=0.05)
    fresh.weights, fresh.secondary_weights = h.weights, h.secondary_weights
    gap = 0.0
    for t in range(T2):
        c, r = rng.normal(-1.0, 1.0, 4), rng.choice([0.5, 1.0, 1.5])
        d = h.update(second[t], second[t + 1], c, r)
        np.testing.assert_allclose(d, fresh.update(second[t], second[t + 1], c, r), rtol=1e-9, atol=1e-12)
        gap = max(gap, np.abs(d - no_reset.update(second[t], second[t + 1], c, r))[1:].max())
    np.testing.assert_allclose(h.weights, fresh.weights, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(h.secondary_weights, fresh.secondary_weights, rtol=1e-9, atol=1e-12)
    assert gap > 1e-3  # without the reset the old traces carry over


def test_float32_tracks_float64():
    rng = np.random.default_rng(11)
    nf, T = 30, 2000
    act = _stream(rng, nf, T)
    g = np.array([0.0, 0.75, 0.97])
    h64, h32 = (GTDHorde(nf, g, 0.9, 0.1, 0.05, dtype=d) for d in (np.float64, np.float32))
    for t in range(T):
        c, r = rng.uniform(0, 1, 3), rng.choice([0.0, 0.5, 1.0, 1.5])
        h64.update(act[t], act[t + 1], c, r)
        h32.update(act[t].astype(np.int32), act[t + 1].astype(np.int32), c, r)
    assert h32.weights.dtype == np.float32
    np.testing.assert_allclose(h32.weights, h64.weights, atol=2e-4 * np.abs(h64.weights).max())
    np.testing.assert_allclose(h32.secondary_weights, h64.secondary_weights,
                               atol=2e-4 * np.abs(h64.secondary_weights).max())


def test_bad_inputs_are_refused_with_clear_errors():
    h = GTDHorde(5, np.array([0.5, 0.9, 0.9]), names=["a", "b", "c"])
    A, B, c = np.array([0, 1]), np.array([1, 2]), np.zeros(3)
    with pytest.raises(ValueError, match=r"rho_t must be None, a scalar or have shape \(3,\), got shape \(2,\)"):
        h.update(A, B, c, [1.0, 1.0])
    with pytest.raises(ValueError, match="GVF 'b' got -0.5"):
        h.update(A, B, c, [1.0, -0.5, 1.0])
    with pytest.raises(ValueError, match="finite and >= 0"):
        h.update(A, B, c, np.nan)
    with pytest.raises(ValueError, match="finite and >= 0"):
        h.update(A, B, c, -1.0)
    # 'b' and 'c' share gamma * lambda and (by default) their target policy, hence one trace: their rho must agree
    with pytest.raises(ValueError, match=r"rho_t differs within a trace group .*GVF 'b' has 1.0, GVF 'c' has 2.0"):
        h.update(A, B, c, [0.0, 1.0, 2.0])
    with pytest.raises(IndexError, match="active_tp1 has an index outside"):
        h.update(A, np.array([4, 5]), c)
    with pytest.raises(ValueError, match="active_t repeats active feature index 1"):
        h.update(np.array([1, 0, 1]), B, c)
    with pytest.raises(ValueError, match="active_tp1 repeats active feature index 2"):
        h.update(A, np.array([2, 2]), c)
    with pytest.raises(ValueError, match="active repeats active feature index 3"):
        h.predict(np.array([3, 3]))
    with pytest.raises(ValueError, match=r"cumulant_tp1 must have shape \(3,\)"):
        h.update(A, B, np.zeros(2))
    assert h.t == 0 and np.all(h.weights == 0) and np.all(h.secondary_weights == 0)  # nothing changed
    # with policies naming them apart, the same rho is fine
    h2 = GTDHorde(5, np.array([0.5, 0.9, 0.9]), policies=["x", "y", "z"])
    h2.update(A, B, c, [0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="beta must be >= 0"):
        GTDHorde(5, [0.5], beta=-0.1)
    with pytest.raises(ValueError, match="trace must be 'accumulating'"):
        GTDHorde(5, [0.5], trace="true_online")
    with pytest.raises(ValueError, match="2 policies for 1 GVFs"):
        GTDHorde(5, [0.5], policies=["a", "b"])
    with pytest.raises(ValueError, match="got the string"):
        GTDHorde(5, [0.5], policies="a")
    with pytest.raises(DivergenceError, match=r"GVF 'c' diverged at step 0"):
        h.update(A, B, [0.0, 0.0, np.inf])


def test_make_learner_and_topology_select_gtd():
    from gvf.topology import FeaturesDef, FeatureSignal, GroupDef, LayerDef, LearnerDef, Topology

    kw = dict(lam=0.9, alpha=0.1, trace="accumulating", form="cumulative")
    g = make_learner(10, np.array([0.5, 0.8]), algorithm="gtd", beta=0.02, policies=["p", "q"], **kw)
    assert type(g) is GTDHorde and np.all(g.beta == 0.02) and g.policies == ["p", "q"]
    assert type(make_learner(10, np.array([0.5]), **kw)) is Horde  # algorithm="td" is the default
    with pytest.raises(ValueError, match="learner.algorithm must be one of"):
        make_learner(10, np.array([0.5]), algorithm="gq", **kw)
    with pytest.raises(ValueError, match="learner.algorithm=gtd needs learner.trace=accumulating"):
        make_learner(10, np.array([0.5]), algorithm="gtd", **{**kw, "trace": "replacing"})
    with pytest.raises(ValueError, match="learner.algorithm=gtd needs learner.step_size=fixed"):
        make_learner(10, np.array([0.5]), algorithm="gtd", step_size="autostep", **kw)
    # through a topology (on-policy: the topology passes no rho): with beta = 0 the same predictions as the Horde's
    t = np.arange(600)
    table = {"s1": np.sin(t / 10.0) ** 2, "s2": (t % 20 < 6).astype(float)}
    layers = [LayerDef("L", FeaturesDef([FeatureSignal("s1"), FeatureSignal("s2", tiles=2)], tilings=4),
                       [GroupDef("p", "s2", [2, 8]), GroupDef("q", "s1", [4])])]
    runs = {}
    for algorithm, beta in (("td", 0.0), ("gtd", 0.0), ("gtd", 0.03)):
        topo = Topology(layers, recorded=list(table), signal_ranges={"s1": (0, 1), "s2": (0, 1)},
                        learner=LearnerDef(lam=0.8, alpha=0.2, algorithm=algorithm, beta=beta))
        (h,) = topo.build_hordes()
        assert type(h) is (Horde if algorithm == "td" else GTDHorde)
        runs[algorithm, beta] = topo.run(table).predictions
    scale = np.abs(runs["td", 0.0]).max()
    np.testing.assert_allclose(runs["gtd", 0.0], runs["td", 0.0], rtol=1e-10, atol=1e-10 * scale)
    assert np.abs(runs["gtd", 0.03] - runs["td", 0.0]).max() > 1e-6  # beta > 0: the correction acts


def test_conf_learner_gtd_composes(compose):
    from omegaconf import OmegaConf

    cfg = compose("learner=gtd", "learner.beta=0.02")
    lr = OmegaConf.to_object(cfg.learner)
    assert (lr.algorithm, lr.beta, lr.trace, lr.step_size) == ("gtd", 0.02, "accumulating", "fixed")
