"""The online combination (gvf.mixture.Hedge) against a plain loop written from its equations, and against the
exp-concave regret bound of the exponentially weighted average forecaster (a theorem, not the code's output)."""
import numpy as np
import pytest

from gvf.mixture import Hedge


def plain_weights(L, prior, eta):
    """(N, P) Hedge's weights from the cumulative losses L (N, P): w_ip = pi_i exp(-eta L_ip) / sum_k (...), one
    member and pool at a time."""
    N, P = L.shape
    w = np.zeros((N, P))
    for p in range(P):
        z = [np.log(prior[i]) - eta * (L[i, p] - min(L[:, p])) for i in range(N)]
        m = max(z)
        e = [np.exp(zi - m) for zi in z]
        for i in range(N):
            w[i, p] = e[i] / sum(e)
    return w


def plain_hedge(Y, C, gamma, form, pools, eta, prior, horizon, half_life, scale, R=None):
    """Y (T, N, n) members' predictions, C (T, n) cumulants (row t: the transition t-1 -> t).  Per step: the weights
    from the losses of the targets completed so far; yhat; then the targets of steps s = t - h_j, with
    G_s = sum_{k<h} gamma^k b c_{s+k+1} + gamma^h yhat_{s+h}, each member's loss (y_s - G_s)^2 / v, summed per pool,
    old losses discounted by 2^(-1/half_life) per step.  R (T, n): off-policy ratios rho_t of the transition t-1 -> t;
    the target is then per-decision importance sampled: c_{s+k+1} weighted by rho_{s+1} ... rho_{s+k+1}, the
    bootstrap by rho_{s+1} ... rho_{s+h}."""
    T, N, n = Y.shape
    b = np.ones(n) if form == "cumulative" else 1 - gamma
    h = np.rint(1 / (1 - gamma)).astype(int) if horizon == "timescale" else np.full(n, horizon)
    decay = 1.0 if half_life is None else 0.5 ** (1 / half_life)
    P = max(pools) + 1
    L = np.zeros((N, P))
    out = np.zeros((T, n))
    for t in range(T):
        w = plain_weights(L, prior, eta)
        for j in range(n):
            out[t, j] = sum(w[i, pools[j]] * Y[t, i, j] for i in range(N))
        if t == 0:
            continue
        inc = np.zeros((N, P))
        for j in range(n):
            s = t - h[j]
            if s < 0:
                continue
            G, W = 0.0, 1.0
            for k in range(h[j]):
                W *= 1.0 if R is None else R[s + k + 1, j]
                G += gamma[j] ** k * W * b[j] * C[s + k + 1, j]
            G += gamma[j] ** h[j] * W * out[t, j]
            for i in range(N):
                inc[i, pools[j]] += (Y[s, i, j] - G) ** 2 / scale[j]
        L = decay * L + inc
    return out


@pytest.mark.parametrize("pool_kind,horizon,half_life,form", [
    ("gvf", "timescale", None, "instantaneous"), ("all", "timescale", 50.0, "cumulative"),
    ("group", 3, None, "cumulative"), ("all", 1, 20.0, "instantaneous")])
def test_equals_the_plain_loop(pool_kind, horizon, half_life, form):
    rng = np.random.default_rng(7)
    T, N = 300, 3
    gamma = np.array([0.5, 0.875, 0.75, 0.9])
    n = gamma.size
    pools = {"gvf": [0, 1, 2, 3], "all": [0, 0, 0, 0], "group": [0, 0, 1, 1]}[pool_kind]
    Y = rng.uniform(0, 1, (T, N, n))
    C = rng.uniform(0, 1, (T, n))
    prior = np.array([0.7, 0.2, 0.1])
    scale = np.array([1.0, 4.0, 0.5, 2.0])
    hd = Hedge(N, gamma, form=form, pools=pools, eta=3.0, prior=prior, horizon=horizon, half_life=half_life,
               scale=scale)
    got = np.array([hd.step(Y[t], C[t] if t else None) for t in range(T)])
    ref = plain_hedge(Y, C, gamma, form, pools, 3.0, prior, horizon, half_life, scale)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    assert hd.weights.shape == (N, max(pools) + 1)


