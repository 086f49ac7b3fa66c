"""The online combination (transfer.mixture.Hedge) against a plain loop written from its equations, and against the
exp-concave regret bound of the exponentially weighted average forecaster (a theorem, not the code's output)."""
import numpy as np
import pytest

from transfer.mixture import Hedge


def plain_hedge(Y, C, gamma, form, pools, eta, prior, horizon, half_life, scale):
    """Y (T, N, n) members' predictions, C (T, n) cumulants (row t: the transition t-1 -> t).  Per step: the weights
    from the losses of the targets completed so far; yhat; then the targets of steps s = t - h_j, with
    G_s = sum_{k<h} gamma^k b c_{s+k+1} + gamma^h yhat_{s+h}, each member's loss (y_s - G_s)^2 / v, summed per pool,
    old losses discounted by 2^(-1/half_life) per step."""
    T, N, n = Y.shape
    b = np.ones(n) if form == "cumulative" else 1 - gamma
    h = np.rint(1 / (1 - gamma)).astype(int) if horizon == "timescale" else np.full(n, horizon)
    decay = 1.0 if half_life is None else 0.5 ** (1 / half_life)
    P = max(pools) + 1
    L = np.zeros((N, P))
    out = np.zeros((T, n))
    for t in range(T):
        w = np.zeros((N, P))
        for p in range(P):
            z = [np.log(prior[i]) - eta * (L[i, p] - min(L[:, p])) for i in range(N)]
            m = max(z)
            e = [np.exp(zi - m) for zi in z]
            for i in range(N):
                w[i, p] = e[i] / sum(e)
        for j in range(n):
            out[t, j] = sum(w[i, pools[j]] * Y[t, i, j] for i in range(N))
        if t == 0:
            continue
        inc = np.zeros((N, P))
        for j in range(n):
            s = t - h[j]
            if s < 0:
                continue
            G = sum(gamma[j] ** k * b[j] * C[s + k + 1, j] for k in range(h[j])) + gamma[j] ** h[j] * out[t, j]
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
    with pytest.raises(ValueError, match=r"shape \(2, 1\)"):
        Hedge(2, [0.5]).step(np.zeros((3, 1)))
    with pytest.raises(ValueError, match="horizon must be"):
        Hedge(2, [0.5], horizon=0)