@pytest.mark.parametrize("pool_kind,horizon", [("all", "timescale"), ("gvf", 3)])
def test_off_policy_equals_the_plain_loop(pool_kind, horizon):
    """Off-policy: each target per-decision importance sampled (a ratio 0 where the behaviour took an action the
    target policy never takes, 1/mu where it took the target's)."""
    rng = np.random.default_rng(11)
    T, N = 300, 3
    gamma = np.array([0.5, 0.875, 0.75, 0.9])
    n = gamma.size
    pools = {"gvf": [0, 1, 2, 3], "all": [0, 0, 0, 0]}[pool_kind]
    Y = rng.uniform(0, 1, (T, N, n))
    C = rng.uniform(0, 1, (T, n))
    R = np.where(rng.uniform(size=(T, n)) < 0.8, 1.0 / 0.8, 0.0)
    R[:, 3] = 1.0  # an on-policy GVF beside the off-policy ones
    prior = np.array([0.7, 0.2, 0.1])
    scale = np.array([1.0, 4.0, 0.5, 2.0])
    hd = Hedge(N, gamma, pools=pools, eta=3.0, prior=prior, horizon=horizon, scale=scale)
    got = np.array([hd.step(Y[t], C[t] if t else None, R[t] if t else None) for t in range(T)])
    ref = plain_hedge(Y, C, gamma, "cumulative", pools, 3.0, prior, horizon, None, scale, R)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    on = Hedge(N, gamma, pools=pools, eta=3.0, prior=prior, horizon=horizon, scale=scale)
    plain = np.array([on.step(Y[t], C[t] if t else None) for t in range(T)])
    assert np.abs(plain - got).max() > 1e-3  # the weighting changes something (the test can fail)


@pytest.mark.parametrize("eta", [1.0, "adaptive"])
def test_off_policy_weights_favour_the_target_policys_value(eta):
    """Two actions; the target policy pi always takes a0 (cumulant 1 every step), the behaviour mu takes it with
    probability 0.9 (cumulant 1 on a0, else 0).  Member A predicts v_pi = 1 / (1 - gamma) = 10, member B predicts
    v_mu = 0.9 / (1 - gamma) = 9.  With h = 10 the shared target is E[G] = sum_{k<10} gamma^k E[c] + gamma^10 yhat:
    under pi 6.51 + 0.349 yhat >= 9.65 for yhat in [9, 10] (nearer A), under mu 5.86 + 0.349 yhat <= 9.35 (nearer B).
    So the importance-weighted combination must come to weigh A, the on-policy one B."""
    rng = np.random.default_rng(3)
    T, gamma = 6000, 0.9
    a0 = rng.uniform(size=T) < 0.9
    C = a0.astype(float)[:, None]
    R = np.where(a0, 1.0 / 0.9, 0.0)[:, None]  # rho_t of the action of transition t-1 -> t
    Y = np.array([[10.0], [9.0]])
    off = Hedge(2, [gamma], eta=eta, scale=[100.0])
    on = Hedge(2, [gamma], eta=eta, scale=[100.0])
    for t in range(T):
        off.step(Y, C[t] if t else None, R[t] if t else None)
        on.step(Y, C[t] if t else None)
    assert off.weights[0, 0] > 0.95, off.weights
    assert on.weights[1, 0] > 0.95, on.weights


@pytest.mark.parametrize("eta", [1.0, "adaptive"])
def test_off_policy_a_bump_before_the_back_off_counts(eta):
    """A robot drives forward 40 steps (rho = 1) into a bump (the cumulant 1 at the onset), then backs off 6 steps
    (rho = 0: pi = forward never backs off), and again.  Member A predicts pi's value, gamma^(d - 1) for a bump d
    steps ahead (0 while backing off: under pi it would not bump again); B predicts 0.  Per-decision, A's targets
    equal its predictions: it must win.  (Had each loss been weighted by its whole window's ratio, every window
    holding the bump would weigh 0, as the back-off follows it.)"""
    gamma, period = 1 - 1 / 33, 46
    T = period * 60
    k = np.arange(T) % period  # 0..39 forward, the onset at the transition into k = 40, back off 40..45
    C = (k == 40).astype(float)[:, None]
    R = np.where((k >= 1) & (k <= 40), 1.0, 0.0)[:, None]  # rho_t: the action at t-1 was forward for k-1 in 0..39
    d = 40 - k  # steps to the onset under forward
    vA = np.where(k < 40, gamma ** (d - 1.0), 0.0)
    hd = Hedge(2, [gamma], eta=eta)
    for t in range(T):
        hd.step(np.array([[vA[t]], [0.0]]), C[t] if t else None, R[t] if t else None)
    assert hd.weights[0, 0] > 0.99, hd.weights


def plain_hedge_cv(Y, C, R, gamma, pools, eta, prior, h, scale, V_kind):
    """The off-policy combination with control variates, written as the backward recursion of Sutton & Barto (2018)
    Eq. 7.13, G_{s:s+h} = rho_{s+1} (c_{s+1} + gamma G_{s+1:s+h}) + (1 - rho_{s+1}) V_s with G_{s+h:s+h} = V_{s+h},
    V the member's own prediction ("member") or the combination's ("combination"); cumulative GVFs, no forgetting."""
    T, N, n = Y.shape
    P = max(pools) + 1
    L = np.zeros((N, P))
    out = np.zeros((T, n))
    for t in range(T):
        w = plain_weights(L, prior, eta)
        for j in range(n):
            out[t, j] = sum(w[i, pools[j]] * Y[t, i, j] for i in range(N))
        for j in range(n):
            s = t - h
            if t == 0 or s < 0:
                continue
            for i in range(N):
                V = (lambda u: Y[u, i, j]) if V_kind == "member" else (lambda u: out[u, j])
                G = V(s + h)
                for u in range(s + h - 1, s - 1, -1):
                    G = R[u + 1, j] * (C[u + 1, j] + gamma[j] * G) + (1 - R[u + 1, j]) * V(u)
                L[i, pools[j]] += (Y[s, i, j] - G) ** 2 / scale[j]
    return out


@pytest.mark.parametrize("V_kind", ["member", "combination"])
def test_control_variates_equal_the_backward_recursion(V_kind):
    rng = np.random.default_rng(5)
    T, N = 250, 3
    gamma = np.array([0.8, 0.9])
    Y = rng.uniform(0, 1, (T, N, 2))
    C = rng.uniform(0, 1, (T, 2))
    R = np.where(rng.uniform(size=(T, 2)) < 0.7, 1.0 / 0.7, 0.0)
    prior = np.array([0.5, 0.3, 0.2])
    scale = np.array([1.0, 3.0])
    hd = Hedge(N, gamma, pools=[0, 1], eta=2.0, prior=prior, horizon=6, scale=scale, control_variate=V_kind)
    got = np.array([hd.step(Y[t], C[t] if t else None, R[t] if t else None) for t in range(T)])
    ref = plain_hedge_cv(Y, C, R, gamma, [0, 1], 2.0, prior, 6, scale, V_kind)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    plain = Hedge(N, gamma, pools=[0, 1], eta=2.0, prior=prior, horizon=6, scale=scale)
    other = np.array([plain.step(Y[t], C[t] if t else None, R[t] if t else None) for t in range(T)])
    assert np.abs(other - got).max() > 1e-3  # the control variates change something (the test can fail)


@pytest.mark.parametrize("eta", [1.0, "adaptive"])
def test_control_variates_do_not_charge_the_bumps_a_reflex_prevented(eta):
    """A robot approaches a wall 40 steps ahead, driving forward with mu = 0.9 per step (else a short turn away, which
    pi = forward never takes: rho = 1/0.9 or 0).  On 9 approaches in 10 a reflex backs it off deterministically 10
    steps before the wall (mu(forward) = 0 there: no coverage); on the 10th it drives on into the bump.  Member A
    predicts pi's value exactly, gamma^(d - 1) for a bump d steps ahead; B predicts 0.  Theorem: a member equal to the
    exact value of pi on a deterministic world has h-step control-variate targets equal to its predictions on every
    trajectory, whatever the ratios (G = rho (c + gamma V') + (1 - rho) V = V where V = c + gamma V'), so A's loss is 0
    and B's is not; without control variates the target after each firing is cut to 0, and B wins."""
    gamma = 1 - 1 / 33
    rng = np.random.default_rng(2)
    steps = []  # per step: (A's prediction, the cumulant and rho of the transition out of it)

    def away(n):  # states away from walls (value 0 under pi), left by backing off or turning (rho = 0)
        steps.extend([(0.0, 0.0, 0.0)] * n)

    for ep in range(400):
        prevented = ep % 10 != 9
        for d in range(40, 0, -1):  # d steps to the onset under forward
            if prevented and d == 10:  # the reflex fires: backs off
                steps.append((gamma ** (d - 1.0), 0.0, 0.0))
                away(8)
                break
            if rng.uniform() < 0.1:  # the behaviour turns away
                steps.append((gamma ** (d - 1.0), 0.0, 0.0))
                away(5)
                break
            steps.append((gamma ** (d - 1.0), 1.0 if d == 1 else 0.0, 1.0 / 0.9))
        else:  # in contact: under forward no new onset (value 0); then it backs off
            away(8)
    vA = np.array([x[0] for x in steps])
    Y = np.stack([vA, np.zeros_like(vA)], axis=1)[:, :, None]
    C = np.array([0.0] + [x[1] for x in steps[:-1]])[:, None]  # row t: the transition t-1 -> t
    R = np.array([1.0] + [x[2] for x in steps[:-1]])[:, None]
    cv = Hedge(2, [gamma], eta=eta, control_variate="member")
    per_decision = Hedge(2, [gamma], eta=eta)
    for t in range(len(Y)):
        cv.step(Y[t], C[t] if t else None, R[t] if t else None)
        per_decision.step(Y[t], C[t] if t else None, R[t] if t else None)
    assert cv.L[0, 0] < 1e-18 and cv.L[1, 0] > 1.0, cv.L
    assert cv.weights[0, 0] > 0.99, cv.weights
    assert per_decision.weights[1, 0] > 0.99, per_decision.weights  # the bias the control variates remove


def test_control_variate_is_checked():
    with pytest.raises(ValueError, match="control_variate"):
        Hedge(2, [0.5], control_variate="own")


def test_off_policy_ratios_are_checked():
    hd = Hedge(2, [0.5])
    hd.step(np.zeros((2, 1)))
    with pytest.raises(ValueError, match="rho must be 1 finite ratios >= 0"):
        hd.step(np.zeros((2, 1)), [0.0], [-1.0])
    with pytest.raises(ValueError, match="rho"):
        hd.step(np.zeros((2, 1)), [0.0], [1.0, 1.0])


def test_one_member_is_passed_through():
    rng = np.random.default_rng(1)
    Y = rng.normal(size=(50, 1, 2))
    hd = Hedge(1, [0.9, 0.5], eta=100.0)
    got = np.array([hd.step(Y[t], np.ones(2) if t else None) for t in range(50)])
    np.testing.assert_array_equal(got, Y[:, 0])


@pytest.mark.parametrize("seed", range(5))
def test_never_worse_than_any_member_by_more_than_the_exp_concave_bound(seed):
    """With targets known one step late (horizon = 1: the usual online protocol), predictions and targets in [0, 1]
    (instantaneous form, cumulants in [0, 1]) and the squared loss over the range's width (B = 1), the loss is
    eta-exp-concave for eta <= 1/2, and for every sequence sum_t loss(yhat_t) <= sum_t loss(y_{i,t}) + ln(1/pi_i) / eta
    for every member i (Cesa-Bianchi & Lugosi 2006, Prop. 3.1).  The members here are adversarial: a good one, a
    sign-of-the-signal-flipped one, a constant, noise; the bound is checked for each, over the realised targets."""
    rng = np.random.default_rng(seed)
    T, n = 2000, 3
    gamma = np.array([0.8, 0.9, 0.95])
    C = (np.sin(np.arange(T) / 25.0)[:, None] * 0.5 + 0.5) * rng.uniform(0.8, 1.0, (T, n))
    truth = np.stack([np.convolve(C[:, j], (1 - g) * g ** np.arange(200))[:T] for j, g in enumerate(gamma)], 1)
    ideal = np.roll(truth, -1, axis=0)
    members = np.stack([np.clip(ideal + rng.normal(0, 0.05, (T, n)), 0, 1), 1 - ideal, np.full((T, n), 0.5),
                        rng.uniform(0, 1, (T, n))], axis=1)
    prior = np.array([0.05, 0.8, 0.1, 0.05])
    eta = 0.5
    hd = Hedge(4, gamma, form="instantaneous", pools=[0, 0, 0], eta=eta, prior=prior, horizon=1)
    yhat = np.array([hd.step(members[t], C[t] if t else None) for t in range(T)])
    # the common targets of steps s = 0 .. T-2: G_s = (1 - gamma) c_{s+1} + gamma yhat_{s+1}
    G = (1 - gamma) * C[1:] + gamma * yhat[1:]
    loss_mix = ((yhat[:-1] - G) ** 2).sum()
    for i in range(4):
        loss_i = ((members[:-1, i] - G) ** 2).sum()
        assert loss_mix <= loss_i + np.log(1 / prior[i]) / eta + 1e-9, (i, loss_mix, loss_i)
    # and it is not trivially so: the members' losses are far apart, and the bound keeps the combination near the best
    losses = np.array([((members[:-1, i] - G) ** 2).sum() for i in range(4)])
    assert losses.max() > 5 * (losses.min() + np.log(1 / prior.min()) / eta)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="at least one member"):
        Hedge(0, [0.5])
    with pytest.raises(ValueError, match="gamma must lie in"):
        Hedge(2, [1.0])
    with pytest.raises(ValueError, match="prior must be 2 positive weights"):
        Hedge(2, [0.5], prior=[1.0, 0.0])
    with pytest.raises(ValueError, match="eta must be > 0"):
        Hedge(2, [0.5], eta=0)
    with pytest.raises(ValueError, match="eta must be a number > 0 or 'adaptive', got 'fast'"):
        Hedge(2, [0.5], eta="fast")
    with pytest.raises(ValueError, match=r"shape \(2, 1\)"):
        Hedge(2, [0.5]).step(np.zeros((3, 1)))
    with pytest.raises(ValueError, match="horizon must be"):
        Hedge(2, [0.5], horizon=0)


# ---------------------------------------------------------------------------------------------------------------------
# eta = "adaptive" (AdaHedge, de Rooij et al. 2014): driven with exact loss vectors.  gamma = 0, instantaneous form and
# horizon 1 make the target of step s the cumulant c_{s+1}; with c = 0 and member i predicting sqrt(l_{s,i}), member
# i's loss at step s is exactly l_{s,i}.

def plain_adahedge(losses, prior):
    """AdaHedge written from the paper (Sec. 2.2), with prior weights: per round, eta = ln K / Delta (follow the leader,
    ties split by the prior, while Delta = 0), w ~ prior exp(-eta L), h = w.l, m = -ln(sum w exp(-eta l)) / eta,
    Delta += h - m.  Returns the weights of every round, the Hedge losses h and Delta after every round."""
    import math
    K = len(prior)
    L, Delta, W, H, D = [0.0] * K, 0.0, [], [], []
    for l in losses:
        eta = math.inf if Delta == 0 else math.log(K) / Delta
        best = min(L)
        if eta == math.inf:
            u = [prior[i] if L[i] == best else 0.0 for i in range(K)]
        else:
            u = [prior[i] * math.exp(-eta * (L[i] - best)) for i in range(K)]
        w = [x / sum(u) for x in u]
        h = sum(w[i] * l[i] for i in range(K))
        if eta == math.inf:
            m = min(l[i] for i in range(K) if w[i] > 0)
        else:
            m = -math.log(sum(w[i] * math.exp(-eta * l[i]) for i in range(K))) / eta
        Delta += h - m
        L = [L[i] + l[i] for i in range(K)]
        W.append(w), H.append(h), D.append(Delta)
    return np.array(W), np.array(H), np.array(D)


def _drive(losses, prior, eta="adaptive"):
    """Run Hedge on the loss vectors (T, K).  Returns W (rounds, K): the weights under which each loss vector arrives
    (computed from the losses before it: the game AdaHedge's analysis is about), U (T, K): the weights each step's
    prediction was made with (one step later than W: step t's target completes at t + 1, after its prediction), the
    predictions, and the Hedge object."""
    T, K = losses.shape
    hd = Hedge(K, [0.0], form="instantaneous", eta=eta, prior=prior, horizon=1)
    U, yhat = [], []
    for t in range(T + 1):  # one step past the stream: it completes the last target
        Y = np.sqrt(losses[min(t, T - 1)])[:, None]
        yhat.append(hd.step(Y, np.zeros(1) if t else None)[0])
        U.append(hd.weights[:, 0].copy())
    U = np.array(U)
    return U[1:], U[:T], np.array(yhat[:T]), hd  # step t scores step t-1's loss under the weights it just computed


def _sequences(T=400):
    rng = np.random.default_rng(3)
    ftl_killer = np.array([[0.5, 0.0]] + [[0.0, 1.0] if t % 2 else [1.0, 0.0] for t in range(1, T)])
    better = np.clip(np.stack([rng.uniform(0.2, 0.6, T), rng.uniform(0.4, 0.8, T)], 1), 0, 1)
    random = rng.uniform(0, 1, (T, 2))
    switching = np.where((np.arange(T) // 50 % 2 == 0)[:, None], [0.1, 0.6], [0.6, 0.1]) + rng.uniform(0, .2, (T, 2))
    return {"ftl_killer": ftl_killer, "one_better": better, "random": random, "switching": np.clip(switching, 0, 1)}


@pytest.mark.parametrize("name", ["ftl_killer", "one_better", "random", "switching"])
def test_adaptive_eta_equals_adahedge_written_from_the_paper(name):
    losses = _sequences()[name]
    prior = np.array([0.99, 0.01])
    W, _, _, hd = _drive(losses, prior)
    W_ref, _, D_ref = plain_adahedge(losses.tolist(), prior.tolist())
    np.testing.assert_allclose(W, W_ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(hd.Delta[0], D_ref[-1], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("name", ["ftl_killer", "one_better", "random", "switching"])
@pytest.mark.parametrize("prior", [(0.5, 0.5), (0.99, 0.01)])
def test_adaptive_eta_regret_bounds(name, prior):
    """For every member i: H - L_i <= (ln(1/pi_i) / ln K) Delta_{T-1} + Delta_T (mix-loss bound with a non-increasing
    rate, H = M + Delta); for the uniform prior, H - L* <= 2 sqrt(L* (T - L*) / T ln K) + 16/3 ln K + 2 (de Rooij et al.
    2014, Thm. 8, losses in [0, 1]); and the combination's squared loss is at most the Hedge loss H (Jensen)."""
    losses = _sequences()[name]
    prior = np.array(prior)
    T, K = losses.shape
    W, U, yhat, hd = _drive(losses, prior)
    H = (W * losses).sum()  # the Hedge loss of the rounds, under the class's own weights
    Li = losses.sum(0)
    D_prev = plain_adahedge(losses[:-1].tolist(), prior.tolist())[2][-1]  # Delta_{T-1}, written differently
    for i in range(K):
        assert H - Li[i] <= np.log(1 / prior[i]) / np.log(K) * D_prev + hd.Delta[0] + 1e-9, (name, i)
    if prior[0] == prior[1]:
        Ls = Li.min()
        assert H - Ls <= 2 * np.sqrt(Ls * (T - Ls) / T * np.log(K)) + 16 / 3 * np.log(K) + 2
    # each prediction's squared loss is at most the loss of the weights it was made with (Jensen)
    assert np.all(yhat ** 2 <= (U * losses).sum(1) + 1e-12)


def _against_the_leader(n, eta):
    """An adaptive adversary: at every step the member the combination weighs more gets loss 1, the other 0 (the
    sequence that defeats follow-the-leader, for whatever delay the forecaster has).  Returns the combination's
    squared loss minus the best member's."""
    hd = Hedge(2, [0.0], form="instantaneous", eta=eta, horizon=1)
    total, L = 0.0, np.zeros(2)
    for t in range(n):
        w = hd._weights()[:, 0]  # the weights step t predicts with (from the losses completed before it)
        l = np.array([1.0, 0.0]) if w[0] >= w[1] else np.array([0.0, 1.0])
        y = hd.step(np.sqrt(l)[:, None], np.zeros(1) if t else None)[0]
        total, L = total + y ** 2, L + l
    return total - L.min()


def test_adaptive_eta_stops_chasing_the_last_leader():
    """Against an adversary that punishes the current leader, a constant large rate (eta = 30) pays about 1/2 per step,
    as follow-the-leader does (1/4 per step here); AdaHedge's regret stays O(sqrt T).  With one member consistently better, AdaHedge
    follows it at once, as a constant large rate does, where the exp-concave rate 1/2 lags."""
    n = 2000
    assert _against_the_leader(n, 30.0) > 0.2 * n
    assert _against_the_leader(n, "adaptive") < 3 * np.sqrt(n)
    b = _sequences(2000)["one_better"]
    W_ada, _, _, _ = _drive(b, [0.01, 0.99])
    W_slow, _, _, _ = _drive(b, [0.01, 0.99], eta=0.5)
    assert W_ada[40:, 0].min() > 0.99 and W_slow[40, 0] < 0.5


# ---------------------------------------------------------------------------------- members that join late
def plain_hedge_specialists(Y, C, gamma, pools, eta, prior, h, scale, A):
    """The specialists' Hedge as a plain loop (Freund, Schapire, Singer & Warmuth 1997): A (T, N) who is awake.
    yhat_t averages the awake members with their weights renormalised over them; on the target of step s a member
    awake at s is charged its loss, one asleep at s the awake members' Hedge loss under the current weights
    renormalised over those awake at s."""
    T, N, n = Y.shape
    P = max(pools) + 1
    L = np.zeros((N, P))
    out = np.zeros((T, n))
    for t in range(T):
        w = plain_weights(L, prior, eta)
        for j in range(n):
            tot = sum(w[i, pools[j]] for i in range(N) if A[t, i])
            out[t, j] = sum(w[i, pools[j]] * Y[t, i, j] for i in range(N) if A[t, i]) / tot
        if t == 0:
            continue
        inc = np.zeros((N, P))
        for j in range(n):
            s = t - h[j]
            if s < 0:
                continue
            G = sum(gamma[j] ** k * C[s + k + 1, j] for k in range(h[j])) + gamma[j] ** h[j] * out[t, j]
            loss = [(Y[s, i, j] - G) ** 2 / scale[j] for i in range(N)]
            tot = sum(w[i, pools[j]] for i in range(N) if A[s, i])
            hedge_loss = sum(w[i, pools[j]] * loss[i] for i in range(N) if A[s, i]) / tot
            for i in range(N):
                inc[i, pools[j]] += loss[i] if A[s, i] else hedge_loss
        L = L + inc
    return out


@pytest.mark.parametrize("pool_kind", ["all", "gvf"])
def test_members_that_join_late_equal_the_plain_loop(pool_kind):
    """Members 1 and 3 sleep until steps 80 and 150 (advisers of a bank trained while the stream plays), member 2
    sleeps from 200 on; against the plain loop of the specialists' Hedge, with rows of asleep members set to NaN
    (never read)."""
    rng = np.random.default_rng(11)
    T, N = 260, 4
    gamma = np.array([0.5, 0.875, 0.75])
    n = gamma.size
    pools = {"all": [0, 0, 0], "gvf": [0, 1, 2]}[pool_kind]
    Y = rng.uniform(0, 1, (T, N, n))
    C = rng.uniform(0, 1, (T, n))
    A = np.ones((T, N), dtype=bool)
    A[:80, 1] = False
    A[:150, 3] = False
    A[200:, 2] = False
    prior = np.array([0.4, 0.3, 0.2, 0.1])
    scale = np.array([1.0, 4.0, 0.5])
    h = np.rint(1 / (1 - gamma)).astype(int)
    hd = Hedge(N, gamma, pools=pools, eta=2.0, prior=prior, scale=scale)
    Ynan = np.where(A[:, :, None], Y, np.nan)
    got = np.array([hd.step(Ynan[t], C[t] if t else None, awake_t=A[t]) for t in range(T)])
    ref = plain_hedge_specialists(Y, C, gamma, pools, 2.0, prior, h, scale, A)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    assert np.all(hd.weights[2] == 0.0) and np.allclose(hd.weights.sum(axis=0), 1.0)


def test_a_member_asleep_throughout_changes_nothing_for_the_others():
    """The specialists' property: with member 2 asleep at every step, the combination is, to rounding, the Hedge over
    members 0 and 1 alone with their prior renormalised (a consequence of charging the sleeper the Hedge loss)."""
    rng = np.random.default_rng(5)
    T, n = 300, 2
    gamma = np.array([0.8, 0.9])
    Y = rng.uniform(0, 1, (T, 3, n))
    C = rng.uniform(0, 1, (T, n))
    three = Hedge(3, gamma, eta=4.0, prior=[0.5, 0.3, 0.2])
    two = Hedge(2, gamma, eta=4.0, prior=[0.5, 0.3])
    awake = np.array([True, True, False])
    for t in range(T):
        c = C[t] if t else None
        np.testing.assert_allclose(three.step(Y[t], c, awake_t=awake), two.step(Y[t, :2], c), rtol=0, atol=1e-12)


def test_a_member_that_wakes_enters_with_the_combinations_record():
    """A good member asleep for the first half enters behind a member that was as good all along (it slept through
    the rounds the other won against a bad one) and ahead of the bad one; and the bad one's weight falls."""
    rng = np.random.default_rng(2)
    T = 400
    gamma = np.array([0.5])
    C = rng.uniform(0, 1, (T, 1))
    truth = np.zeros((T, 1))  # the 2-step return the targets converge to, approximately: use the cumulants
    for t in range(T - 2):
        truth[t] = C[t + 1] + 0.5 * C[t + 2]
    Y = np.stack([truth, truth + 0.8, truth], axis=1)  # member 1 is biased, 0 and 2 are right
    A = np.ones((T, 3), dtype=bool)
    A[:200, 2] = False
    hd = Hedge(3, gamma, eta=1.0)
    for t in range(T):
        hd.step(Y[t], C[t] if t else None, awake_t=A[t])
        if t == 199:
            L_wake = hd.L[:, 0].copy()
    assert L_wake[0] < L_wake[2] < L_wake[1]
    assert hd.weights[1, 0] < 1e-3 and hd.weights[0, 0] > hd.weights[2, 0] > 0.1


def test_awake_is_checked():
    hd = Hedge(2, [0.5])
    with pytest.raises(ValueError, match="awake_t must be 2 booleans with at least one True"):
        hd.step(np.zeros((2, 1)), awake_t=np.array([False, False]))
    with pytest.raises(ValueError, match="awake_t"):
        hd.step(np.zeros((2, 1)), awake_t=np.array([1, 0]))
